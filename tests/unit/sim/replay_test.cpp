// Takes, playlists and a subject's stream over them.
#include <gtest/gtest.h>

#include "replay.hpp"
#include "sim_test_files.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/transport/topic.hpp"
#include "test_support.hpp"

namespace stylecast::sim {
namespace {

using namespace std::chrono_literals;

const SteadyClock::time_point kOrigin = SteadyClock::time_point(50s);

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// The file frame a stream shows next (tiny_bvh puts the frame number in the root's X).
int shown_frame(const SubjectStream& s) {
  return static_cast<int>(s.current_take().clip.poses(s.current_row(), 0));
}

SubjectConfig config_for(const std::filesystem::path& source, bool loop = false) {
  SubjectConfig c;
  c.name = "s";
  c.source = source;
  c.loop = loop;
  return c;
}

TEST(SubjectName, FromTheFileStemSanitisedToTopicRules) {
  EXPECT_EQ(subject_name_from_path("/x/dataset-2_walk_normal_001.bvh"), "dataset-2_walk_normal_001");
  EXPECT_EQ(subject_name_from_path("/x/S5/walking_1.txt"), "walking_1");
  EXPECT_EQ(subject_name_from_path("my take (2).bvh"), "my_take__2_");
  EXPECT_EQ(subject_name_from_path(std::string(100, 'a') + ".bvh"), std::string(64, 'a'));
  test::TempDir dir;
  std::filesystem::create_directories(dir / "bandai2");
  EXPECT_EQ(subject_name_from_path(dir / "bandai2"), "bandai2");
  EXPECT_EQ(subject_name_from_path((dir / "bandai2").string() + "/"), "bandai2");
  for (const std::string name : {"my take (2)", "ü.bvh", ".."})
    EXPECT_TRUE(transport::is_valid_name(subject_name_from_path(name))) << name;
}

TEST(SubjectName, UniqueAddsASuffix) {
  EXPECT_EQ(unique_subject_name("walk", {}), "walk");
  EXPECT_EQ(unique_subject_name("walk", {"walk"}), "walk-2");
  EXPECT_EQ(unique_subject_name("walk", {"walk", "walk-2"}), "walk-3");
  const std::string long_name(64, 'a');
  EXPECT_EQ(unique_subject_name(long_name, {long_name}), std::string(62, 'a') + "-2");
}

TEST(LoadTake, BvhAndTextAndTheirErrors) {
  test::TempDir dir;
  test::write_text(dir / "t.bvh", test::tiny_bvh(5, 0.05));
  const auto take = load_take_file(dir / "t.bvh", {});
  EXPECT_EQ(take->clip.frame_count(), 5);
  EXPECT_DOUBLE_EQ(take->clip.frame_time_s, 0.05);
  EXPECT_EQ(take->layout.joint_count, 2);
  EXPECT_EQ(take->layout.skeleton_id, take->clip.skeleton.stable_id());

  EXPECT_EQ(error_of([&] { load_take_file(dir / "absent.bvh", {}); }).find((dir / "absent.bvh").string()), 0u);
  EXPECT_NE(error_of([&] { load_take_file(dir / "absent.txt", {}); }).find("absent.txt"), std::string::npos);
  test::write_text(dir / "t.csv", "1,2,3\n");
  EXPECT_NE(error_of([&] { load_take_file(dir / "t.csv", {}); }).find("unknown take format '.csv'"), std::string::npos);
  test::write_text(dir / "short.txt", "0,0,0\n");
  EXPECT_NE(error_of([&] { load_take_file(dir / "short.txt", {}); }).find("short.txt:1:"), std::string::npos);
}

TEST(LoadTake, H36mAtTwentyFiveOrFiftyFps) {
  STYLECAST_REQUIRE_DATA("h36m");
  const auto file = stylecast::test::data_dir() / "h36m" / "S5" / "walking_1.txt";
  const auto even = load_take_file(file, {25});
  const auto all = load_take_file(file, {50});
  EXPECT_DOUBLE_EQ(even->clip.frame_time_s, 0.04);
  EXPECT_DOUBLE_EQ(all->clip.frame_time_s, 0.02);
  EXPECT_EQ(even->clip.frame_count(), (all->clip.frame_count() + 1) / 2);
  EXPECT_EQ(even->layout.joint_count, 32);
  EXPECT_TRUE(even->clip.poses.row(1).isApprox(all->clip.poses.row(2)));
  EXPECT_THROW(load_take_file(file, {30}), InputError);
}

TEST(SliceClip, FromInclusiveToExclusive) {
  test::TempDir dir;
  test::write_text(dir / "t.bvh", test::tiny_bvh(10));
  const auto take = load_take_file(dir / "t.bvh", {});
  const auto slice = slice_clip(take->clip, 2, 5, "t.bvh");
  EXPECT_EQ(slice.frame_count(), 3);
  EXPECT_EQ(slice.poses(0, 0), 2.0);
  EXPECT_EQ(slice_clip(take->clip, 4, -1, "t.bvh").frame_count(), 6);
  EXPECT_NE(error_of([&] { slice_clip(take->clip, 5, 11, "t.bvh"); }).find("t.bvh: frames 5..11"), std::string::npos);
  EXPECT_THROW(slice_clip(take->clip, 5, 5, "t.bvh"), InputError);
  EXPECT_THROW(slice_clip(take->clip, 10, -1, "t.bvh"), InputError);
}

TEST(SubjectStream, PlaysOneFileAtItsFrameTimeThenEnds) {
  test::TempDir dir;
  test::write_text(dir / "t.bvh", test::tiny_bvh(3, 0.1));
  SubjectStream sut(config_for(dir / "t.bvh"), kOrigin, 2.0);
  for (int f = 0; f < 3; ++f) {
    ASSERT_FALSE(sut.finished());
    EXPECT_EQ(sut.next_frame(), static_cast<std::uint64_t>(f));
    EXPECT_EQ(sut.next_deadline(), kOrigin + f * 50ms);
    EXPECT_EQ(shown_frame(sut), f);
    sut.advance();
  }
  EXPECT_TRUE(sut.finished());
  EXPECT_EQ(sut.takes_started(), 1u);
}

TEST(SubjectStream, LoopsOverOneFileWithARisingFrameIndex) {
  test::TempDir dir;
  test::write_text(dir / "t.bvh", test::tiny_bvh(3, 0.1));
  SubjectConfig config = config_for(dir / "t.bvh", true);
  config.start_frame = 1;
  SubjectStream sut(config, kOrigin, 1.0);
  std::vector<int> shown;
  for (int i = 0; i < 7; ++i) {
    shown.push_back(shown_frame(sut));
    sut.advance();
  }
  EXPECT_EQ(shown, (std::vector<int>{1, 2, 0, 1, 2, 0, 1}));
  EXPECT_EQ(sut.next_frame(), 7u);
  EXPECT_EQ(sut.next_deadline(), kOrigin + 700ms);
  EXPECT_FALSE(sut.finished());
}

TEST(SubjectStream, PlaysADirectoryInNameOrderAndReanchorsOnANewFrameTime) {
  test::TempDir dir;
  test::write_text(dir / "b.bvh", test::tiny_bvh(2, 0.05));
  test::write_text(dir / "a.bvh", test::tiny_bvh(2, 0.1));
  test::write_text(dir / "notes.txt", "not a take\n");
  SubjectStream sut(config_for(dir.path()), kOrigin, 1.0);
  ASSERT_EQ(sut.takes().size(), 2u);
  EXPECT_EQ(sut.takes()[0].filename(), "a.bvh");
  sut.advance();
  sut.advance();  // into b.bvh: frame 2 keeps its deadline, the frames after follow at 0.05 s
  EXPECT_EQ(sut.current_take_index(), 1u);
  EXPECT_EQ(sut.next_deadline(), kOrigin + 200ms);
  sut.advance();
  EXPECT_EQ(sut.next_deadline(), kOrigin + 250ms);
  sut.advance();
  EXPECT_TRUE(sut.finished());
  EXPECT_EQ(sut.takes_started(), 2u);
}

TEST(SubjectStream, SkipsATakeThatFailsToLoadAndSaysWhere) {
  test::TempDir dir;
  test::write_text(dir / "a.bvh", test::tiny_bvh(2));
  test::write_text(dir / "b.bvh", "HIERARCHY\nROOT Hips\n{\n");
  test::write_text(dir / "c.bvh", test::tiny_bvh(2));
  std::vector<std::string> errors;
  SubjectStream sut(config_for(dir.path()), kOrigin, 1.0, [&](const std::string& m) { errors.push_back(m); });
  for (int i = 0; i < 4; ++i) sut.advance();
  EXPECT_TRUE(sut.finished());
  EXPECT_EQ(sut.takes_started(), 2u);
  EXPECT_EQ(sut.takes_skipped(), 1u);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find((dir / "b.bvh").string() + ":"), std::string::npos) << errors[0];
}

TEST(SubjectStream, SkipUntilMovesToTheWallClockFrame) {
  test::TempDir dir;
  test::write_text(dir / "t.bvh", test::tiny_bvh(10, 0.1));
  SubjectStream sut(config_for(dir / "t.bvh", true), kOrigin, 1.0);
  sut.advance();
  EXPECT_EQ(sut.skip_until(kOrigin + 450ms), 4u);  // frames 1..4 skipped, 5 due at 0.5 s
  EXPECT_EQ(sut.next_frame(), 5u);
  EXPECT_EQ(shown_frame(sut), 5);
  EXPECT_EQ(sut.skip_until(kOrigin + 1200ms), 7u);  // across the loop: frame 12 shows file frame 2
  EXPECT_EQ(shown_frame(sut), 2);
}

TEST(SubjectStream, BadInputsNameTheFileAndTheScenarioLine) {
  test::TempDir dir;
  test::write_text(dir / "t.bvh", test::tiny_bvh(3));
  SubjectConfig config = config_for(dir / "t.bvh");
  config.start_frame = 3;
  EXPECT_NE(error_of([&] { SubjectStream(config, kOrigin, 1.0); }).find("start frame 3 is not one of its 3 frames"),
            std::string::npos);
  config = config_for(dir / "absent.bvh");
  config.origin = "s.yaml:7";
  EXPECT_EQ(error_of([&] { SubjectStream(config, kOrigin, 1.0); }),
            "s.yaml:7: subject 's': " + (dir / "absent.bvh").string() + ": no such file");
  std::filesystem::create_directories(dir / "empty");
  EXPECT_NE(error_of([&] { SubjectStream(config_for(dir / "empty"), kOrigin, 1.0); }).find("has no .bvh takes"),
            std::string::npos);
}

TEST(SubjectStream, StartClockRestartsFrameZero) {
  test::TempDir dir;
  test::write_text(dir / "t.bvh", test::tiny_bvh(3, 0.1));
  SubjectStream sut(config_for(dir / "t.bvh"), kOrigin, 1.0);
  sut.start_clock(kOrigin + 5s);
  EXPECT_EQ(sut.next_deadline(), kOrigin + 5s);
  sut.advance();
  EXPECT_THROW(sut.start_clock(kOrigin), std::logic_error);
}

}  // namespace
}  // namespace stylecast::sim
