// The trainer's YAML reader on hostile keys (found by tests/fuzz/fuzz_config): YAML allows a
// list or mapping as a key, and the reader must say so as an InputError naming the file and
// line, not let yaml-cpp's conversion error escape.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "process_files.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/train/trainer.hpp"

namespace stylecast::train {
namespace {

void expect_key_error(const std::string& yaml, std::size_t line) {
  test::TempDir dir("stylecast-train-config-");
  const auto path = dir.path() / "config.yaml";
  std::ofstream(path) << yaml;
  try {
    load_config(path);
    FAIL() << "expected InputError for:\n" << yaml;
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), path.string());
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(e.message().find("plain name"), std::string::npos) << e.what();
  }
}

TEST(TrainerConfig, AListAsASectionNameIsAnInputError) { expect_key_error("? [data, model]\n: 1\n", 1); }

TEST(TrainerConfig, AMappingAsAKeyInsideASectionIsAnInputError) {
  expect_key_error("data:\n  kind: h36m\n  ? {dir: x}\n  : 1\n", 3);
}

/// load_config's message for `yaml`, or "" when it is accepted.
std::string config_error(const std::string& yaml) {
  test::TempDir dir("stylecast-train-config-");
  const auto path = dir.path() / "config.yaml";
  std::ofstream(path) << yaml;
  try {
    load_config(path);
    return "";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), path.string());
    return e.message();
  }
}

TEST(TrainerConfig, AHistoryMemoryNeedsOneHistoryLengthAndRoomForAKey) {
  const std::string data = "data:\n  kind: h36m\n  dir: .\n";
  EXPECT_EQ(config_error(data + "model:\n  memory_keys: 16\n  memory_query: 10\n"), "");
  EXPECT_NE(config_error(data + "model:\n  memory_keys: 16\ntrain:\n  history_max: 60\n").find("re-encodes"),
            std::string::npos);
  // history 50 (H3.6M's default), window 10: a 40-frame query leaves no key.
  EXPECT_NE(config_error(data + "model:\n  memory_keys: 16\n  memory_query: 40\n").find("must exceed"),
            std::string::npos);
  EXPECT_NE(config_error(data + "model:\n  memory_keys: 16\n  memory_query: 0\n").find("1 to 128"), std::string::npos);
  EXPECT_NE(config_error(data + "model:\n  memory_keys: -1\n").find(">= 0"), std::string::npos);
  EXPECT_EQ(config_error(data + "model:\n  memory_keys: 16\n  memory_residual: true\n"), "");
  EXPECT_NE(config_error(data + "model:\n  memory_residual: true\n").find("needs a memory"), std::string::npos);
}

}  // namespace
}  // namespace stylecast::train
