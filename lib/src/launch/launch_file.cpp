#include "stylecast/launch/launch_file.hpp"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include <yaml-cpp/yaml.h>

#include "stylecast/common/error.hpp"
#include "stylecast/common/yaml_keys.hpp"

namespace stylecast::launch {
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------
// Endpoints

EndpointAllocator::~EndpointAllocator() { release(); }

std::string EndpointAllocator::allocate() {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::system_error(errno, std::generic_category(), "cannot create a socket for a free port");
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof(address);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    const int error = errno;
    ::close(fd);
    throw std::system_error(error, std::generic_category(), "cannot bind 127.0.0.1:0 for a free port");
  }
  sockets_.push_back(fd);
  return "tcp://127.0.0.1:" + std::to_string(ntohs(address.sin_port));
}

void EndpointAllocator::release() {
  for (const int fd : sockets_) ::close(fd);
  sockets_.clear();
}

// ---------------------------------------------------------------------------------------
// Variables

namespace {

constexpr int kMaxExpansionDepth = 4;  // ${expanded:} inside an expanded file, and so on

std::string read_text_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), "cannot read the file");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::size_t line_at(std::string_view text, std::size_t offset) {
  return 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + std::min(offset, text.size()), '\n'));
}

const char* const kVariableList = "${data}, ${bin}, ${dir}, ${endpoint:NAME}, ${env:NAME}, ${expanded:FILE}";

}  // namespace

Expander::Expander(LaunchContext context, fs::path launch_dir)
    : context_(std::move(context)), launch_dir_(std::move(launch_dir)) {
  if (!context_.allocate_endpoint) {
    own_allocator_ = std::make_shared<EndpointAllocator>();
    context_.allocate_endpoint = [allocator = own_allocator_] { return allocator->allocate(); };
  }
  if (!context_.getenv) {
    context_.getenv = [](const std::string& name) -> std::optional<std::string> {
      const char* value = std::getenv(name.c_str());
      return value ? std::optional<std::string>(value) : std::nullopt;
    };
  }
}

std::string Expander::expand(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    if (text.compare(i, 3, "$${") == 0) {
      out += "${";
      i += 3;
      continue;
    }
    if (text.compare(i, 2, "${") != 0) {
      out += text[i++];
      continue;
    }
    const std::size_t close = text.find('}', i + 2);
    if (close == std::string_view::npos)
      throw std::invalid_argument("unterminated '${' in '" + std::string(text) + "' (write $${ for a literal ${)");
    out += value_of(std::string(text.substr(i + 2, close - i - 2)));
    i = close + 1;
  }
  return out;
}

std::string Expander::value_of(const std::string& variable) {
  const std::size_t colon = variable.find(':');
  const std::string kind = variable.substr(0, colon);
  const std::string argument = colon == std::string::npos ? std::string() : variable.substr(colon + 1);
  const bool has_argument = colon != std::string::npos;
  auto no_argument = [&] {
    if (has_argument) throw std::invalid_argument("${" + kind + "} takes no argument (got '${" + variable + "}')");
  };
  auto need_argument = [&] {
    if (argument.empty()) throw std::invalid_argument("${" + kind + ":...} needs a name (got '${" + variable + "}')");
  };
  if (kind == "data") {
    no_argument();
    return context_.data_root.string();
  }
  if (kind == "bin") {
    no_argument();
    return context_.bin_dir.string();
  }
  if (kind == "dir") {
    no_argument();
    return launch_dir_.string();
  }
  if (kind == "endpoint") {
    need_argument();
    if (!is_valid_process_name(argument))
      throw std::invalid_argument("endpoint name '" + argument + "' must be 1-64 characters of [A-Za-z0-9_.-]");
    auto it = endpoints_.find(argument);
    if (it == endpoints_.end()) it = endpoints_.emplace(argument, context_.allocate_endpoint()).first;
    return it->second;
  }
  if (kind == "env") {
    need_argument();
    const auto value = context_.getenv(argument);
    if (!value) throw std::invalid_argument("environment variable '" + argument + "' is not set");
    return *value;
  }
  if (kind == "expanded") {
    need_argument();
    return expand_file(argument);
  }
  throw std::invalid_argument("unknown variable '${" + variable + "}' (known: " + kVariableList + ")");
}

