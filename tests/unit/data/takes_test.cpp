#include "stylecast/data/takes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "stylecast/common/error.hpp"
#include "stylecast/common/fnv1a.hpp"
#include "test_support.hpp"

namespace stylecast::data {
namespace {

Take named(const std::string& file_name, const TakeNamePattern& pattern) {
  Take t;
  t.path = "/takes/" + file_name;
  t.file_name = file_name;
  if (auto labels = pattern.match(file_name)) t.labels = *labels;
  return t;
}

std::string bandai_name(const std::string& content, const std::string& style, int n) {
  char number[16];
  std::snprintf(number, sizeof number, "%03d", n);
  return "dataset-2_" + content + "_" + style + "_" + number + ".bvh";
}

TEST(Fnv1a64, KnownValues) {
  EXPECT_EQ(fnv1a64(""), 14695981039346656037ull);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ull);
  EXPECT_EQ(fnv1a64("bar", fnv1a64("foo")), fnv1a64("foobar"));
}

TEST(TakeNamePattern, ParsesBandaiNames) {
  const TakeNamePattern sut{kBandaiTakePattern};
  EXPECT_EQ(sut.fields(), (std::vector<std::string>{"content", "style", "take"}));
  const auto labels = sut.match("dataset-2_walk-turn-left_elderly_012.bvh");
  ASSERT_TRUE(labels);
  EXPECT_EQ(labels->at("content"), "walk-turn-left");
  EXPECT_EQ(labels->at("style"), "elderly");
  EXPECT_EQ(labels->at("take"), "012");
}

TEST(TakeNamePattern, RejectsNamesThatDoNotMatch) {
  const TakeNamePattern sut{kBandaiTakePattern};
  EXPECT_FALSE(sut.match("dataset-2_walk_elderly.bvh"));
  EXPECT_FALSE(sut.match("dataset-1_walk_elderly_001.bvh"));
  EXPECT_FALSE(sut.match("dataset-2_walk_elderly_001.bvh.bak"));
  EXPECT_FALSE(sut.match("dataset-2__elderly_001.bvh"));
  EXPECT_FALSE(sut.match("take.bvh"));
}

TEST(TakeNamePattern, BadPatternsAreInputErrors) {
  EXPECT_THROW(TakeNamePattern("{a"), InputError);
  EXPECT_THROW(TakeNamePattern("a}"), InputError);
  EXPECT_THROW(TakeNamePattern("{}.bvh"), InputError);
  EXPECT_THROW(TakeNamePattern("{a}_{a}.bvh"), InputError);
  EXPECT_THROW(TakeNamePattern("{a}{b}.bvh"), InputError);
  EXPECT_NO_THROW(TakeNamePattern("{subject}-{motion}.bvh"));
}

TEST(TakeSplit, EveryGroupGetsCeilOfAFifthAsTest) {
  const TakeNamePattern pattern{kBandaiTakePattern};
  std::vector<Take> takes;
  std::map<std::string, int> group_size;
  const int sizes[] = {17, 20, 23, 59, 1, 5};
  int s = 0;
  for (const char* content : {"walk", "run"})
    for (const char* style : {"normal", "elderly", "active"}) {
      const int n = sizes[s++];
      group_size[std::string(content) + "/" + style] = n;
      for (int i = 1; i <= n; ++i) takes.push_back(named(bandai_name(content, style, i), pattern));
    }
  const TakeSplit sut = split_takes(takes);
  EXPECT_EQ(sut.train.size() + sut.test.size(), takes.size());
  std::map<std::string, int> test_count;
  std::set<std::string> seen;
  for (const Take& t : sut.test) {
    ++test_count[t.label("content") + "/" + t.label("style")];
    seen.insert(t.file_name);
  }
  for (const Take& t : sut.train) EXPECT_TRUE(seen.insert(t.file_name).second) << t.file_name << " in both";
  for (const auto& [group, n] : group_size)
    EXPECT_EQ(test_count[group], static_cast<int>(std::ceil(0.2 * n - 1e-9))) << group;
  EXPECT_TRUE(std::is_sorted(sut.train.begin(), sut.train.end(),
                             [](const Take& a, const Take& b) { return a.file_name < b.file_name; }));
}

TEST(TakeSplit, IsDeterministicAndIndependentOfInputOrder) {
  const TakeNamePattern pattern{kBandaiTakePattern};
  std::vector<Take> takes;
  for (int i = 1; i <= 40; ++i) takes.push_back(named(bandai_name("walk", "normal", i), pattern));
  const TakeSplit a = split_takes(takes);
  std::reverse(takes.begin(), takes.end());
  const TakeSplit b = split_takes(takes);
  ASSERT_EQ(a.test.size(), 8u);
  ASSERT_EQ(a.test.size(), b.test.size());
  for (std::size_t i = 0; i < a.test.size(); ++i) EXPECT_EQ(a.test[i].file_name, b.test[i].file_name);
}

TEST(TakeSplit, UnlabeledTakesSplitByHashThreshold) {
  const TakeNamePattern pattern{kBandaiTakePattern};
  std::vector<Take> takes;
  for (int i = 0; i < 2000; ++i) takes.push_back(named("clip_" + std::to_string(i) + ".bvh", pattern));
  const TakeSplit sut = split_takes(takes);
  const double test_share = static_cast<double>(sut.test.size()) / takes.size();
  EXPECT_GT(test_share, 0.17);
  EXPECT_LT(test_share, 0.23);
  for (const Take& t : sut.test) EXPECT_LT(static_cast<double>(fnv1a64(t.file_name)) * 0x1p-64, 0.2);
  EXPECT_THROW(split_takes(takes, {1.5, {}}), std::invalid_argument);
}

TEST(ListTakes, SortedBvhFilesWithOptionalLabels) {
  const auto dir = std::filesystem::temp_directory_path() / "stylecast_list_takes_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "sub.bvh");
  for (const char* name : {"dataset-2_run_normal_002.bvh", "dataset-2_run_normal_001.bvh", "other.BVH", "notes.txt"})
    std::fclose(std::fopen((dir / name).c_str(), "wb"));
  const std::vector<Take> sut = list_takes(dir);
  std::filesystem::remove_all(dir);
  ASSERT_EQ(sut.size(), 3u);
  EXPECT_EQ(sut[0].file_name, "dataset-2_run_normal_001.bvh");
  EXPECT_EQ(sut[0].label("style"), "normal");
  EXPECT_EQ(sut[1].label("take"), "002");
  EXPECT_EQ(sut[2].file_name, "other.BVH");
  EXPECT_FALSE(sut[2].labeled());
  EXPECT_EQ(sut[2].label("style"), "");
}

TEST(ListTakes, MissingDirectoryNamesIt) {
  try {
    list_takes("/nonexistent/takes");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "/nonexistent/takes");
  }
}

