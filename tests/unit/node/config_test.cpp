// stylecast-node's --config reader on hostile YAML (found by tests/fuzz/fuzz_config): a list or
// mapping as a key, and values of the wrong kind, are InputErrors naming the file and line,
// never yaml-cpp's own conversion error.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "config.hpp"
#include "process_files.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::node {
namespace {

struct Failure {
  std::size_t line;
  std::string message;
};

Failure load_error(const std::string& yaml) {
  test::TempDir dir("stylecast-node-config-");
  const auto path = dir.path() / "node.yaml";
  std::ofstream(path) << yaml;
  try {
    load_config_file(path.string(), NodeConfig{});
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), path.string());
    return {e.line(), e.message()};
  }
  ADD_FAILURE() << "expected an InputError for:\n" << yaml;
  return {};
}

TEST(NodeConfigFile, AListOrMappingAsAKeyIsAnInputErrorWithItsLine) {
  const Failure list = load_error("horizon: 10\n? [a, b]\n: 1\n");
  EXPECT_EQ(list.line, 2u);
  EXPECT_NE(list.message.find("plain name"), std::string::npos) << list.message;
  const Failure map = load_error("{x: y}: 1\n");
  EXPECT_EQ(map.line, 1u);
  EXPECT_NE(map.message.find("plain name"), std::string::npos) << map.message;
}

TEST(NodeConfigFile, AValueOfTheWrongKindNamesTheOptionAndTheValue) {
  const Failure word = load_error("name: n\nhorizon: soon\n");
  EXPECT_EQ(word.line, 2u);
  EXPECT_EQ(word.message, "bad value for 'horizon', not 'soon'");
  const Failure list = load_error("window:\n  - 1\n  - 2\n");
  EXPECT_EQ(list.line, 2u);
  EXPECT_NE(list.message.find("bad value for 'window'"), std::string::npos) << list.message;
  const Failure underscore = load_error("max_subjects: many\n");
  EXPECT_NE(underscore.message.find("'max-subjects'"), std::string::npos) << underscore.message;
}

TEST(NodeConfigFile, UnknownOptionsAreNamedAndGoodOnesRead) {
  const Failure unknown = load_error("horizon: 10\nhorizn: 5\n");
  EXPECT_EQ(unknown.line, 2u);
  EXPECT_EQ(unknown.message, "unknown option 'horizn'");

  test::TempDir dir("stylecast-node-config-");
  const auto path = dir.path() / "node.yaml";
  std::ofstream(path) << "horizon: 15\nmax_subjects: 7\nname: cfg\n";
  const NodeConfig c = load_config_file(path.string(), NodeConfig{});
  EXPECT_EQ(c.horizon, 15);
  EXPECT_EQ(c.max_subjects, 7u);
  EXPECT_EQ(c.name, "cfg");
}

TEST(NodeConfigArgs, UnitsAndUpForTheWindowsPositionsAreReadAndCheckedFromFlagsAndFile) {
  test::TempDir dir("stylecast-node-config-");
  const auto path = dir.path() / "node.yaml";
  std::ofstream(path) << "units: mm\nup: z\n";
  std::string file = path.string();
  auto parse = [](std::vector<std::string> args) {
    args.insert(args.begin(), "stylecast-node");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    return parse_args(static_cast<int>(argv.size()), argv.data());
  };
  const ParsedArgs flags = parse({"--units", "m", "--up", "z"});
  ASSERT_TRUE(flags.config);
  EXPECT_EQ(flags.config->units, "m");
  EXPECT_EQ(flags.config->up, "z");
  const ParsedArgs from_file = parse({"--config", file, "--units", "cm"});  // the flag overrides the file
  ASSERT_TRUE(from_file.config);
  EXPECT_EQ(from_file.config->units, "cm");
  EXPECT_EQ(from_file.config->up, "z");
  EXPECT_THROW(parse({"--units", "furlong"}), InputError);
  EXPECT_THROW(parse({"--up", "x"}), InputError);
}

}  // namespace
}  // namespace stylecast::node
