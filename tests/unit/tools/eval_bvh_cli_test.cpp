// `stylecast eval bvh`, run as a user would: Bandai-Namco takes through the shipped locomotion
// model, the table and the JSON; a take on another skeleton is refused with its path.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "stylecast_cli.hpp"
#include "test_support.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(EvalBvhCli, TheModelBeatsZeroVelocityOnTakesAndTheJsonNamesMpjpeByHorizon) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const fs::path take = test::data_dir() / "bandai2" / "dataset-2_walk_normal_001.bvh";
  const fs::path model = fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  const fs::path json = fs::temp_directory_path() / ("stylecast_eval_bvh_" + std::to_string(::getpid()) + ".json");
  const auto run = test::run_stylecast("eval bvh '" + take.string() + "' --model '" + model.string() + "' --windows 16 --json '" +
                                       json.string() + "' -q");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("16 windows from 1 takes"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("| zero-velocity |"), std::string::npos) << run.output;
  const nlohmann::json j = nlohmann::json::parse(read_file(json));
  fs::remove(json);
  ASSERT_EQ(j["methods"].size(), 2u);
  EXPECT_EQ(j["methods"][0]["method"], "model bandai-locomotion");
  EXPECT_EQ(j["methods"][1]["method"], "zero-velocity");
  for (const char* ms : {"100", "200", "500", "1000"}) {
    const double model_mm = j["methods"][0]["mpjpe_mm"][ms], zero_mm = j["methods"][1]["mpjpe_mm"][ms];
    EXPECT_GT(model_mm, 0.0) << ms;
    EXPECT_LT(model_mm, zero_mm) << ms << " ms";
  }
  EXPECT_EQ(j["methods"][0]["frames_ahead"]["1000"], 30);  // 30 fps
}

TEST(EvalBvhCli, ATakeOnAnotherSkeletonIsRefusedWithItsPath) {
  const fs::path model = fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  const fs::path file = fs::temp_directory_path() / ("stylecast_eval_bvh_other_" + std::to_string(::getpid()) + ".bvh");
  {
    std::ofstream out(file);
    out << "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 90 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
           "Yrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 10 0\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n"
           "0 90 0 0 0 0\n0 90 0 0 0 0\n";
  }
  const auto run = test::run_stylecast("eval bvh '" + file.string() + "' --model '" + model.string() + "'");
  fs::remove(file);
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find(file.string()), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("retargeting"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace stylecast::tools
