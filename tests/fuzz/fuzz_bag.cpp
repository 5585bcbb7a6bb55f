// libFuzzer target: the MCAP reader behind `stylecast bag info|play` (bag/mcap.hpp,
// bag/bag.hpp) on any file.
//
// Input: the bytes of an MCAP file (written to a scratch file, as the tools read it). The
// seeds are bags of one message of every type, with and without zstd
// (transport_sample_writer BAG-DIR), so mutations land in Schema, Channel, Message and Chunk
// records as well as in the summary.
//
// Contract (mcap.hpp): the constructor throws InputError or nothing; next() never throws and
// delivers only messages on channels it has read; at the end either the file was closed and
// no damage is named, or it was not and the damage is named; read_bag_info agrees with the
// reader on the message count.
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"
#include "stylecast/bag/bag.hpp"
#include "stylecast/common/error.hpp"

namespace {

using stylecast::fuzz::contract_broken;
constexpr const char* kTarget = "fuzz_bag";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace bag = stylecast::bag;
  const auto path = stylecast::fuzz::ScratchDir::get() / "input.mcap";
  stylecast::fuzz::write_file(path, stylecast::fuzz::as_text(data, size));
  std::uint64_t messages = 0;
  try {
    bag::McapReader reader(path);
    while (auto m = reader.next()) {
      if (reader.channel(m->channel_id) == nullptr) contract_broken(kTarget, "a message on a channel never read");
      ++messages;
    }
    if (reader.closed() != reader.damage().empty())
      contract_broken(kTarget, "closed " + std::to_string(reader.closed()) + " but damage '" + reader.damage() + "'");
  } catch (const stylecast::InputError&) {
    return 0;
  }
  const bag::BagInfo info = bag::read_bag_info(path);
  std::uint64_t protobuf_messages = 0;
  for (const auto& t : info.topics) protobuf_messages += t.messages;
  if (info.messages != protobuf_messages || info.messages > messages)
    contract_broken(kTarget, "bag info counts " + std::to_string(info.messages) + " messages, the reader " +
                                 std::to_string(messages));
  return 0;
}
