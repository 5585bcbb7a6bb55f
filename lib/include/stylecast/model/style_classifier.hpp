#pragma once
// The style classifier of PROTOCOLS.md §2: a separate network, trained on real clips of the
// training split with the file-name style labels, that names the style of a clip. It is the
// judge of styled generation (`stylecast eval style`), never part of the generator.
//
// It reads clips in the local-motion layout (kinematics::to_local, relative to the clip's first
// frame): heading-free pose features without the trajectory, and velocities in each frame's
// own heading frame. So it cannot read the style off where a take starts or which way it
// faces (PROTOCOLS §2's canonicalisation), and it sees the same kind of input however a clip
// was produced. Network: three dilated temporal convolutions, mean over time, linear.
//
// Torch-free header (pimpl), like model/motion_model.hpp; trained by train/classifier_training.hpp. A classifier directory holds
// classifier.json (labels, skeleton, normalisation, training summary) and weights.pt.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "stylecast/data/takes.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::model {

/// Rows: true label, columns: predicted label; counts.
struct ConfusionMatrix {
  std::vector<std::string> labels;
  Eigen::MatrixXi counts;
  double accuracy() const;  ///< trace / total (0 when empty)
  /// Mean over true labels of their recall (every label weighs the same).
  double mean_recall() const;
};

class StyleClassifier {
 public:
  ~StyleClassifier();
  StyleClassifier(StyleClassifier&&) noexcept;
  StyleClassifier& operator=(StyleClassifier&&) noexcept;

  /// @throws InputError naming the file when classifier.json or weights.pt is missing or corrupt.
  static StyleClassifier load(const std::filesystem::path& dir);
  void save(const std::filesystem::path& dir) const;

  const std::vector<std::string>& labels() const;
  const kinematics::Skeleton& skeleton() const;
  int clip_frames() const;
  /// The training summary (JSON text).
  const std::string& training_json() const;

  /// Probabilities of every label for a clip (>= 2 frames of the skeleton's poses; clips are
  /// read whole, clip_frames long is what it was trained on).
  Eigen::VectorXf probabilities(const kinematics::PoseSequence& clip) const;
  /// Index into labels() of the most probable label.
  int classify(const kinematics::PoseSequence& clip) const;

  /// The network's input for a clip: frames x features (exposed for the canonicalisation test).
  Eigen::MatrixXf features(const kinematics::PoseSequence& clip) const;

  /// The network and its normalisation: lib/src/model/internal/style_classifier_impl.hpp
  /// (torch), for the classifier's trainer (train/classifier_training.hpp).
  struct Impl;
  explicit StyleClassifier(std::unique_ptr<Impl> impl);
  Impl& impl();

 private:
  std::unique_ptr<Impl> impl_;
};

/// Confusion matrix of the classifier over the clips (clip_frames long, `stride` apart) of
/// every take in `takes`, the true label being the take's label `label`.
ConfusionMatrix evaluate_classifier(const StyleClassifier& classifier, const std::vector<data::Take>& takes,
                                    const std::string& label, int stride);

}  // namespace stylecast::model
