#pragma once
// A child process for multi-process tests: started with fork and exec, its stdout and stderr
// sent to files, killed and reaped by the destructor, and killed by the kernel when the test
// process dies (PR_SET_PDEATHSIG), so that no process outlives a test, even one that aborts.
#include <signal.h>
#include <sys/prctl.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace stylecast::test {

class ChildProcess {
 public:
  /// Starts `argv[0]` (a path) with `argv`; stdout and stderr go to the two files.
  /// Throws std::runtime_error when the process cannot be spawned.
  ChildProcess(const std::vector<std::string>& argv, const std::filesystem::path& stdout_file,
               const std::filesystem::path& stderr_file) {
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const std::string out_path = stdout_file.string(), err_path = stderr_file.string();
    // exec's errno comes back through a close-on-exec pipe: EOF means the program runs.
    int report[2];
    if (::pipe2(report, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe2: ") + std::strerror(errno));
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ < 0) {
      const int e = errno;
      ::close(report[0]);
      ::close(report[1]);
      throw std::runtime_error("fork " + argv[0] + ": " + std::strerror(e));
    }
    if (pid_ == 0) {
      // The child, until exec: async-signal-safe calls only. It dies with the test process
      // (even one that aborts, whose destructors never run), so nothing outlives a test.
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(127);
      const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (out >= 0) ::dup2(out, STDOUT_FILENO);
      if (err >= 0) ::dup2(err, STDERR_FILENO);
      ::execve(args[0], args.data(), environ);
      const int e = errno;
      (void)!::write(report[1], &e, sizeof e);
      ::_exit(127);
    }
    ::close(report[1]);
    int exec_errno = 0;
    ssize_t n = 0;
    do {
      n = ::read(report[0], &exec_errno, sizeof exec_errno);
    } while (n < 0 && errno == EINTR);
    ::close(report[0]);
    if (n == static_cast<ssize_t>(sizeof exec_errno)) {
      int status = 0;
      ::waitpid(pid_, &status, 0);
      pid_ = -1;
      throw std::runtime_error("exec " + argv[0] + ": " + std::strerror(exec_errno));
    }
  }

  ~ChildProcess() {
    if (!exited()) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }

  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }

  void send_signal(int signal_number) {
    if (!exited()) ::kill(pid_, signal_number);
  }

  /// Waits up to `timeout` for the process to end; its exit code (128 + signal when a signal
  /// ended it), nullopt when it is still running.
  std::optional<int> wait_for_exit(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (exit_code_) return exit_code_;
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return exit_code_;
      }
      if (r < 0 && errno != EINTR) throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
      if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

 private:
  bool exited() { return wait_for_exit(std::chrono::milliseconds(0)).has_value(); }

  pid_t pid_ = -1;
  std::optional<int> exit_code_;
};

}  // namespace stylecast::test
