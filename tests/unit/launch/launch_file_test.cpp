// Launch files: structure, defaults, variables, and errors that name the file and line.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "process_files.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/launch/launch_file.hpp"

namespace stylecast::launch {
namespace {

namespace fs = std::filesystem;

using test::TempDir;

void write_text(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Endpoints 1, 2, ... in order of first use, and a fixed environment: the tests do not
// depend on free ports or the caller's variables.
LaunchContext fake_context(const fs::path& scratch = {}) {
  auto counter = std::make_shared<int>(0);
  LaunchContext c;
  c.data_root = "/data/root";
  c.bin_dir = "/opt/stylecast/bin";
  c.allocate_endpoint = [counter] { return "tcp://127.0.0.1:" + std::to_string(40000 + ++*counter); };
  c.getenv = [](const std::string& name) -> std::optional<std::string> {
    if (name == "HOME") return std::string("/home/robot");
    return std::nullopt;
  };
  c.scratch_dir = scratch;
  return c;
}

// The InputError message of parsing `text` as /launch/test.yaml, or "" when it parses.
std::string parse_error(const std::string& text) {
  Expander sut(fake_context(), "/launch");
  try {
    (void)parse_launch_file(text, "/launch/test.yaml", sut);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(LaunchFile, ParsesProcessesWithTheirDefaults) {
  Expander expander(fake_context(), "/launch");
  const LaunchFile sut = parse_launch_file(
      "description: two\n"
      "requires_data: [bandai2]\n"
      "processes:\n"
      "  - name: sim\n"
      "    exec: ${bin}/stylecast-sim\n"
      "    args: [--bvh, \"${data}/bandai2\", --rate, 2]\n"
      "  - name: tail\n"
      "    exec: sleep\n"
      "    args: [10]\n"
      "    env: {A: one, B: \"${env:HOME}/x\"}\n"
      "    required: false\n",
      "/launch/demo.yaml", expander);
  EXPECT_EQ(sut.description, "two");
  EXPECT_EQ(sut.requires_data, std::vector<std::string>{"bandai2"});
  ASSERT_EQ(sut.processes.size(), 2u);
  const ProcessSpec& sim = sut.processes[0];
  EXPECT_EQ(sim.name, "sim");
  EXPECT_EQ(sim.executable, "/opt/stylecast/bin/stylecast-sim");
  EXPECT_EQ(sim.arguments, (std::vector<std::string>{"--bvh", "/data/root/bandai2", "--rate", "2"}));
  EXPECT_TRUE(sim.required);                         // required unless said otherwise
  EXPECT_EQ(sim.working_directory, fs::path("/launch"));  // the launch file's directory
  EXPECT_EQ(sim.origin, "/launch/demo.yaml:4");
  const ProcessSpec& tail = sut.processes[1];
  EXPECT_FALSE(tail.required);
  ASSERT_EQ(tail.environment.size(), 2u);
  EXPECT_EQ(tail.environment[0], std::make_pair(std::string("A"), std::string("one")));
  EXPECT_EQ(tail.environment[1], std::make_pair(std::string("B"), std::string("/home/robot/x")));
}

TEST(LaunchFile, CwdIsRelativeToTheLaunchFile) {
  TempDir dir;
  fs::create_directories(dir.path() / "work");
  Expander expander(fake_context(), dir.path());
  const LaunchFile sut = parse_launch_file("processes:\n  - {name: a, exec: sh, cwd: work}\n",
                                           dir.path() / "x.yaml", expander);
  EXPECT_EQ(sut.processes[0].working_directory, (dir.path() / "work").lexically_normal());
}

TEST(Expander, SameEndpointNameGivesTheSameEndpointAndNamesDiffer) {
  Expander sut(fake_context(), "/launch");
  const std::string a1 = sut.expand("${endpoint:sim}");
  const std::string b = sut.expand("--sub=${endpoint:node}");
  const std::string a2 = sut.expand("${endpoint:sim}");
  EXPECT_EQ(a1, "tcp://127.0.0.1:40001");
  EXPECT_EQ(a2, a1);
  EXPECT_EQ(b, "--sub=tcp://127.0.0.1:40002");
  EXPECT_EQ(sut.endpoints().size(), 2u);
}

TEST(Expander, ExpandsEveryVariableAndKeepsOtherDollars) {
  Expander sut(fake_context(), "/launch");
  EXPECT_EQ(sut.expand("${data}/h36m ${bin} ${dir}"), "/data/root/h36m /opt/stylecast/bin /launch");
  EXPECT_EQ(sut.expand("echo $$ $HOME ${env:HOME}"), "echo $$ $HOME /home/robot");
  EXPECT_EQ(sut.expand("$${data} is literal"), "${data} is literal");
  EXPECT_EQ(sut.expand("no variables"), "no variables");
  EXPECT_EQ(sut.expand(""), "");
}

TEST(Expander, RejectsUnknownUnterminatedAndUnsetVariables) {
  Expander sut(fake_context(), "/launch");
  auto message = [&](const std::string& text) {
    try {
      sut.expand(text);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("${nope}").find("unknown variable '${nope}'"), std::string::npos) << message("${nope}");
  EXPECT_NE(message("${data").find("unterminated"), std::string::npos);
  EXPECT_NE(message("${env:UNSET_X}").find("environment variable 'UNSET_X' is not set"), std::string::npos);
  EXPECT_NE(message("${endpoint:}").find("needs a name"), std::string::npos);
  EXPECT_NE(message("${endpoint:a/b}").find("must be 1-64 characters"), std::string::npos);
  EXPECT_NE(message("${data:x}").find("takes no argument"), std::string::npos);
}

TEST(Expander, ExpandedFileIsACopyWithItsVariablesExpanded) {
  TempDir dir;
  write_text(dir.path() / "scenario.yaml", "walker:\n  bvh: ${data}/bandai2/walk.bvh\n  at: ${endpoint:sim}\n");
  Expander sut(fake_context(dir.path() / "scratch"), dir.path());
  const std::string sim = sut.expand("${endpoint:sim}");
  const fs::path copy = sut.expand("${expanded:scenario.yaml}");
  EXPECT_EQ(copy.parent_path(), dir.path() / "scratch");
  EXPECT_EQ(read_text(copy), "walker:\n  bvh: /data/root/bandai2/walk.bvh\n  at: " + sim + "\n");
  EXPECT_EQ(read_text(dir.path() / "scenario.yaml").find("/data/root"), std::string::npos);  // original untouched
}

TEST(Expander, ErrorInAnExpandedFileNamesThatFileAndLine) {
  TempDir dir;
  write_text(dir.path() / "scenario.yaml", "a: 1\nb: ${oops}\n");
  Expander sut(fake_context(dir.path() / "scratch"), dir.path());
  try {
    sut.expand("${expanded:scenario.yaml}");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), (dir.path() / "scenario.yaml").string());
    EXPECT_EQ(e.line(), 2u);
    EXPECT_NE(e.message().find("${oops}"), std::string::npos);
  }
}

TEST(LaunchFileErrors, NameTheFileAndLine) {
  EXPECT_EQ(parse_error("processes:\n  - name: a\n    exec: sh\n    argz: [1]\n"),
            "/launch/test.yaml:4: unknown key 'argz' in a process (expected one of: name, exec, args, env, required, "
            "cwd)");
  EXPECT_EQ(parse_error("processes:\n  - name: a\n    exec: sh\n    {x: 1}: 2\n"),
            "/launch/test.yaml:4: a key must be a plain name (not empty, a list or a mapping)");
  EXPECT_EQ(parse_error("proceses: []\n"),
            "/launch/test.yaml:1: unknown key 'proceses' in the launch file (expected one of: description, "
            "requires_data, processes)");
  EXPECT_EQ(parse_error("processes:\n  - {name: a, exec: sh}\n  - {name: a, exec: sh}\n"),
            "/launch/test.yaml:3: duplicate process name 'a'");
  EXPECT_EQ(parse_error("processes:\n  - {name: a, exec: sh, args: [\"${bogus}\"]}\n"),
            "/launch/test.yaml:2: process 'a' argument: unknown variable '${bogus}' (known: ${data}, ${bin}, ${dir}, "
            "${endpoint:NAME}, ${env:NAME}, ${expanded:FILE})");
  EXPECT_EQ(parse_error("processes:\n  - {name: a, exec: sh, required: perhaps}\n"),
            "/launch/test.yaml:2: process 'a': 'required' must be true or false (got 'perhaps')");
}

TEST(LaunchFileErrors, MissingOrMalformedPieces) {
  EXPECT_NE(parse_error("").find("the launch file is empty"), std::string::npos);
  EXPECT_NE(parse_error("description: x\n").find(":1: missing key 'processes'"), std::string::npos);
  EXPECT_NE(parse_error("processes: []\n").find("non-empty list"), std::string::npos);
  EXPECT_NE(parse_error("processes:\n  - {exec: sh}\n").find(":2: a process needs a 'name'"), std::string::npos);
  EXPECT_NE(parse_error("processes:\n  - {name: a}\n").find(":2: process 'a' needs 'exec'"), std::string::npos);
  EXPECT_NE(parse_error("processes:\n  - {name: 'a b', exec: sh}\n").find("must be 1-64 characters"),
            std::string::npos);
  EXPECT_NE(parse_error("processes:\n  - {name: a, exec: sh, args: x}\n").find("'args' must be a list"),
            std::string::npos);
  EXPECT_NE(parse_error("processes:\n  - {name: a, exec: sh, env: [x]}\n").find("'env' must be a mapping"),
            std::string::npos);
  EXPECT_NE(parse_error("requires_data: [../etc]\nprocesses:\n  - {name: a, exec: sh}\n").find(":1: 'requires_data'"),
            std::string::npos);
  EXPECT_NE(parse_error("processes:\n  - {name: a, exec: sh, cwd: /no/such/dir}\n").find("is not a directory"),
            std::string::npos);
  EXPECT_NE(parse_error("processes: [\n").find("/launch/test.yaml:"), std::string::npos);  // YAML syntax, with a line
}

// Found by tests/fuzz/fuzz_launch: a cwd the OS refuses to look up (ENAMETOOLONG) escaped as
// std::filesystem::filesystem_error instead of an InputError naming the file and line.
TEST(LaunchFileErrors, ACwdTooLongToLookUpIsNotADirectory) {
  const std::string cwd = "/" + std::string(5000, 'x');
  const std::string error = parse_error("processes:\n  - {name: a, exec: sh, cwd: " + cwd + "}\n");
  EXPECT_NE(error.find("/launch/test.yaml:2: process 'a': 'cwd' /xxx"), std::string::npos) << error;
  EXPECT_NE(error.find("is not a directory (File name too long)"), std::string::npos) << error;
}

TEST(DataRoot, EnvironmentWinsThenTheFirstExistingCandidate) {
  TempDir dir;
  fs::create_directories(dir.path() / "second");
  const std::vector<fs::path> candidates = {dir.path() / "first", dir.path() / "second", dir.path() / "third"};
  EXPECT_EQ(find_data_root(std::string("/env/data"), candidates), fs::path("/env/data"));
  EXPECT_EQ(find_data_root(std::nullopt, candidates), dir.path() / "second");
  EXPECT_EQ(find_data_root(std::string(), candidates), dir.path() / "second");  // empty: unset
  fs::remove(dir.path() / "second");
  EXPECT_EQ(find_data_root(std::nullopt, candidates), dir.path() / "third");  // none: where fetch-data puts it
}

TEST(DataRoot, MissingDataListsTheAbsentFolders) {
  TempDir dir;
  fs::create_directories(dir.path() / "bandai2");
  LaunchFile file;
  file.requires_data = {"bandai2", "h36m"};
  EXPECT_EQ(missing_data(file, dir.path()), std::vector<std::string>{"h36m"});
}

TEST(ResolveExecutable, PathsAgainstTheLaunchFileAndNamesInPath) {
  TempDir dir;
  write_text(dir.path() / "tool.sh", "#!/bin/sh\n");
  fs::permissions(dir.path() / "tool.sh", fs::perms::owner_all);
  write_text(dir.path() / "plain.txt", "x");
  ProcessSpec spec;
  spec.name = "t";
  spec.origin = "x.yaml:3";
  spec.executable = "./tool.sh";
  EXPECT_EQ(resolve_executable(spec, dir.path(), ""), dir.path() / "tool.sh");
  spec.executable = "tool.sh";
  EXPECT_EQ(resolve_executable(spec, "/", "/nonexistent:" + dir.path().string()), dir.path() / "tool.sh");
  spec.executable = "sh";
  EXPECT_TRUE(resolve_executable(spec, "/", "/usr/bin:/bin").is_absolute());
  spec.executable = "./plain.txt";
  try {
    (void)resolve_executable(spec, dir.path(), "");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "x.yaml:3: process 't': " + (dir.path() / "plain.txt").string() +
                                         " is not an executable file");
  }
  spec.executable = "no-such-program-xyz";
  try {
    (void)resolve_executable(spec, dir.path(), "/usr/bin");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "x.yaml:3: process 't': 'no-such-program-xyz' not found in PATH");
  }
}

TEST(EndpointAllocator, GivesDistinctFreeLocalPortsWhileHeld) {
  EndpointAllocator sut;
  std::set<std::string> seen;
  for (int i = 0; i < 20; ++i) {
    const std::string e = sut.allocate();
    EXPECT_EQ(e.rfind("tcp://127.0.0.1:", 0), 0u) << e;
    EXPECT_TRUE(seen.insert(e).second) << "duplicate " << e;
  }
  sut.release();
  sut.release();  // idempotent
}

}  // namespace
}  // namespace stylecast::launch