std::string Expander::expand_file(const std::string& relative) {
  if (context_.scratch_dir.empty()) throw std::invalid_argument("${expanded:" + relative + "}: no scratch directory");
  if (expansion_depth_ >= kMaxExpansionDepth)
    throw std::invalid_argument("${expanded:" + relative + "}: expanded files nested more than " +
                                std::to_string(kMaxExpansionDepth) + " deep");
  const fs::path source = fs::path(relative).is_absolute() ? fs::path(relative) : launch_dir_ / relative;
  std::string text;
  try {
    text = read_text_file(source);
  } catch (const InputError&) {
    throw std::invalid_argument("${expanded:" + relative + "}: cannot read " + source.string());
  }
  // Expand line by line so an error in the file names its own line.
  std::string out;
  std::size_t start = 0;
  ++expansion_depth_;
  try {
    while (start <= text.size()) {
      const std::size_t end = std::min(text.find('\n', start), text.size());
      try {
        out += expand(std::string_view(text).substr(start, end - start));
      } catch (const std::invalid_argument& e) {
        throw InputError(source.string(), line_at(text, start), e.what());
      }
      if (end < text.size()) out += '\n';
      start = end + 1;
    }
  } catch (...) {
    --expansion_depth_;
    throw;
  }
  --expansion_depth_;
  fs::create_directories(context_.scratch_dir);
  fs::path target = context_.scratch_dir / source.filename();
  for (int n = 2; std::find(expanded_files_.begin(), expanded_files_.end(), target) != expanded_files_.end(); ++n)
    target = context_.scratch_dir / (source.stem().string() + "-" + std::to_string(n) + source.extension().string());
  std::ofstream os(target, std::ios::binary);
  os << out;
  if (!os) throw std::invalid_argument("${expanded:" + relative + "}: cannot write " + target.string());
  expanded_files_.push_back(target);
  return target.string();
}

bool is_valid_process_name(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
           c == '-';
  });
}

// ---------------------------------------------------------------------------------------
// The launch-file reader

namespace {

using yaml::line_of;

class LaunchReader {
 public:
  LaunchReader(fs::path source, Expander& expander)
      : source_(std::move(source)), dir_(source_.parent_path()), expander_(expander) {
    if (dir_.empty()) dir_ = ".";
    dir_ = fs::absolute(dir_).lexically_normal();
  }

  LaunchFile read(const YAML::Node& root) {
    LaunchFile file;
    file.path = source_;
    if (!root.IsDefined() || root.IsNull()) fail(root, "the launch file is empty (expected 'processes')");
    if (!root.IsMap()) fail(root, "the launch file must be a mapping with 'processes'");
    check_keys(root, {"description", "requires_data", "processes"}, "the launch file");
    if (const YAML::Node d = root["description"]) file.description = scalar(d, "'description'");
    if (const YAML::Node r = root["requires_data"]) {
      if (!r.IsSequence()) fail(r, "'requires_data' must be a list of data folders, e.g. [bandai2]");
      for (const YAML::Node& entry : r) {
        const std::string folder = scalar(entry, "an entry of 'requires_data'");
        if (folder.empty() || folder.find("..") != std::string::npos || fs::path(folder).is_absolute())
          fail(entry, "'requires_data' entries are folders of the data root, such as bandai2 (got '" + folder + "')");
        file.requires_data.push_back(folder);
      }
    }
    const YAML::Node processes = root["processes"];
    if (!processes) fail(root, "missing key 'processes' (a list of processes to start)");
    if (!processes.IsSequence() || processes.size() == 0)
      fail(processes, "'processes' must be a non-empty list of {name, exec, args, env, required, cwd}");
    std::set<std::string> names;
    for (const YAML::Node& p : processes) {
      ProcessSpec spec = read_process(p);
      if (!names.insert(spec.name).second) fail(p["name"], "duplicate process name '" + spec.name + "'");
      file.processes.push_back(std::move(spec));
    }
    return file;
  }

 private:
  [[noreturn]] void fail(const YAML::Node& node, const std::string& message) const {
    throw InputError(source_.string(), line_of(node), message);
  }

  void check_keys(const YAML::Node& map, std::initializer_list<const char*> allowed, const std::string& what) const {
    yaml::check_keys(map, allowed, what, source_.string());
  }

  std::string scalar(const YAML::Node& node, const std::string& what) const {
    if (!node.IsScalar()) fail(node, what + " must be a single value (a string or number)");
    return node.Scalar();
  }

  std::string expanded(const YAML::Node& node, const std::string& what) {
    const std::string text = scalar(node, what);
    try {
      return expander_.expand(text);
    } catch (const std::invalid_argument& e) {
      fail(node, what + ": " + e.what());
    }
  }

