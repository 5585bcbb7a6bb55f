#pragma once
// Launch files (format: docs/launch.md): the processes `stylecast launch` starts, with their
// arguments, environment and whether the launch stops when one of them ends. Variables in
// strings (${data}, ${bin}, ${dir}, ${endpoint:NAME}, ${env:NAME}, ${expanded:FILE}) are
// expanded while parsing, so every error (unknown key, bad variable, unset environment
// variable) names the file and line before anything is started.
//
// This header is what a launch file means; starting and supervising the processes is
// supervisor.hpp.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace stylecast::launch {

/// One process of a launch file, variables expanded.
struct ProcessSpec {
  std::string name;        ///< [A-Za-z0-9_.-]{1,64}, unique in the file: the output prefix "[name] "
  std::string executable;  ///< as written: a path (relative to the launch file) or a name looked up in PATH
  std::vector<std::string> arguments;  ///< argv[1..]
  /// Added to (or replacing in) the launcher's environment, in file order.
  std::vector<std::pair<std::string, std::string>> environment;
  /// true: when it ends, everything stops (exit 3 from the launcher unless it exited 0).
  bool required = true;
  std::filesystem::path working_directory;  ///< absolute; default the launch file's directory
  std::string origin;                       ///< "demo.yaml:12", where the process is declared
};

struct LaunchFile {
  std::filesystem::path path;
  std::string description;
  /// Folders of the data root the launch needs (e.g. "bandai2"): checked by missing_data().
  std::vector<std::string> requires_data;
  std::vector<ProcessSpec> processes;
};

/// Hands out free local TCP endpoints: binds a socket to 127.0.0.1 port 0 and reads the port
/// the kernel chose. Sockets stay bound (so one launch never gets the same port twice) until
/// release(), which the launcher calls just before starting the processes.
/// There is a small window between release() and the process binding in which another
/// program could take the port; the process then fails to bind and says so.
class EndpointAllocator {
 public:
  EndpointAllocator() = default;
  ~EndpointAllocator();
  EndpointAllocator(const EndpointAllocator&) = delete;
  EndpointAllocator& operator=(const EndpointAllocator&) = delete;

  /// "tcp://127.0.0.1:PORT". Throws std::system_error when no socket can be bound.
  std::string allocate();
  /// Closes the held sockets (idempotent).
  void release();

 private:
  std::vector<int> sockets_;
};

/// What the variables of a launch file expand to.
struct LaunchContext {
  std::filesystem::path data_root;  ///< ${data}
  std::filesystem::path bin_dir;    ///< ${bin}: the directory of the stylecast binary
  /// ${endpoint:NAME}: called once per distinct NAME; the same NAME always gives the same
  /// endpoint within one parse. Default: EndpointAllocator::allocate of an internal allocator.
  std::function<std::string()> allocate_endpoint;
  /// ${env:NAME}; default: std::getenv.
  std::function<std::optional<std::string>(const std::string&)> getenv;
  /// Where ${expanded:FILE} writes its copies (created when first needed). Empty: no
  /// ${expanded:} allowed.
  std::filesystem::path scratch_dir;
};

/// Expands the variables of one string. `launch_dir` is ${dir} and the base of relative
/// ${expanded:} paths. Throws std::invalid_argument with a sentence (no file:line; the
/// caller adds it) for an unknown variable, an unterminated "${", an unset ${env:}.
/// "$${" is a literal "${"; any other '$' is kept as it is (shell scripts stay readable).
class Expander {
 public:
  Expander(LaunchContext context, std::filesystem::path launch_dir);

  std::string expand(std::string_view text);

  /// Endpoints handed out so far, by name.
  const std::map<std::string, std::string>& endpoints() const { return endpoints_; }
  /// Copies written by ${expanded:}.
  const std::vector<std::filesystem::path>& expanded_files() const { return expanded_files_; }

 private:
  std::string value_of(const std::string& variable);
  std::string expand_file(const std::string& relative);

  LaunchContext context_;
  std::filesystem::path launch_dir_;
  std::map<std::string, std::string> endpoints_;
  std::vector<std::filesystem::path> expanded_files_;
  int expansion_depth_ = 0;
  std::shared_ptr<EndpointAllocator> own_allocator_;
};

/// Parses launch-file YAML; `source` is its path (errors read "source:line: ..."), relative
/// paths are relative to source's directory. Throws InputError for malformed YAML, unknown
/// or missing keys, wrong types, invalid or duplicate names, and bad variables.
LaunchFile parse_launch_file(std::string_view text, const std::filesystem::path& source, Expander& expander);

/// Reads and parses a launch file (InputError "FILE: cannot read" when it cannot be read).
LaunchFile load_launch_file(const std::filesystem::path& path, Expander& expander);

/// The data root: $STYLECAST_DATA when set (even if it does not exist: the user asked for
/// it), otherwise the first of `candidates` that is a directory, otherwise the last
/// candidate (where scripts/fetch-data puts the data). @pre !candidates.empty()
std::filesystem::path find_data_root(const std::optional<std::string>& stylecast_data_env,
                                     const std::vector<std::filesystem::path>& candidates);

/// The entries of requires_data that are not folders of data_root.
std::vector<std::string> missing_data(const LaunchFile& file, const std::filesystem::path& data_root);

/// The executable a process runs: a path with a '/' (relative ones against the launch
/// file's directory) or the first match in `search_path` (PATH syntax). Throws InputError
/// (spec.origin) when there is no such executable file.
std::filesystem::path resolve_executable(const ProcessSpec& spec, const std::filesystem::path& launch_dir,
                                         std::string_view search_path);

/// True for 1..64 characters of [A-Za-z0-9_.-] (the process names).
bool is_valid_process_name(std::string_view name);

}  // namespace stylecast::launch
