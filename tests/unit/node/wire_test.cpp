// The wire edge's vocabulary: every reason and style source of the .proto files has the
// runtime's counterpart, with the names the log and the status use.
#include "wire.hpp"

#include <gtest/gtest.h>

#include <cctype>
#include <string>

namespace stylecast::node {
namespace {

TEST(Wire, EveryRejectReasonOfTheProtoHasItsRuntimeNameAndValue) {
  const auto* descriptor = msgs::RejectReason_descriptor();
  ASSERT_GT(descriptor->value_count(), 15);
  for (int i = 0; i < descriptor->value_count(); ++i) {
    const auto* value = descriptor->value(i);
    std::string expected = value->name().substr(std::string("REJECT_REASON_").size());
    for (char& c : expected) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const auto ours = static_cast<runtime::RejectReason>(value->number());
    EXPECT_EQ(runtime::to_string(ours), expected) << value->name();
    EXPECT_EQ(wire::reject_reason(ours), value->number()) << value->name();
  }
}

TEST(Wire, EveryStyleSourceOfTheProtoHasItsRuntimeName) {
  const auto* descriptor = msgs::StyleSource_descriptor();
  for (int i = 0; i < descriptor->value_count(); ++i) {
    const auto* value = descriptor->value(i);
    EXPECT_EQ(runtime::to_string(static_cast<runtime::StyleSource>(value->number())), value->name());
  }
}

}  // namespace
}  // namespace stylecast::node
