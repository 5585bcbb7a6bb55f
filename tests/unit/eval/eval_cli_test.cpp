// `stylecast eval h36m` end to end. Needs build/bin/stylecast (built by the default target);
// skipped when it has not been built.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>
#include <sys/wait.h>

#include "stylecast_cli.hpp"
#include "test_support.hpp"

namespace {

using stylecast::test::CommandResult;

CommandResult run(const std::string& args) { return stylecast::test::run_stylecast(args); }

class EvalCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(std::string(STYLECAST_BIN_DIR) + "/stylecast"))
      GTEST_SKIP() << "build/bin/stylecast not built";
  }
};

TEST_F(EvalCli, MissingDataDirectoryIsOneLineAndExitOne) {
  const CommandResult sut = run("eval h36m --data /nonexistent/stylecast-data --baseline zero-velocity");
  EXPECT_EQ(sut.exit_code, 1) << sut.output;
  EXPECT_EQ(sut.output, "stylecast: data directory not found: /nonexistent/stylecast-data\n");
}

TEST_F(EvalCli, UnknownBaselineIsAUsageError) {
  const CommandResult sut = run("eval h36m --data /tmp --baseline constant-acceleration");
  EXPECT_NE(sut.exit_code, 0);
  EXPECT_NE(sut.exit_code, 1) << sut.output;
}

TEST_F(EvalCli, ZeroVelocityTableMatchesThePublishedRow) {
  if (!std::filesystem::exists(stylecast::test::data_dir() / "h36m/S5")) GTEST_SKIP() << "no H3.6M data";
  const auto json = std::filesystem::temp_directory_path() / "stylecast_eval_cli_test.json";
  const CommandResult sut = run("eval h36m -q --baseline zero-velocity --windows 8 --data " +
                                stylecast::test::data_dir().string() + " --json " + json.string());
  ASSERT_EQ(sut.exit_code, 0) << sut.output;
  EXPECT_NE(sut.output.find("| walking | 0.39 | 0.68 | 0.99 | 1.15 | 1.32 |"), std::string::npos) << sut.output;
  EXPECT_NE(sut.output.find("| eating | 0.27 | 0.48 | 0.73 | 0.86 | 1.38 |"), std::string::npos) << sut.output;
  EXPECT_NE(sut.output.find("| smoking | 0.26 | 0.48 | 0.97 | 0.95 | 1.69 |"), std::string::npos) << sut.output;
  EXPECT_EQ(sut.output.find("256 windows"), std::string::npos) << "--windows 8 replaces the default";
  EXPECT_TRUE(std::filesystem::exists(json));
  std::filesystem::remove(json);
}

}  // namespace
