// stylecast launch FILE.yaml: starts the processes of a launch file (simulator, node, scorer,
// anything), prefixes their output with their names, stops them together. Compare
// `ros2 launch`. Format: docs/launch.md; the logic is stylecast_launch.
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <system_error>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/launch/launch_file.hpp"
#include "stylecast/launch/supervisor.hpp"

#ifndef STYLECAST_DATA_DIR
#define STYLECAST_DATA_DIR "../shared/data"
#endif
#ifndef STYLECAST_SOURCE_DIR
#define STYLECAST_SOURCE_DIR "."
#endif

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;
namespace ln = stylecast::launch;

struct LaunchOptions {
  std::string file;
  double duration_s = 0;
  double grace_s = 5;
  bool quiet = false;
  bool dry_run = false;
};

fs::path binary_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::current_path() : exe.parent_path();
}

// A private scratch directory for ${expanded:} copies, removed on the way out.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = (fs::temp_directory_path() / "stylecast-launch-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr)
      throw std::system_error(errno, std::generic_category(), "cannot create a temporary directory");
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::string quoted_command(const std::string& exe, const std::vector<std::string>& args) {
  std::string out = exe;
  for (const std::string& a : args) {
    const bool plain = !a.empty() && a.find_first_of(" \t\n'\"\\$*?;&|<>()") == std::string::npos;
    out += plain ? " " + a : " '" + a + "'";
  }
  return out;
}

void run_launch(const LaunchOptions& opt) {
  const std::vector<fs::path> data_candidates = {fs::path(STYLECAST_DATA_DIR), fs::path(STYLECAST_SOURCE_DIR) / "data"};
  const char* env_data = std::getenv("STYLECAST_DATA");
  const fs::path data_root =
      ln::find_data_root(env_data ? std::optional<std::string>(env_data) : std::nullopt, data_candidates);

  ScratchDir scratch;
  auto allocator = std::make_shared<ln::EndpointAllocator>();
  ln::LaunchContext context;
  context.data_root = data_root;
  context.bin_dir = binary_dir();
  context.allocate_endpoint = [allocator] { return allocator->allocate(); };
  context.scratch_dir = scratch.path();
  fs::path launch_dir = fs::absolute(opt.file).parent_path();
  ln::Expander expander(context, launch_dir);
  const ln::LaunchFile file = ln::load_launch_file(opt.file, expander);

  if (const auto missing = ln::missing_data(file, data_root); !missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "'" : ", '") + m + "'";
    std::cerr << "launch: " << opt.file << " needs the motion data " << list << " in " << data_root.string()
              << ", which is not there: run scripts/fetch-data (downloads into data/) or set STYLECAST_DATA=DIR"
              << std::endl;
    throw ExitRequest{ln::kLaunchMissingData};
  }

  const char* path_env = std::getenv("PATH");
  std::vector<std::string> executables;
  for (const ln::ProcessSpec& p : file.processes) {
    std::string search = path_env ? path_env : "/usr/bin:/bin";
    for (const auto& [key, value] : p.environment)
      if (key == "PATH") search = value;
    executables.push_back(ln::resolve_executable(p, launch_dir, search).string());
  }

  if (opt.dry_run) {
    std::cout << "data " << data_root.string() << "\n";
    for (const auto& [name, endpoint] : expander.endpoints()) std::cout << "endpoint " << name << " " << endpoint << "\n";
    for (std::size_t i = 0; i < file.processes.size(); ++i) {
      const ln::ProcessSpec& p = file.processes[i];
      std::cout << "process " << p.name << (p.required ? " (required)" : " (not required)") << " in "
                << p.working_directory.string() << ": " << quoted_command(executables[i], p.arguments) << "\n";
      for (const auto& [key, value] : p.environment) std::cout << "  env " << key << "=" << value << "\n";
    }
    return;
  }

  allocator->release();  // the processes bind these ports now
  ln::SupervisorOptions sopt;
  if (opt.duration_s > 0)
    sopt.duration = std::chrono::milliseconds(static_cast<long long>(opt.duration_s * 1000.0 + 0.5));
  sopt.grace = std::chrono::milliseconds(static_cast<long long>(opt.grace_s * 1000.0 + 0.5));
  sopt.verbose = !opt.quiet;
  ln::Supervisor supervisor(file.processes, executables, sopt);
  const ln::LaunchOutcome outcome = supervisor.run();
  if (!opt.quiet) {
    std::string summary;
    for (const auto& p : outcome.processes)
      if (p.started) summary += (summary.empty() ? "" : ", ") + p.name + " " + ln::describe_exit(p);
    std::cerr << "launch: done (" << outcome.reason << "): " << summary << std::endl;
  }
  if (outcome.exit_code != 0) throw ExitRequest{outcome.exit_code};
}

}  // namespace

void add_launch_commands(CLI::App& app) {
  auto opt = std::make_shared<LaunchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "launch", "Start the processes of a launch file (simulator, node, scorer, ...) and supervise them together");
  cmd->add_option("file", opt->file, "Launch file (YAML, docs/launch.md), e.g. launch/demo.yaml")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--duration", opt->duration_s, "Stop everything after S seconds (default: until Ctrl-C)")
      ->check(stylecast::cli::positive());
  cmd->add_option("--grace", opt->grace_s, "Seconds from SIGTERM to SIGKILL when stopping")
      ->capture_default_str()
      ->check(stylecast::cli::non_negative());
  cmd->add_flag("-q,--quiet", opt->quiet, "Only the processes' output and the launcher's errors");
  cmd->add_flag("--dry-run", opt->dry_run,
                "Print the data root, the endpoints chosen and each process's command line; start nothing");
  cmd->footer(
      "Each process runs in its own process group with stdin from /dev/null; every line it writes is\n"
      "printed with its name in front ('[sim] ...') on the launcher's stdout or stderr, as it wrote it.\n"
      "Launcher lines start with 'launch: '. Ctrl-C or SIGTERM is forwarded to every process (a second\n"
      "one kills at once). When a required process ends (processes are required unless\n"
      "'required: false'), or --duration passes, everything gets SIGTERM, then SIGKILL after --grace.\n"
      "Variables in exec/args/env/cwd: ${data} (the data root: $STYLECAST_DATA, else ../shared/data\n"
      "beside the repository, else data/ from scripts/fetch-data), ${bin} (this binary's directory),\n"
      "${dir} (the launch file's directory), ${endpoint:NAME} (a free tcp://127.0.0.1:PORT, the same\n"
      "for the same NAME), ${env:NAME}, ${expanded:FILE} (a temporary copy of FILE with its variables\n"
      "expanded, e.g. a simulator scenario). Processes run in the launch file's directory.\n"
      "Exit codes: 0 --duration reached, Ctrl-C/SIGTERM, or every process ended; 1 bad launch file (file:line)\n"
      "or a process could not be started; 2 bad command line; 3 a required process exited non-zero or was\n"
      "killed (the line 'launch: required process NAME exited with N' says which); 4 requires_data missing.");
  cmd->callback([opt] { run_launch(*opt); });
}

}  // namespace stylecast::tools