TEST(BandaiTakes, LabelsAndSplitOfTheRealNames) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const std::vector<Take> takes = list_takes(test::data_dir() / "bandai2");
  EXPECT_EQ(takes.size(), 962u);
  std::set<std::string> contents, styles;
  for (const Take& t : takes) {
    ASSERT_TRUE(t.labeled()) << t.file_name;
    contents.insert(t.label("content"));
    styles.insert(t.label("style"));
  }
  EXPECT_EQ(contents, (std::set<std::string>{"run", "walk", "walk-turn-left", "walk-turn-right"}));
  EXPECT_EQ(styles.size(), 7u);
  EXPECT_TRUE(styles.count("elderly"));

  const TakeSplit sut = split_takes(takes);
  std::map<std::string, std::pair<int, int>> per_group;  // train, test
  for (const Take& t : sut.train) ++per_group[t.label("content") + "/" + t.label("style")].first;
  for (const Take& t : sut.test) ++per_group[t.label("content") + "/" + t.label("style")].second;
  EXPECT_EQ(per_group.size(), 28u);
  for (const auto& [group, counts] : per_group) {
    const double share = static_cast<double>(counts.second) / (counts.first + counts.second);
    EXPECT_GE(share, 0.2) << group;
    EXPECT_LT(share, 0.26) << group;
  }
  const TakeSplit again = split_takes(list_takes(test::data_dir() / "bandai2"));
  ASSERT_EQ(again.test.size(), sut.test.size());
  for (std::size_t i = 0; i < sut.test.size(); ++i) EXPECT_EQ(again.test[i].file_name, sut.test[i].file_name);
}

TEST(BandaiTakes, LoadsATakeAsPoseVectors) {
  STYLECAST_REQUIRE_DATA("bandai2/dataset-2_walk_normal_001.bvh");
  Take take;
  take.path = test::data_dir() / "bandai2/dataset-2_walk_normal_001.bvh";
  const kinematics::PoseClip sut = load_take(take);
  EXPECT_EQ(sut.skeleton.joint_count(), 22);
  EXPECT_EQ(sut.poses.cols(), 69);
  EXPECT_GT(sut.frame_count(), 0);
  EXPECT_NEAR(sut.frame_time_s, 1.0 / 30.0, 1e-6);
}

}  // namespace
}  // namespace stylecast::data
