// The style classifier of `stylecast eval style` (model/style_classifier.hpp): it must name
// real styles, and it must not be able to read them off where a clip is or which way it
// faces (PROTOCOLS.md §2), nor off the actor's hip height.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <optional>

#include "stylecast/common/error.hpp"
#include "stylecast/data/takes.hpp"
#include "stylecast/model/style_classifier.hpp"
#include "test_support.hpp"

namespace stylecast::model {
namespace {

namespace fs = std::filesystem;
using kinematics::PoseSequence;

const fs::path kShipped = fs::path(STYLECAST_SOURCE_DIR) / "models" / "style-classifier";
const fs::path kBandai = fs::path(STYLECAST_DATA_DIR) / "bandai2";

class ShippedClassifier : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kShipped / "weights.pt")) GTEST_SKIP() << kShipped << " not found";
    if (!fs::exists(kBandai)) GTEST_SKIP() << kBandai << " not found (Bandai-Namco data)";
    classifier_.emplace(StyleClassifier::load(kShipped));
    split_ = data::split_takes(data::list_takes(kBandai));
  }
  std::optional<StyleClassifier> classifier_;
  data::TakeSplit split_;
};

TEST_F(ShippedClassifier, NamesTheStyleOfRealTestClips) {
  ASSERT_EQ(classifier_->labels().size(), 7u);
  // One test take per style, its first clip.
  std::map<std::string, data::Take> one;
  for (const auto& t : split_.test) one.emplace(t.label("style"), t);
  int right = 0;
  for (const auto& [style, take] : one) {
    const auto clip = data::load_take(take);
    const PoseSequence c = clip.poses.topRows(classifier_->clip_frames());
    const Eigen::VectorXf p = classifier_->probabilities(c);
    EXPECT_NEAR(p.sum(), 1.0f, 1e-5);
    right += classifier_->labels()[classifier_->classify(c)] == style;
  }
  EXPECT_GE(right, 6) << "of 7 styles";
}

TEST_F(ShippedClassifier, CannotReadTheStyleOffPlaceHeadingOrHipHeight) {
  const auto clip = data::load_take(split_.test.front());
  const PoseSequence c = clip.poses.topRows(classifier_->clip_frames());
  kinematics::CanonicalFrame shift;
  shift.origin = Eigen::Vector3d(-850.0, 0.0, 2400.0);
  shift.heading_rad = 2.2;
  PoseSequence moved = kinematics::decanonicalise(classifier_->skeleton(), c, shift);
  moved.col(kinematics::translation_index() + classifier_->skeleton().up_axis).array() += 12.0;  // a taller actor
  EXPECT_EIGEN_NEAR(classifier_->features(moved), classifier_->features(c), 2e-3);
  EXPECT_EIGEN_NEAR(classifier_->probabilities(moved), classifier_->probabilities(c), 1e-4);
}

TEST(StyleClassifier, MissingOrCorruptDirectoryNamesTheFile) {
  const fs::path dir = fs::temp_directory_path() / ("stylecast_classifier_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  try {
    StyleClassifier::load(dir);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), (dir / "classifier.json").string());
  }
  std::ofstream(dir / "classifier.json") << "{\"format\": \"something-else\"}";
  try {
    StyleClassifier::load(dir);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a stylecast style classifier"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(ConfusionMatrix, AccuracyAndMeanRecall) {
  ConfusionMatrix cm;
  cm.labels = {"a", "b"};
  cm.counts.resize(2, 2);
  cm.counts << 8, 2,  // a: 8 of 10 right
      0, 2;           // b: 2 of 2 right
  EXPECT_DOUBLE_EQ(cm.accuracy(), 10.0 / 12.0);
  EXPECT_DOUBLE_EQ(cm.mean_recall(), 0.9);
}

}  // namespace
}  // namespace stylecast::model
