#include "stylecast/launch/supervisor.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <map>
#include <stdexcept>
#include <system_error>

extern char** environ;

namespace stylecast::launch {
namespace {

using Clock = std::chrono::steady_clock;

constexpr std::size_t kMaxLineBytes = 64 * 1024;                // a longer line is cut and written in pieces
constexpr auto kDrainTime = std::chrono::milliseconds(300);     // for output after the last process ended
constexpr auto kMaxPollWait = std::chrono::milliseconds(1000);

// The self-pipe: signal handlers write the signal number, the loop reads it.
int g_signal_pipe[2] = {-1, -1};

extern "C" void on_signal(int signal_number) {
  const int saved = errno;
  const unsigned char byte = static_cast<unsigned char>(signal_number);
  [[maybe_unused]] const ssize_t n = ::write(g_signal_pipe[1], &byte, 1);
  errno = saved;
}

std::string signal_name(int s) {
  switch (s) {
    case SIGHUP: return "SIGHUP";
    case SIGINT: return "SIGINT";
    case SIGQUIT: return "SIGQUIT";
    case SIGILL: return "SIGILL";
    case SIGABRT: return "SIGABRT";
    case SIGBUS: return "SIGBUS";
    case SIGFPE: return "SIGFPE";
    case SIGKILL: return "SIGKILL";
    case SIGSEGV: return "SIGSEGV";
    case SIGPIPE: return "SIGPIPE";
    case SIGALRM: return "SIGALRM";
    case SIGTERM: return "SIGTERM";
    default: return "signal " + std::to_string(s);
  }
}

std::string seconds_text(std::chrono::milliseconds ms) {
  const double s = static_cast<double>(ms.count()) / 1000.0;
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%g", s);
  return buffer;
}

}  // namespace

std::string describe_exit(const ProcessOutcome& outcome) {
  if (outcome.signal)
    return "was killed by signal " + std::to_string(*outcome.signal) + " (" + signal_name(*outcome.signal) + ")";
  if (outcome.exit_code) return "exited with " + std::to_string(*outcome.exit_code);
  return "did not start";
}

struct Supervisor::Child {
  ProcessOutcome outcome;
  bool running = false;
  bool required = true;
  struct Stream {
    int fd = -1;
    int target_fd = -1;
    std::string pending;  // bytes after the last newline
  };
  Stream streams[2];
};

namespace {

class Output {
 public:
  explicit Output(const SupervisorOptions& options) : options_(options) {}

  void write_all(int fd, const std::string& text) {
    if (broken_[fd == options_.stderr_fd ? 1 : 0]) return;
    std::size_t done = 0;
    while (done < text.size()) {
      const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
      } else if (n < 0 && errno == EINTR) {
        continue;
      } else if (n < 0 && errno == EAGAIN) {
        pollfd p{fd, POLLOUT, 0};
        ::poll(&p, 1, 100);
      } else {
        broken_[fd == options_.stderr_fd ? 1 : 0] = true;  // EPIPE: nobody reads; keep supervising
        return;
      }
    }
  }

  void log(const std::string& line) { write_all(options_.stderr_fd, "launch: " + line + "\n"); }
  void verbose(const std::string& line) {
    if (options_.verbose) log(line);
  }

 private:
  const SupervisorOptions& options_;
  bool broken_[2] = {false, false};
};

std::string command_line(const std::string& executable, const std::vector<std::string>& arguments) {
  std::string out = executable;
  for (const std::string& a : arguments) {
    const bool plain = !a.empty() && a.find_first_of(" \t\n'\"\\$*?;&|<>()") == std::string::npos;
    out += " ";
    if (plain) {
      out += a;
    } else {
      out += "'";
      for (char c : a) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
      out += "'";
    }
  }
  return out;
}

}  // namespace

Supervisor::Supervisor(std::vector<ProcessSpec> processes, std::vector<std::string> executables,
                       SupervisorOptions options)
    : processes_(std::move(processes)), executables_(std::move(executables)), options_(options) {
  if (processes_.size() != executables_.size())
    throw std::invalid_argument("Supervisor: one resolved executable per process");
}

