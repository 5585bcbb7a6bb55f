// `stylecast eval spread`, run as a user would: the shipped locomotion model's spread fitted on
// the validation takes of a small directory of Bandai-Namco takes, reported on its test takes,
// and written as the spread.json the node reads.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "process_files.hpp"
#include "stylecast/model/spread_calibration.hpp"
#include "stylecast_cli.hpp"
#include "test_support.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;

TEST(EvalSpreadCli, FitsOnValidationTakesReportsTestCoverageAndWritesWhatTheNodeReads) {
  STYLECAST_REQUIRE_DATA("bandai2");
  test::TempDir dir("stylecast-eval-spread-");
  // Two styles of walking, six takes each (links: the data stays where it is).
  fs::create_directories(dir / "takes");
  int linked = 0;
  for (const auto& e : fs::directory_iterator(test::data_dir() / "bandai2")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("dataset-2_walk_normal_", 0) != 0 && name.rfind("dataset-2_walk_tired_", 0) != 0) continue;
    fs::create_symlink(e.path(), dir / "takes" / name);
    ++linked;
  }
  ASSERT_GE(linked, 4) << "walk takes in " << test::data_dir() / "bandai2";
  const fs::path shipped = fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  fs::create_directories(dir / "model");
  for (const char* f : {"model.json", "weights.bin"}) fs::copy_file(shipped / f, dir / "model" / f);
  const fs::path json = dir / "report.json";
  const auto run = test::run_stylecast("eval spread --data '" + (dir / "takes").string() + "' --model '" +
                                       (dir / "model").string() + "' --val-fraction 0.5 --window-stride 15 --write --json '" +
                                       json.string() + "' -q");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("| 1000 ms |"), std::string::npos) << run.output;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["horizons"].size(), 4u);
  for (const auto& h : j["horizons"]) {
    // The fit holds 95% of the validation errors by construction (less the rounding of
    // e / (2 s) * 2 s at the boundary ratio: one pair in a thousand); test takes are others.
    EXPECT_GE(h["validation_coverage"].get<double>(), 0.949) << h.dump();
    EXPECT_GT(h["test_coverage"].get<double>(), 0.6) << h.dump();
    EXPECT_LE(h["test_coverage"].get<double>(), 1.0) << h.dump();
    EXPECT_GT(h["mean_sigma"].get<double>(), 0.0) << h.dump();
  }
  EXPECT_GT(j["horizons"][3]["mean_sigma"].get<double>(), j["horizons"][0]["mean_sigma"].get<double>())
      << "further ahead, wider";
  const model::SpreadCalibration c = model::read_spread_calibration(dir / "model", 32);
  EXPECT_EQ(c.samples(), 8);
  EXPECT_EQ(c.scale.size(), 30u);
  EXPECT_NEAR(c.coverage, 0.95, 1e-12);
  EXPECT_NE(c.fitted_on.find("validation takes"), std::string::npos) << c.fitted_on;
}

TEST(EvalSpreadCli, TakesOnAnotherSkeletonAreRefusedNamingTheTake) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const fs::path h36m = fs::path(STYLECAST_SOURCE_DIR) / "models" / "h36m";
  const auto run = test::run_stylecast("eval spread --data '" + (test::data_dir() / "bandai2").string() + "' --model '" +
                                       h36m.string() + "' -q");
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("dataset-2_"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("skeleton does not match"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace stylecast::tools
