#include <gtest/gtest.h>

#include <random>

#include "stylecast/data/h36m.hpp"
#include "test_support.hpp"

namespace stylecast::data {
namespace {

// Even-frame lengths of S5 walking_1 and walking_2 (3000 and 2521 frames at 50 fps).
constexpr int kWalkingT1 = 1500;
constexpr int kWalkingT2 = 1261;

TEST(LegacyRandomState, IsMt19937SeededByInitGenrand) {
  // numpy's RandomState(1234567890) starts with these raw outputs (init_genrand seeding,
  // the same as std::mt19937's); the SRNN indices below are the end-to-end numpy check.
  LegacyRandomState sut(1234567890u);
  EXPECT_EQ(sut.next_uint32(), 2657703298u);
  EXPECT_EQ(sut.next_uint32(), 1462474751u);
  EXPECT_EQ(sut.next_uint32(), 2541004134u);
  EXPECT_EQ(sut.next_uint32(), 640082991u);
  // The standard's own check of the engine: the 10000th output for seed 5489.
  LegacyRandomState standard(5489u);
  std::uint32_t v = 0;
  for (int i = 0; i < 10000; ++i) v = standard.next_uint32();
  EXPECT_EQ(v, 4123659995u);
}

TEST(LegacyRandomState, RandintMasksAndRejects) {
  // randint(16, 1350): range 1333, mask 2047. The first three outputs masked are 1410, 2047
  // and 1382 (> 1333: rejected); the fourth, 640082991 & 2047 = 1071, gives 16 + 1071, the
  // first walking index.
  LegacyRandomState sut(1234567890u);
  EXPECT_EQ(sut.randint(16, 1350), 16 + 1071);
  EXPECT_EQ(sut.next_uint32(), 3816866956u);  // exactly four draws consumed
}

TEST(LegacyRandomState, SingleValueRangeDrawsNothing) {
  LegacyRandomState sut(1234567890u);
  EXPECT_EQ(sut.randint(7, 8), 7);
  EXPECT_EQ(sut.next_uint32(), 2657703298u);  // still the first output
  EXPECT_THROW(sut.randint(3, 3), std::invalid_argument);
}

TEST(LegacyRandomState, StaysInRange) {
  LegacyRandomState sut(42u);
  for (int i = 0; i < 10000; ++i) {
    const auto v = sut.randint(-5, 12);
    ASSERT_GE(v, -5);
    ASSERT_LT(v, 12);
  }
}

TEST(SrnnSeeds, WalkingIndicesAreThePublishedOnes) {
  EXPECT_EQ(srnn_seed_indices(kWalkingT1, kWalkingT2), (std::vector<int>{1087, 955, 1145, 332, 660, 304, 201, 54}));
}

TEST(SrnnSeeds, TwoHundredFiftySixWindowsAlternateAndStayInRange) {
  const std::vector<int> sut = srnn_seed_indices(kWalkingT1, kWalkingT2, kSrnn256Seed, 256);
  ASSERT_EQ(sut.size(), 256u);
  for (std::size_t i = 0; i < sut.size(); ++i) {
    const int T = (i % 2 == 0) ? kWalkingT1 : kWalkingT2;
    ASSERT_GE(sut[i], 16);
    ASSERT_LT(sut[i], T - 150);
  }
  EXPECT_NE(std::vector<int>(sut.begin(), sut.begin() + 8), srnn_seed_indices(kWalkingT1, kWalkingT2));
  EXPECT_EQ(srnn_seed_for(8), kSrnnSeed);
  EXPECT_EQ(srnn_seed_for(256), kSrnn256Seed);
}

TEST(SrnnSeeds, TooShortTakesAreRejected) {
  EXPECT_THROW(srnn_seed_indices(166, 1000), std::invalid_argument);
  EXPECT_NO_THROW(srnn_seed_indices(167, 167));
}

TEST(SrnnWindows, CutsFiftyFramesOfHistoryAndTwentyFiveOfFuture) {
  // Frame f of subaction s holds (s, f) so every row tells where it came from.
  auto take = [](int subaction, int frames) {
    kinematics::PoseSequence p(frames, 2);
    for (int f = 0; f < frames; ++f) p.row(f) << subaction, f;
    return p;
  };
  const auto sut = srnn_windows(take(1, kWalkingT1), take(2, kWalkingT2));
  ASSERT_EQ(sut.size(), 8u);
  const int idx[8] = {1087, 955, 1145, 332, 660, 304, 201, 54};
  for (int i = 0; i < 8; ++i) {
    const int k = idx[i] + 50;
    EXPECT_EQ(sut[i].subaction, i % 2 + 1);
    EXPECT_EQ(sut[i].first_future_frame, k);
    ASSERT_EQ(sut[i].history.rows(), 50);
    ASSERT_EQ(sut[i].ground_truth.rows(), 25);
    EXPECT_EQ(sut[i].history(0, 0), i % 2 + 1);
    EXPECT_EQ(sut[i].history(0, 1), k - 50);
    EXPECT_EQ(sut[i].history(49, 1), k - 1);
    EXPECT_EQ(sut[i].ground_truth(0, 1), k);
    EXPECT_EQ(sut[i].ground_truth(24, 1), k + 24);
  }
}

TEST(SrnnWindows, RealS5WalkingGivesThePublishedIndices) {
  STYLECAST_REQUIRE_DATA("h36m/S5/walking_1.txt");
  const auto sut = load_srnn_windows(test::data_dir() / "h36m", "walking");
  std::vector<int> idx;
  for (const auto& w : sut) idx.push_back(w.first_future_frame - 50);
  EXPECT_EQ(idx, (std::vector<int>{1087, 955, 1145, 332, 660, 304, 201, 54}));
  EXPECT_EQ(sut[0].history.cols(), 99);
}

}  // namespace
}  // namespace stylecast::data