LaunchOutcome Supervisor::run() {
  Output out(options_);
  LaunchOutcome result;
  std::vector<Child> children(processes_.size());

  if (::pipe2(g_signal_pipe, O_CLOEXEC | O_NONBLOCK) != 0)
    throw std::system_error(errno, std::generic_category(), "launch: cannot create a pipe");
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  struct sigaction old_int {}, old_term {}, old_chld {}, old_pipe {};
  sigaction(SIGINT, &action, &old_int);
  sigaction(SIGTERM, &action, &old_term);
  sigaction(SIGCHLD, &action, &old_chld);
  struct sigaction ignore {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  sigaction(SIGPIPE, &ignore, &old_pipe);

  bool stopping = false;
  int stop_signals = 0;
  Clock::time_point kill_deadline = Clock::time_point::max();
  Clock::time_point drain_deadline = Clock::time_point::max();

  auto signal_groups = [&](int signal_number) {
    for (Child& c : children)
      if (c.running && ::kill(-c.outcome.pid, signal_number) != 0 && errno == ESRCH)
        ::kill(c.outcome.pid, signal_number);  // not (yet) a group leader
  };
  auto begin_stop = [&](int signal_number) {
    if (stopping) return;
    stopping = true;
    signal_groups(signal_number);
    kill_deadline = Clock::now() + options_.grace;
  };

  for (std::size_t i = 0; i < processes_.size(); ++i) {
    children[i].outcome.name = processes_[i].name;
    children[i].required = processes_[i].required;
  }

  // ---- start, in file order
  const pid_t launcher_pid = ::getpid();
  for (std::size_t i = 0; i < processes_.size() && !stopping; ++i) {
    const ProcessSpec& spec = processes_[i];
    Child& child = children[i];

    // Everything the child needs is built before fork(): after it, only async-signal-safe calls.
    std::vector<std::string> env_strings;
    std::map<std::string, std::size_t> env_index;
    for (char** e = environ; e && *e; ++e) {
      const std::string entry(*e);
      const std::string key = entry.substr(0, entry.find('='));
      if (env_index.count(key)) continue;
      env_index[key] = env_strings.size();
      env_strings.push_back(entry);
    }
    auto set_env = [&](const std::string& key, const std::string& value) {
      const auto it = env_index.find(key);
      if (it != env_index.end()) {
        env_strings[it->second] = key + "=" + value;
      } else {
        env_index[key] = env_strings.size();
        env_strings.push_back(key + "=" + value);
      }
    };
    if (!env_index.count("PYTHONUNBUFFERED")) set_env("PYTHONUNBUFFERED", "1");  // Python children: lines as they come
    for (const auto& [key, value] : spec.environment) set_env(key, value);
    std::vector<char*> envp;
    for (std::string& s : env_strings) envp.push_back(s.data());
    envp.push_back(nullptr);
    std::vector<std::string> arg_strings;
    arg_strings.push_back(spec.executable);
    arg_strings.insert(arg_strings.end(), spec.arguments.begin(), spec.arguments.end());
    std::vector<char*> argv;
    for (std::string& s : arg_strings) argv.push_back(s.data());
    argv.push_back(nullptr);
    const std::string& exe = executables_[i];
    const std::string cwd = spec.working_directory.string();

    int out_pipe[2], err_pipe[2], status_pipe[2];
    if (::pipe2(out_pipe, O_CLOEXEC) != 0 || ::pipe2(err_pipe, O_CLOEXEC) != 0 || ::pipe2(status_pipe, O_CLOEXEC) != 0)
      throw std::system_error(errno, std::generic_category(), "launch: cannot create a pipe");
    const int dev_null = ::open("/dev/null", O_RDONLY | O_CLOEXEC);

    const pid_t pid = ::fork();
    if (pid == 0) {
      ::setpgid(0, 0);
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != launcher_pid) ::_exit(127);  // the launcher died before prctl
      if (dev_null >= 0) ::dup2(dev_null, 0);
      ::dup2(out_pipe[1], 1);
      ::dup2(err_pipe[1], 2);
      int error = 0;
      if (::chdir(cwd.c_str()) != 0) {
        error = -errno;  // negative: chdir, positive: execve
      } else {
        struct sigaction dfl {};
        dfl.sa_handler = SIG_DFL;
        sigemptyset(&dfl.sa_mask);
        for (int s : {SIGINT, SIGTERM, SIGCHLD, SIGPIPE, SIGHUP, SIGQUIT}) ::sigaction(s, &dfl, nullptr);
        sigset_t none;
        sigemptyset(&none);
        ::sigprocmask(SIG_SETMASK, &none, nullptr);
        ::execve(exe.c_str(), argv.data(), envp.data());
        error = errno;
      }
      [[maybe_unused]] const ssize_t n = ::write(status_pipe[1], &error, sizeof(error));
      ::_exit(127);
    }
    ::close(out_pipe[1]);
    ::close(err_pipe[1]);
    ::close(status_pipe[1]);
    if (dev_null >= 0) ::close(dev_null);
    if (pid < 0) {
      const int error = errno;
      ::close(out_pipe[0]);
      ::close(err_pipe[0]);
      ::close(status_pipe[0]);
      out.log("cannot start '" + spec.name + "' (" + spec.origin + "): fork: " + std::strerror(error));
      result.exit_code = kLaunchBadFile;
      result.reason = "start";
      begin_stop(SIGTERM);
      break;
    }
    ::setpgid(pid, pid);  // here too, so the group exists before any signal to it (EACCES after exec: fine)
    int exec_error = 0;
    ssize_t got;
    do {
      got = ::read(status_pipe[0], &exec_error, sizeof(exec_error));
    } while (got < 0 && errno == EINTR);
    ::close(status_pipe[0]);
    child.outcome.pid = pid;
    if (got == static_cast<ssize_t>(sizeof(exec_error))) {
      int status = 0;
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      ::close(out_pipe[0]);
      ::close(err_pipe[0]);
      const bool in_chdir = exec_error < 0;
      out.log("cannot start '" + spec.name + "' (" + spec.origin + "): " +
              (in_chdir ? "cwd " + cwd : exe) + ": " + std::strerror(in_chdir ? -exec_error : exec_error));
      result.exit_code = kLaunchBadFile;
      result.reason = "start";
      begin_stop(SIGTERM);
      break;
    }
    child.running = true;
    child.outcome.started = true;
    child.streams[0] = {out_pipe[0], options_.stdout_fd, {}};
    child.streams[1] = {err_pipe[0], options_.stderr_fd, {}};
    for (auto& s : child.streams) ::fcntl(s.fd, F_SETFL, ::fcntl(s.fd, F_GETFL) | O_NONBLOCK);
    out.verbose("started '" + spec.name + "' (pid " + std::to_string(pid) + "): " + command_line(exe, spec.arguments));
  }

  const Clock::time_point start = Clock::now();
  const Clock::time_point duration_deadline =
      options_.duration ? start + *options_.duration : Clock::time_point::max();

  auto emit = [&](Child& c, Child::Stream& s, bool final_flush) {
    std::size_t begin = 0;
    for (;;) {
      const std::size_t nl = s.pending.find('\n', begin);
      if (nl == std::string::npos) break;
      out.write_all(s.target_fd, "[" + c.outcome.name + "] " + s.pending.substr(begin, nl - begin + 1));
      begin = nl + 1;
    }
    s.pending.erase(0, begin);
    if ((final_flush && !s.pending.empty()) || s.pending.size() >= kMaxLineBytes) {
      out.write_all(s.target_fd, "[" + c.outcome.name + "] " + s.pending + "\n");
      s.pending.clear();
    }
  };
  auto close_stream = [&](Child& c, Child::Stream& s) {
    emit(c, s, true);
    ::close(s.fd);
    s.fd = -1;
  };
  auto on_exit = [&](Child& c) {
    const std::string what = describe_exit(c.outcome);
    if (stopping) {
      out.verbose("'" + c.outcome.name + "' " + what);
      return;
    }
    const bool failed = c.outcome.signal.has_value() || c.outcome.exit_code.value_or(0) != 0;
    if (c.required) {
      result.reason = "required";
      if (failed) {
        result.exit_code = kLaunchRequiredFailed;
        out.log("required process '" + c.outcome.name + "' " + what + "; stopping everything");
      } else {
        out.log("required process '" + c.outcome.name + "' finished (exit 0); stopping everything");
      }
      begin_stop(SIGTERM);
    } else {
      out.log("process '" + c.outcome.name + "' " + what + " (not required: the others keep running)");
    }
  };

  std::vector<pollfd> fds;
  std::vector<std::pair<Child*, Child::Stream*>> owners;
  for (;;) {
    const bool any_running = std::any_of(children.begin(), children.end(), [](const Child& c) { return c.running; });
    const bool any_open = std::any_of(children.begin(), children.end(), [](const Child& c) {
      return c.streams[0].fd >= 0 || c.streams[1].fd >= 0;
    });
    const Clock::time_point now = Clock::now();
    if (!any_running) {
      if (!stopping && result.reason.empty()) result.reason = "finished";
      if (!any_open) break;
      if (drain_deadline == Clock::time_point::max()) drain_deadline = now + kDrainTime;
      if (now >= drain_deadline) break;  // a grandchild holds a pipe: it is killed below
    }
    if (!stopping && now >= duration_deadline) {
      out.log("--duration " + seconds_text(*options_.duration) + " s reached; stopping everything");
      result.reason = "duration";
      begin_stop(SIGTERM);
    }
    if (stopping && now >= kill_deadline) {
      for (Child& c : children) {
        if (!c.running) continue;
        out.log("'" + c.outcome.name + "' did not stop within " + seconds_text(options_.grace) +
                " s; sending SIGKILL");
        c.outcome.killed_after_grace = true;
      }
      signal_groups(SIGKILL);
      kill_deadline = Clock::time_point::max();
    }

    Clock::time_point wake = std::min({now + kMaxPollWait, kill_deadline, drain_deadline});
    if (!stopping) wake = std::min(wake, duration_deadline);
    const auto wait = std::chrono::ceil<std::chrono::milliseconds>(std::max(wake - now, Clock::duration::zero()));

    fds.clear();
    owners.clear();
    fds.push_back({g_signal_pipe[0], POLLIN, 0});
    owners.emplace_back(nullptr, nullptr);
    for (Child& c : children)
      for (auto& s : c.streams)
        if (s.fd >= 0) {
          fds.push_back({s.fd, POLLIN, 0});
          owners.emplace_back(&c, &s);
        }
    const int ready = ::poll(fds.data(), fds.size(), static_cast<int>(wait.count()));
    if (ready < 0 && errno != EINTR) throw std::system_error(errno, std::generic_category(), "launch: poll");

    if (ready > 0 && (fds[0].revents & POLLIN)) {
      unsigned char bytes[64];
      ssize_t n;
      while ((n = ::read(g_signal_pipe[0], bytes, sizeof(bytes))) > 0) {
        for (ssize_t k = 0; k < n; ++k) {
          const int s = bytes[k];
          if (s != SIGINT && s != SIGTERM) continue;
          ++stop_signals;
          if (stop_signals == 1 && !stopping) {
            out.log(signal_name(s) + " received; forwarding it to every process (again to kill at once)");
            result.reason = "signal";
            begin_stop(s);
          } else if (stop_signals == 1) {
            out.log(signal_name(s) + " received while stopping; forwarding it (again to kill at once)");
            signal_groups(s);
          } else {
            out.log(signal_name(s) + " received again; killing every process");
            signal_groups(SIGKILL);
            kill_deadline = Clock::time_point::max();
          }
        }
      }
    }
    for (std::size_t k = 1; ready > 0 && k < fds.size(); ++k) {
      if (!(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      auto [c, s] = owners[k];
      char buffer[16384];
      const ssize_t n = ::read(s->fd, buffer, sizeof(buffer));
      if (n > 0) {
        s->pending.append(buffer, static_cast<std::size_t>(n));
        emit(*c, *s, false);
      } else if (n == 0 || (errno != EINTR && errno != EAGAIN)) {
        close_stream(*c, *s);
      }
    }

    // Reap (SIGCHLD only says that something happened).
    for (Child& c : children) {
      if (!c.running) continue;
      int status = 0;
      const pid_t r = ::waitpid(c.outcome.pid, &status, WNOHANG);
      if (r != c.outcome.pid) continue;
      c.running = false;
      if (WIFSIGNALED(status)) {
        c.outcome.signal = WTERMSIG(status);
        c.outcome.exit_code = 128 + WTERMSIG(status);
      } else {
        c.outcome.exit_code = WEXITSTATUS(status);
      }
      on_exit(c);
    }
  }

  // Whatever a process left behind in its group (a shell's background job) goes now.
  for (Child& c : children) {
    if (c.outcome.started) ::kill(-c.outcome.pid, SIGKILL);
    for (auto& s : c.streams)
      if (s.fd >= 0) close_stream(c, s);
  }

  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  sigaction(SIGCHLD, &old_chld, nullptr);
  sigaction(SIGPIPE, &old_pipe, nullptr);
  ::close(g_signal_pipe[0]);
  ::close(g_signal_pipe[1]);
  g_signal_pipe[0] = g_signal_pipe[1] = -1;

  for (Child& c : children) result.processes.push_back(c.outcome);
  return result;
}

}  // namespace stylecast::launch
