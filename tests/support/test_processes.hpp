#pragma once
// The processes of one multi-process test, in one scratch directory: each started by name,
// its stdout/stderr in DIR/NAME.out and NAME.err, its endpoint file DIR/NAME.ep, all reaped
// when the test ends (ChildProcess). And the pair most tests begin with: a simulator replaying a
// take and a node predicting it.
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "child_process.hpp"
#include "integration_paths.hpp"
#include "process_files.hpp"

namespace stylecast::test {

class TestProcesses {
 public:
  explicit TestProcesses(const std::string& prefix) : dir(prefix) {}

  ChildProcess& start(const std::string& name, std::vector<std::string> argv) {
    auto p = std::make_unique<ChildProcess>(argv, dir / (name + ".out"), dir / (name + ".err"));
    return *(running[name] = std::move(p));
  }
  ChildProcess& operator[](const std::string& name) { return *running.at(name); }
  std::string log(const std::string& name) const { return read_text(dir / (name + ".err")); }
  std::string out(const std::string& name) const { return read_text(dir / (name + ".out")); }
  /// The endpoint NAME wrote to DIR/NAME.ep ("" when it did not within `timeout`).
  std::string endpoint(const std::string& name, std::chrono::milliseconds timeout = std::chrono::seconds(30)) {
    return wait_endpoint(dir / (name + ".ep"), *running.at(name), timeout);
  }
  std::filesystem::path file(const std::string& name) const { return dir / name; }

  /// A node NAME subscribed to `sub` with `model`, writing its endpoint for endpoint(NAME).
  ChildProcess& start_node(const std::string& name, const std::string& sub, const std::filesystem::path& model = kModel,
                           std::vector<std::string> more = {}) {
    std::vector<std::string> argv = {(kBin / "stylecast-node").string(), "--sub", sub, "--pub", "tcp://127.0.0.1:*",
                                     "--endpoint-file", file(name + ".ep").string(), "--model", model.string()};
    argv.insert(argv.end(), more.begin(), more.end());
    return start(name, argv);
  }
  /// Runs `stylecast ARGS...` to its end (60 s at most): its exit code (-1: still running) and stdout.
  std::pair<int, std::string> run_stylecast(const std::string& name, std::vector<std::string> args) {
    args.insert(args.begin(), (kBin / "stylecast").string());
    ChildProcess& p = start(name, args);
    const auto code = p.wait_for_exit(std::chrono::seconds(60));
    return {code.value_or(-1), out(name)};
  }

  /// "sim" replaying `take` as `subject` in a loop, and "node" predicting it with `model`;
  /// their endpoints, "" for one that did not start (its log says why).
  struct SimAndNode {
    std::string sim, node;
  };
  SimAndNode start_sim_and_node(const std::filesystem::path& take, const std::string& subject,
                                const std::filesystem::path& model = kModel) {
    start("sim", {(kBin / "stylecast-sim").string(), "--bvh", take.string(), "--subject", subject, "--loop", "--pub",
                  "tcp://127.0.0.1:*", "--endpoint-file", file("sim.ep").string(), "-q"});
    SimAndNode eps;
    eps.sim = endpoint("sim", std::chrono::seconds(20));
    if (eps.sim.empty()) return eps;
    start_node("node", eps.sim, model);
    eps.node = endpoint("node");
    return eps;
  }

  TempDir dir;

 private:
  std::map<std::string, std::unique_ptr<ChildProcess>> running;
};

}  // namespace stylecast::test
