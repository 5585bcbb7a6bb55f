#pragma once
// Files that multi-process tests share with their children: a scratch directory, and the
// endpoint file a process writes once it has bound (`--endpoint-file`).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>

#include "child_process.hpp"

namespace stylecast::test {

/// A fresh directory under the system temp dir (named by prefix, pid and a counter, so tests in
/// parallel never share one), removed with everything in it on destruction.
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "stylecast_test_") {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            (prefix + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline std::string read_text(const std::filesystem::path& file) {
  std::ifstream is(file);
  std::stringstream ss;
  ss << is.rdbuf();
  return ss.str();
}

/// Waits for `file` to hold an endpoint (the process writes it once bound); empty when the
/// process exits first or `timeout` passes.
inline std::string wait_endpoint(const std::filesystem::path& file, ChildProcess& process,
                                 std::chrono::milliseconds timeout) {
  using namespace std::chrono_literals;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    std::string e = read_text(file);
    while (!e.empty() && (e.back() == '\n' || e.back() == ' ')) e.pop_back();
    if (!e.empty()) return e;
    if (process.wait_for_exit(0ms)) break;
    std::this_thread::sleep_for(10ms);
  }
  return {};
}

}  // namespace stylecast::test
