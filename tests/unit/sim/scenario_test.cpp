// Scenario files and --style-demo arguments: what they mean, and errors that name file:line.
#include <gtest/gtest.h>

#include "scenario.hpp"
#include "sim_test_files.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::sim {
namespace {

const std::filesystem::path kBase = "/scenarios";

Scenario parse(const std::string& yaml) { return parse_scenario(yaml, "s.yaml", kBase); }

// The error of parsing `yaml`, "" when it parses.
std::string error_of(const std::string& yaml) {
  try {
    (void)parse(yaml);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Scenario, TheIssueExampleParses) {
  const Scenario sut = parse(
      "subjects:\n"
      "  walker: {bvh: ../shared/data/bandai2/dataset-2_walk_normal_001.bvh, loop: true}\n"
      "events:\n"
      "  - {at: 5.0, subject: walker, style_demo: {bvh: elderly.bvh, from: 0, to: 60}}\n"
      "  - {at: 10.0, subject: walker, style_preset: elderly}\n"
      "  - {at: 15.0, subject: walker, style_clear: true}\n");
  ASSERT_EQ(sut.subjects.size(), 1u);
  EXPECT_EQ(sut.subjects[0].name, "walker");
  EXPECT_EQ(sut.subjects[0].source, std::filesystem::path("/shared/data/bandai2/dataset-2_walk_normal_001.bvh"));
  EXPECT_TRUE(sut.subjects[0].loop);
  EXPECT_EQ(sut.subjects[0].origin, "s.yaml:2");
  ASSERT_EQ(sut.events.size(), 3u);
  EXPECT_EQ(sut.events[0].action, StyleAction::kDemonstration);
  EXPECT_EQ(sut.events[0].demo.path, kBase / "elderly.bvh");
  EXPECT_EQ(sut.events[0].demo.from, 0);
  EXPECT_EQ(sut.events[0].demo.to, 60);
  EXPECT_EQ(sut.events[0].origin, "s.yaml:4");
  EXPECT_EQ(sut.events[1].action, StyleAction::kPreset);
  EXPECT_EQ(sut.events[1].preset, "elderly");
  EXPECT_DOUBLE_EQ(sut.events[1].at_s, 10.0);
  EXPECT_EQ(sut.events[2].action, StyleAction::kClear);
}

TEST(Scenario, BlockStyleH36mSubjectsAndEventsInTimeOrder) {
  const Scenario sut = parse(
      "subjects:\n"
      "  actor:\n"
      "    h36m: /data/h36m/S5/walking_1.txt\n"
      "    fps: 50\n"
      "    start_frame: 100\n"
      "events:\n"
      "  - at: 2\n"
      "    subject: actor\n"
      "    style_preset: proud\n"
      "  - at: 1\n"
      "    subject: actor\n"
      "    style_demo: {h36m: S1/walking_1.txt, name: walk}\n");
  ASSERT_EQ(sut.subjects.size(), 1u);
  EXPECT_EQ(sut.subjects[0].source, std::filesystem::path("/data/h36m/S5/walking_1.txt"));
  EXPECT_EQ(sut.subjects[0].clip_options.h36m_fps, 50);
  EXPECT_EQ(sut.subjects[0].start_frame, 100);
  EXPECT_FALSE(sut.subjects[0].loop);
  ASSERT_EQ(sut.events.size(), 2u);
  EXPECT_DOUBLE_EQ(sut.events[0].at_s, 1.0);
  EXPECT_EQ(sut.events[0].demo.name, "walk");
  EXPECT_EQ(sut.events[0].demo.to, -1) << "no 'to': to the end";
  EXPECT_EQ(sut.events[1].preset, "proud");
}

TEST(Scenario, EventsOnlyIsAScenarioForCommandLineSubjects) {
  const Scenario sut = parse("events:\n  - {at: 0, subject: walk, style_clear: true}\n");
  EXPECT_TRUE(sut.subjects.empty());
  EXPECT_EQ(sut.events.size(), 1u);
}

TEST(Scenario, ErrorsNameTheFileAndLine) {
  struct Case {
    const char* yaml;
    const char* expected;
  };
  const Case cases[] = {
      {"subjects:\n  walker:\n    bvh: a.bvh\n    loops: true\n", "s.yaml:4: unknown key 'loops' in subject 'walker'"},
      {"? [subjects]\n: 1\n", "s.yaml:1: a key must be a plain name"},
      {"subjects:\n  walker: {bvh: a.bvh}\nevent:\n  - {}\n", "s.yaml:3: unknown key 'event'"},
      {"subjects:\n  walker: {loop: true}\n", "s.yaml:2: subject 'walker' needs exactly one of 'bvh'"},
      {"subjects:\n  walker: {bvh: a.bvh, h36m: b.txt}\n", "s.yaml:2: subject 'walker' needs exactly one of"},
      {"subjects:\n  \"walk er\": {bvh: a.bvh}\n", "s.yaml:2: subject name 'walk er'"},
      {"subjects:\n  walker: {bvh: a.bvh, fps: 50}\n", "s.yaml:2: fps applies to h36m subjects only"},
      {"subjects:\n  actor: {h36m: a.txt, fps: 30}\n", "s.yaml:2: fps must be 25"},
      {"subjects:\n  walker: {bvh: a.bvh, start_frame: -3}\n", "s.yaml:2: start_frame must be >= 0"},
      {"subjects:\n  walker: {bvh: a.bvh, loop: sometimes}\n", "s.yaml:2: loop must be true or false, not 'sometimes'"},
      {"events:\n  - {subject: w, style_clear: true}\n", "s.yaml:2: an event needs 'at'"},
      {"events:\n  - {at: soon, subject: w, style_clear: true}\n", "s.yaml:2: at must be a time in seconds, not 'soon'"},
      {"events:\n  - {at: -1, subject: w, style_clear: true}\n", "s.yaml:2: at must be a time >= 0 s"},
      {"events:\n  - {at: 1, style_clear: true}\n", "s.yaml:2: an event needs 'subject'"},
      {"events:\n\n  - {at: 1, subject: w, style_preset: x, style_clear: true}\n",
       "s.yaml:3: an event needs exactly one of style_demo, style_preset, style_clear"},
      {"events:\n  - {at: 1, subject: w, style_clear: false}\n", "s.yaml:2: style_clear must be true"},
      {"events:\n  - {at: 1, subject: w, style_demo: {bvh: d.bvh, from: 50, to: 10}}\n",
       "s.yaml:2: to (10) must be after from (50)"},
      {"events:\n  - at: 1\n    subject: w\n    style_demo:\n      file: d.bvh\n",
       "s.yaml:5: unknown key 'file' in style_demo"},
      {"events:\n  - {at: 1, subject: w, style_demo: d.bvh}\n", "s.yaml:2: style_demo must be a mapping"},
      {"events: {at: 1}\n", "s.yaml:1: 'events' must be a list"},
      {"subjects:\n  walker: {bvh: a.bvh\n", "s.yaml:3: YAML:"},
      {"", "s.yaml: the scenario is empty"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.yaml);
    const std::string error = error_of(c.yaml);
    EXPECT_NE(error.find(c.expected), std::string::npos) << "got: " << error;
  }
}

TEST(Scenario, LoadResolvesPathsAgainstTheScenarioDirectory) {
  test::TempDir dir;
  std::filesystem::create_directories(dir / "sub");
  test::write_text(dir / "sub" / "s.yaml", "subjects:\n  walker: {bvh: ../takes/walk.bvh}\n");
  const Scenario sut = load_scenario(dir / "sub" / "s.yaml");
  ASSERT_EQ(sut.subjects.size(), 1u);
  EXPECT_EQ(sut.subjects[0].source, dir / "takes" / "walk.bvh");
  EXPECT_EQ(sut.subjects[0].origin, (dir / "sub" / "s.yaml").string() + ":2");
  EXPECT_THROW(load_scenario(dir / "absent.yaml"), InputError);
}

TEST(DemoArgument, FileRangeAndSubject) {
  DemoArgument sut = parse_demo_argument("takes/elderly.bvh");
  EXPECT_FALSE(sut.subject);
  EXPECT_EQ(sut.demo.path, "takes/elderly.bvh");
  EXPECT_EQ(sut.demo.from, 0);
  EXPECT_EQ(sut.demo.to, -1);

  sut = parse_demo_argument("walker=takes/elderly.bvh:10:70");
  EXPECT_EQ(sut.subject, "walker");
  EXPECT_EQ(sut.demo.path, "takes/elderly.bvh");
  EXPECT_EQ(sut.demo.from, 10);
  EXPECT_EQ(sut.demo.to, 70);

  // Colons and '=' that are not a range or a subject stay in the path.
  sut = parse_demo_argument("dir/a=b/x:y.bvh");
  EXPECT_FALSE(sut.subject);
  EXPECT_EQ(sut.demo.path, "dir/a=b/x:y.bvh");

  EXPECT_THROW(parse_demo_argument("a.bvh:70:10"), InputError);
  EXPECT_THROW(parse_demo_argument("walker="), InputError);
  try {
    parse_demo_argument("a.bvh:5:5");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--style-demo: 'a.bvh:5:5'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace stylecast::sim
