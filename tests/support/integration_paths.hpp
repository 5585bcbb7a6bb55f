#pragma once
// Where the multi-process tests find what they run and read: the built binaries, the motion
// data, the shipped models, and the Bandai-Namco takes by name. Scratch directories are
// process_files.hpp's TempDir.
#include <filesystem>
#include <string>

namespace stylecast::test {

inline const std::filesystem::path kBin = STYLECAST_BIN_DIR;
inline const std::filesystem::path kData = STYLECAST_DATA_DIR;
inline const std::filesystem::path kBandai = kData / "bandai2";
inline const std::filesystem::path kModels = std::filesystem::path(STYLECAST_SOURCE_DIR) / "models";
/// The node's default model (Bandai-Namco locomotion).
inline const std::filesystem::path kModel = kModels / "bandai-locomotion";

/// Skips the running test when the Bandai-Namco takes are not there (a user without the data).
#define STYLECAST_SKIP_WITHOUT_BANDAI()                                                                      \
  do {                                                                                                       \
    if (!std::filesystem::exists(::stylecast::test::kBandai))                                                \
      GTEST_SKIP() << "motion data not found at " << ::stylecast::test::kBandai << "; run scripts/fetch-data"; \
  } while (0)

/// A Bandai-Namco take, e.g. take("walk_normal_001").
inline std::filesystem::path take(const std::string& name) { return kBandai / ("dataset-2_" + name + ".bvh"); }

}  // namespace stylecast::test
