// `stylecast train --world-size 2`: two processes on loopback train one model from the small
// configuration (configs/test-tiny.yaml, two H3.6M takes).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "free_port.hpp"
#include "process_files.hpp"
#include "stylecast_cli.hpp"
#include "test_support.hpp"

namespace stylecast::test {
namespace {

namespace fs = std::filesystem;

TEST(TrainCli, TwoProcessesTrainOneModelTogetherOnLoopback) {
  STYLECAST_REQUIRE_DATA("h36m/S1");
  TempDir dir("stylecast-train-cli-");
  const std::string config = (fs::path(STYLECAST_SOURCE_DIR) / "configs" / "test-tiny.yaml").string();
  const std::string master = "127.0.0.1:" + std::to_string(free_tcp_port());
  auto rank = [&](int r) {
    const fs::path out = dir / ("rank" + std::to_string(r));
    return "train --config '" + config + "' --world-size 2 --rank " + std::to_string(r) + " --master " + master +
           " --dist-timeout 60 --out '" + out.string() + "' > '" + out.string() + ".log' 2>&1";
  };
  // Rank 1 in the background, rank 0 in the foreground; both exit codes reported.
  const std::string bin = stylecast_binary() + " ";
  const CommandResult run =
      run_shell(bin + rank(1) + " & " + bin + rank(0) + "; echo rank0=$?; wait $!; echo rank1=$?");
  const std::string log0 = read_text(dir / "rank0.log"), log1 = read_text(dir / "rank1.log");
  EXPECT_NE(run.output.find("rank0=0"), std::string::npos) << run.output << log0;
  EXPECT_NE(run.output.find("rank1=0"), std::string::npos) << run.output << log1;
  EXPECT_NE(log0.find("data parallel: 2 ranks, 4 samples each per step"), std::string::npos) << log0;
  EXPECT_TRUE(fs::exists(dir / "rank0" / "model.json")) << log0;
  EXPECT_FALSE(fs::exists(dir / "rank1" / "model.json"));  // only rank 0 writes the model
}

}  // namespace
}  // namespace stylecast::test
