#pragma once
// Training the style classifier of PROTOCOLS.md §2 (model/style_classifier.hpp) on real clips
// of the generator's training split, with the file-name style labels.
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>

#include "stylecast/model/style_classifier.hpp"

namespace stylecast::train {

struct ClassifierConfig {
  std::filesystem::path data_dir;  ///< a directory of labelled BVH takes (../shared/data/bandai2)
  std::string pattern = "dataset-2_{content}_{style}_{take}.bvh";
  std::string label = "style";  ///< the file-name field it learns to name
  double test_fraction = 0.2;   ///< the take-level split of the generator (data::split_takes)
  double val_fraction = 0.1;    ///< of the training takes, as the generator's trainer picks them
  int clip_frames = 60;         ///< 2 s at 30 fps: the length of a styled generation
  int channels = 64;
  int steps = 3000;
  int batch = 64;
  double lr = 2e-3;
  std::uint64_t seed = 1;
  int threads = 1;
  int validate_every = 250;
  int log_every = 50;
  double max_minutes = 0;  ///< 0: no limit
};

/// Trains on clip_frames-long clips of the training split's takes (validation takes by the
/// trainer's rule), keeps the best by validation accuracy, writes it (and train_log.csv) to
/// `out_dir`, and reports the test split's accuracy and confusion matrix to `progress`.
model::StyleClassifier train_classifier(const ClassifierConfig& config, const std::filesystem::path& out_dir,
                                 std::ostream* progress = nullptr);

}  // namespace stylecast::train