  ProcessSpec read_process(const YAML::Node& p) {
    if (!p.IsMap()) fail(p, "each process must be a mapping {name, exec, args, env, required, cwd}");
    check_keys(p, {"name", "exec", "args", "env", "required", "cwd"}, "a process");
    ProcessSpec spec;
    spec.origin = source_.string() + ":" + std::to_string(line_of(p));
    const YAML::Node name = p["name"];
    if (!name) fail(p, "a process needs a 'name' (the prefix of its output lines)");
    spec.name = scalar(name, "'name'");
    if (!is_valid_process_name(spec.name))
      fail(name, "process name '" + spec.name + "' must be 1-64 characters of [A-Za-z0-9_.-]");
    const std::string what = "process '" + spec.name + "'";
    const YAML::Node exec = p["exec"];
    if (!exec) fail(p, what + " needs 'exec' (the program to run)");
    spec.executable = expanded(exec, what + " 'exec'");
    if (spec.executable.empty()) fail(exec, what + ": 'exec' is empty");
    if (const YAML::Node args = p["args"]) {
      if (!args.IsSequence()) fail(args, what + ": 'args' must be a list, e.g. [--pub, \"${endpoint:sim}\"]");
      for (const YAML::Node& a : args) spec.arguments.push_back(expanded(a, what + " argument"));
    }
    if (const YAML::Node env = p["env"]) {
      if (!env.IsMap()) fail(env, what + ": 'env' must be a mapping NAME: value");
      for (const auto& entry : env) {
        const std::string key = scalar(entry.first, what + " environment name");
        if (key.empty() || key.find('=') != std::string::npos)
          fail(entry.first, what + ": invalid environment variable name '" + key + "'");
        spec.environment.emplace_back(key, expanded(entry.second, what + " env " + key));
      }
    }
    if (const YAML::Node required = p["required"]) {
      if (!required.IsScalar()) fail(required, what + ": 'required' must be true or false");
      try {
        spec.required = required.as<bool>();
      } catch (const YAML::Exception&) {
        fail(required, what + ": 'required' must be true or false (got '" + required.Scalar() + "')");
      }
    }
    spec.working_directory = dir_;
    if (const YAML::Node cwd = p["cwd"]) {
      const fs::path c = expanded(cwd, what + " 'cwd'");
      spec.working_directory = (c.is_absolute() ? c : dir_ / c).lexically_normal();
      // error_code: a path the OS cannot even look up (too long, a loop of links) is no
      // directory either, not a filesystem_error.
      std::error_code ec;
      if (!fs::is_directory(spec.working_directory, ec))
        fail(cwd, what + ": 'cwd' " + spec.working_directory.string() + " is not a directory" +
                      (ec && ec != std::errc::no_such_file_or_directory ? " (" + ec.message() + ")" : ""));
    }
    return spec;
  }

  fs::path source_;
  fs::path dir_;
  Expander& expander_;
};

}  // namespace

LaunchFile parse_launch_file(std::string_view text, const fs::path& source, Expander& expander) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    throw InputError(source.string(), e.mark.line >= 0 ? static_cast<std::size_t>(e.mark.line) + 1 : 0,
                     "YAML: " + e.msg);
  }
  try {
    return LaunchReader(source, expander).read(root);
  } catch (const YAML::Exception& e) {
    throw InputError(source.string(), e.mark.line >= 0 ? static_cast<std::size_t>(e.mark.line) + 1 : 0, e.msg);
  }
}

LaunchFile load_launch_file(const fs::path& path, Expander& expander) {
  return parse_launch_file(read_text_file(path), path, expander);
}

fs::path find_data_root(const std::optional<std::string>& stylecast_data_env, const std::vector<fs::path>& candidates) {
  if (stylecast_data_env && !stylecast_data_env->empty()) return fs::absolute(*stylecast_data_env).lexically_normal();
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (fs::is_directory(c, ec)) return fs::absolute(c).lexically_normal();
  }
  return fs::absolute(candidates.back()).lexically_normal();
}

std::vector<std::string> missing_data(const LaunchFile& file, const fs::path& data_root) {
  std::vector<std::string> missing;
  for (const std::string& folder : file.requires_data) {
    std::error_code ec;
    if (!fs::is_directory(data_root / folder, ec)) missing.push_back(folder);
  }
  return missing;
}

fs::path resolve_executable(const ProcessSpec& spec, const fs::path& launch_dir, std::string_view search_path) {
  auto executable = [](const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
  };
  if (spec.executable.find('/') != std::string::npos) {
    const fs::path p = fs::path(spec.executable).is_absolute() ? fs::path(spec.executable) : launch_dir / spec.executable;
    if (executable(p)) return p.lexically_normal();
    std::error_code ec;
    throw InputError(spec.origin, "process '" + spec.name + "': " + p.lexically_normal().string() +
                                      (fs::exists(p, ec) ? " is not an executable file" : " does not exist"));
  }
  std::size_t start = 0;
  while (start <= search_path.size()) {
    const std::size_t end = std::min(search_path.find(':', start), search_path.size());
    const std::string dir(search_path.substr(start, end - start));
    const fs::path p = fs::path(dir.empty() ? "." : dir) / spec.executable;
    if (executable(p)) return fs::absolute(p).lexically_normal();
    start = end + 1;
  }
  throw InputError(spec.origin, "process '" + spec.name + "': '" + spec.executable + "' not found in PATH");
}

}  // namespace stylecast::launch
