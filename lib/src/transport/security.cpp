#include "stylecast/transport/security.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <zmq.hpp>

#include "context_state.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::transport {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kZ85KeyLength = 40;
constexpr std::size_t kBinaryKeyLength = 32;
// Curve25519's all-zero point has low order: a shared secret computed with it is zero, so a
// handshake "as" that key needs no secret at all. Never a key anyone should hold or list.
constexpr const char* kZeroKeyProblem = "an all-zero key (a low-order point: anyone can complete a handshake with it)";
constexpr const char* kZapEndpoint = "inproc://zeromq.zap.01";

std::string trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t");
  return std::string(text.substr(first, last - first + 1));
}

void require_curve() {
  if (!curve_available()) throw TransportError("this libzmq was built without CURVE security", ENOTSUP);
}

std::string z85_of(const void* binary_key) {
  char text[kZ85KeyLength + 1];
  if (zmq_z85_encode(text, static_cast<const std::uint8_t*>(binary_key), kBinaryKeyLength) == nullptr) return {};
  return std::string(text, kZ85KeyLength);
}

// ---------------------------------------------------------------------------------------
// Key files: a small subset of ZPL (rfc.zeromq.org/spec:4), as czmq's zcert writes it.

struct Entry {
  std::string value;
  std::size_t line = 0;
};

KeyFile parse_key_file(const std::string& source, std::istream& in, const std::string& stem) {
  std::string section;
  std::map<std::string, Entry> entries;  // "section/name"
  std::string text;
  std::size_t line_number = 0;
  while (std::getline(in, text)) {
    ++line_number;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    const std::string line = trim(text);
    if (line.empty() || line.front() == '#') continue;
    const bool indented = text.front() == ' ' || text.front() == '\t';
    if (!indented) {
      const bool name_like = std::all_of(line.begin(), line.end(), [](unsigned char c) {
        return std::isalnum(c) != 0 || c == '-' || c == '_' || c == '.';
      });
      if (!name_like)
        throw InputError(source, line_number,
                         "expected a section name (metadata, curve) at the start of the line, got '" + line + "'");
      section = line;
      continue;
    }
    const auto equals = line.find('=');
    if (equals == std::string::npos)
      throw InputError(source, line_number, "expected 'name = \"value\"' in section '" + section + "', got '" + line + "'");
    if (section.empty()) throw InputError(source, line_number, "an entry before any section (metadata or curve)");
    const std::string name = trim(std::string_view(line).substr(0, equals));
    std::string value = trim(std::string_view(line).substr(equals + 1));
    if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'')) {
      if (value.back() != value.front()) throw InputError(source, line_number, "unterminated quoted value of '" + name + "'");
      value = value.substr(1, value.size() - 2);
    }
    if (section == "curve" && name != "public-key" && name != "secret-key")
      throw InputError(source, line_number, "unknown entry '" + name + "' in section curve (public-key, secret-key)");
    const std::string key = section + "/" + name;
    if (entries.count(key) > 0)
      throw InputError(source, line_number, "'" + name + "' given twice in section " + section + " (first on line " +
                                                std::to_string(entries[key].line) + ")");
    entries[key] = Entry{value, line_number};
  }
  if (in.bad()) throw InputError(source, "cannot read the key file");

  auto key_entry = [&](const std::string& name) -> const Entry* {
    auto it = entries.find("curve/" + name);
    if (it == entries.end()) return nullptr;
    if (!is_z85_key(it->second.value))
      throw InputError(source, it->second.line,
                       name + ": expected 40 characters of Z85 (a CURVE key, as stylecast keygen writes), got " +
                           std::to_string(it->second.value.size()) + " characters");
    if (is_all_zero_key(it->second.value)) throw InputError(source, it->second.line, name + ": " + kZeroKeyProblem);
    return &it->second;
  };
  KeyFile file;
  const Entry* public_key = key_entry("public-key");
  if (public_key == nullptr) throw InputError(source, "no public-key in a 'curve' section: not a CURVE key file");
  file.public_key = public_key->value;
  if (const Entry* secret_key = key_entry("secret-key")) {
    if (curve_public_key(secret_key->value) != file.public_key)
      throw InputError(source, secret_key->line, "secret-key does not belong to the public-key of this file");
    file.secret_key = secret_key->value;
  }
  const auto name = entries.find("metadata/name");
  file.name = name != entries.end() && !name->second.value.empty() ? name->second.value : stem;
  return file;
}

// Whether a file's text is a key file (has a 'curve' section) rather than a list of keys.
bool has_curve_section(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trim(line) == "curve" && !line.empty() && line.front() != ' ' && line.front() != '\t') return true;
  }
  return false;
}

std::string read_whole(const fs::path& path, const char* what) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(path.string(), std::string("is a directory, expected ") + what);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), std::string("cannot open ") + what + ": " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void write_file(const fs::path& path, const std::string& text, mode_t mode, bool overwrite) {
  // Written to a temporary file created with its final mode, then renamed: a secret key is
  // never readable by others, and a crash leaves no half-written key file.
  const fs::path temporary = path.string() + ".tmp";
  ::unlink(temporary.c_str());
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) throw InputError(temporary.string(), std::string("cannot create: ") + std::strerror(errno));
  std::size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = errno;
      ::close(fd);
      ::unlink(temporary.c_str());
      throw InputError(temporary.string(), std::string("cannot write: ") + std::strerror(error));
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fchmod(fd, mode) != 0 || ::fsync(fd) != 0 || ::close(fd) != 0) {
    const int error = errno;
    ::unlink(temporary.c_str());
    throw InputError(temporary.string(), std::string("cannot write: ") + std::strerror(error));
  }
  // link() fails when the target exists, rename() replaces it.
  const int rc = overwrite ? ::rename(temporary.c_str(), path.c_str()) : ::link(temporary.c_str(), path.c_str());
  const int error = errno;
  ::unlink(temporary.c_str());
  if (rc != 0)
    throw InputError(path.string(), error == EEXIST ? "exists already (use --force to replace it)"
                                                    : std::string("cannot write: ") + std::strerror(error));
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Keys

bool curve_available() { return zmq_has("curve") != 0; }

bool is_z85_key(std::string_view text) {
  if (text.size() != kZ85KeyLength) return false;
  const std::string terminated(text);
  std::uint8_t binary[kBinaryKeyLength];
  return zmq_z85_decode(binary, terminated.c_str()) != nullptr;
}

bool is_all_zero_key(std::string_view text) {
  if (text.size() != kZ85KeyLength) return false;
  const std::string terminated(text);
  std::uint8_t binary[kBinaryKeyLength];
  if (zmq_z85_decode(binary, terminated.c_str()) == nullptr) return false;
  return std::all_of(std::begin(binary), std::end(binary), [](std::uint8_t b) { return b == 0; });
}

CurveKeyPair generate_curve_key_pair() {
  require_curve();
  char public_key[kZ85KeyLength + 1];
  char secret_key[kZ85KeyLength + 1];
  if (zmq_curve_keypair(public_key, secret_key) != 0)
    throw TransportError(std::string("zmq_curve_keypair: ") + zmq_strerror(zmq_errno()), zmq_errno());
  return {std::string(public_key, kZ85KeyLength), std::string(secret_key, kZ85KeyLength)};
}

std::string curve_public_key(std::string_view secret_key) {
  require_curve();
  if (!is_z85_key(secret_key)) throw std::invalid_argument("curve_public_key: not a 40-character Z85 key");
  const std::string secret(secret_key);
  char public_key[kZ85KeyLength + 1];
  if (zmq_curve_public(public_key, secret.c_str()) != 0)
    throw TransportError(std::string("zmq_curve_public: ") + zmq_strerror(zmq_errno()), zmq_errno());
  return std::string(public_key, kZ85KeyLength);
}

KeyFile read_key_file(const fs::path& path) {
  std::istringstream in(read_whole(path, "a CURVE key file"));
  return parse_key_file(path.string(), in, path.stem().string());
}

CurveKeyPair load_key_pair(const fs::path& path) {
  KeyFile file = read_key_file(path);
  if (file.secret_key.empty())
    throw InputError(path.string(), "no secret-key: this is a public key file (.pub); give the .key file of the pair");
  return {file.public_key, file.secret_key};
}

std::string load_public_key(const fs::path& path) { return read_key_file(path).public_key; }

std::string format_key_file(const std::string& name, const CurveKeyPair& keys, bool with_secret) {
  std::string text;
  if (with_secret)
    text += "#   stylecast CURVE key pair '" + name + "': keep this file secret (mode 0600)\n"
            "#   hand out " + name + ".pub, which holds the public key only\n";
  else
    text += "#   stylecast CURVE public key '" + name + "': put it in the allow-list of whoever accepts it\n";
  text += "metadata\n    name = \"" + name + "\"\ncurve\n    public-key = \"" + keys.public_key + "\"\n";
  if (with_secret) text += "    secret-key = \"" + keys.secret_key + "\"\n";
  return text;
}

KeyFilePaths write_key_files(const fs::path& dir, const std::string& name, const CurveKeyPair& keys, bool overwrite) {
  if (!is_valid_name(name)) throw InputError("--name", "'" + name + "': use 1-64 characters of [A-Za-z0-9_.-]");
  if (!is_z85_key(keys.public_key) || !is_z85_key(keys.secret_key))
    throw std::invalid_argument("write_key_files: the keys are not Z85");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir.string(), "cannot create the directory: " + ec.message());
  KeyFilePaths paths{dir / (name + ".key"), dir / (name + ".pub")};
  if (!overwrite)
    for (const fs::path& p : {paths.secret_file, paths.public_file})
      if (fs::exists(fs::symlink_status(p, ec))) throw InputError(p.string(), "exists already (use --force to replace it)");
  write_file(paths.secret_file, format_key_file(name, keys, true), 0600, overwrite);
  write_file(paths.public_file, format_key_file(name, keys, false), 0644, overwrite);
  return paths;
}

bool is_open_to_others(const fs::path& path) {
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) return false;
  return (info.st_mode & (S_IRWXG | S_IRWXO)) != 0;
}

// ---------------------------------------------------------------------------------------
// Allow-lists

AllowList AllowList::load(const fs::path& path) {
  AllowList list;
  list.source_ = path.string();
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(path, ec))
      if (entry.path().extension() == ".pub" && fs::is_regular_file(entry.path(), ec)) files.push_back(entry.path());
    if (ec) throw InputError(path.string(), "cannot list the allow-list directory: " + ec.message());
    std::sort(files.begin(), files.end());
    for (const fs::path& file : files) {
      const KeyFile key = read_key_file(file);
      list.add(key.public_key, key.name);
    }
    if (list.empty()) throw InputError(path.string(), "no *.pub key files in the allow-list directory");
    return list;
  }
  const std::string text = read_whole(path, "an allow-list (a directory of *.pub files, a key file or a list of keys)");
  if (has_curve_section(text)) {
    std::istringstream in(text);
    const KeyFile key = parse_key_file(path.string(), in, path.stem().string());
    list.add(key.public_key, key.name);
    return list;
  }
  std::istringstream in(text);
  std::string line;
  std::size_t line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string key, name;
    if (!(words >> key)) continue;
    // '#' is a Z85 digit: a line is a key when its first word is one, a comment otherwise.
    if (!is_z85_key(key)) {
      if (key.front() == '#') continue;
      throw InputError(path.string(), line_number,
                       "expected a 40-character Z85 public key (then optionally a name), got '" + key.substr(0, 60) +
                           "' (" + std::to_string(key.size()) + " characters)");
    }
    if (is_all_zero_key(key)) throw InputError(path.string(), line_number, kZeroKeyProblem);
    std::getline(words >> std::ws, name);
    name = trim(name);
    list.add(key, name.empty() ? path.stem().string() + ":" + std::to_string(line_number) : name);
  }
  if (list.empty()) throw InputError(path.string(), "no public keys in the allow-list file");
  return list;
}

void AllowList::add(const std::string& public_key, const std::string& name) {
  if (!is_z85_key(public_key)) throw std::invalid_argument("AllowList::add: not a 40-character Z85 key");
  if (is_all_zero_key(public_key)) throw std::invalid_argument(std::string("AllowList::add: ") + kZeroKeyProblem);
  keys_.emplace(public_key, name);
}

const std::string* AllowList::find(std::string_view public_key) const {
  const auto it = keys_.find(public_key);
  return it == keys_.end() ? nullptr : &it->second;
}

CurveOptions curve_server_options(const CurveKeyPair& own, std::string_view zap_domain) {
  CurveOptions curve;
  curve.role = CurveOptions::Role::kServer;
  curve.public_key = own.public_key;
  curve.secret_key = own.secret_key;
  curve.zap_domain = std::string(zap_domain);
  return curve;
}

CurveOptions curve_client_options(const CurveKeyPair& own, const std::string& server_public_key) {
  CurveOptions curve;
  curve.role = CurveOptions::Role::kClient;
  curve.public_key = own.public_key;
  curve.secret_key = own.secret_key;
  curve.server_key = server_public_key;
  return curve;
}

// ---------------------------------------------------------------------------------------
// ZAP authenticator

struct ZapAuthenticator::Impl {
  std::shared_ptr<detail::ContextState> context;
  std::vector<Policy> policies;
  zmq::socket_t handler;        // REP on kZapEndpoint; used by the thread only
  zmq::socket_t stop_receiver;  // PAIR; the thread wakes up on it to stop
  zmq::socket_t stop_sender;    // PAIR; the destructor sends on it
  std::thread thread;

  mutable std::mutex mutex;  // guards what follows
  std::deque<Decision> decisions;
  std::uint64_t dropped = 0;
  std::map<std::string, Counts, std::less<>> counts;

  const Policy* policy_for(std::string_view domain) const {
    for (const Policy& p : policies)
      if (p.domain == domain) return &p;
    return nullptr;
  }

  void record(Decision decision) {
    std::lock_guard<std::mutex> lock(mutex);
    Counts& c = counts[decision.domain];
    ++(decision.accepted ? c.accepted : c.rejected);
    if (decisions.size() >= kMaxKeptDecisions) {
      ++dropped;
      return;
    }
    decisions.push_back(std::move(decision));
  }

  // RFC 27 request: version, request id, domain, address, routing id, mechanism, credentials...
  // The reply: version, request id, status code, status text, user id, metadata.
  std::vector<std::string> answer(const std::vector<zmq::message_t>& request) {
    auto frame = [&](std::size_t i) { return i < request.size() ? request[i].to_string() : std::string(); };
    Decision d;
    d.time = std::chrono::system_clock::now();
    d.domain = frame(2);
    d.address = frame(3);
    d.mechanism = frame(5);
    if (request.size() < 6 || frame(0) != "1.0") {
      d.reason = "malformed ZAP request (" + std::to_string(request.size()) + " frames, version '" + frame(0) + "')";
    } else if (d.mechanism != "CURVE") {
      d.reason = "mechanism " + d.mechanism + " is not accepted (CURVE only)";
    } else if (request.size() != 7 || request[6].size() != kBinaryKeyLength) {
      d.reason = "malformed CURVE credentials";
    } else if (std::all_of(request[6].data<std::uint8_t>(), request[6].data<std::uint8_t>() + kBinaryKeyLength,
                           [](std::uint8_t b) { return b == 0; })) {
      d.public_key = z85_of(request[6].data());
      d.reason = kZeroKeyProblem;
    } else {
      d.public_key = z85_of(request[6].data());
      const Policy* policy = policy_for(d.domain);
      if (policy == nullptr) {
        d.reason = "no policy for ZAP domain '" + d.domain + "'";
      } else if (!policy->allowed) {
        d.accepted = true;  // any client: no name to give it
      } else if (const std::string* name = policy->allowed->find(d.public_key)) {
        d.accepted = true;
        d.name = *name;
      } else {
        d.reason = "key not in the allow-list" +
                   (policy->allowed->source().empty() ? std::string() : " (" + policy->allowed->source() + ")");
      }
    }
    std::vector<std::string> reply = {"1.0", frame(1), d.accepted ? "200" : "400", d.accepted ? "OK" : d.reason,
                                      d.accepted ? d.name : std::string(), std::string()};
    record(std::move(d));
    return reply;
  }

  // The frames of one request (at most 16 kept; the rest is read and dropped, so the REP
  // socket stays on message boundaries). Empty when none is queued.
  std::vector<zmq::message_t> read_request() {
    std::vector<zmq::message_t> request;
    zmq::message_t part;
    if (!handler.recv(part, zmq::recv_flags::dontwait)) return request;
    bool more = part.more();
    request.push_back(std::move(part));
    while (more) {
      zmq::message_t next;
      // The rest of a multipart message arrives with its first frame: this never waits.
      if (!handler.recv(next, zmq::recv_flags::none)) break;
      more = next.more();
      if (request.size() < 16) request.push_back(std::move(next));
    }
    return request;
  }

  void send_reply(const std::vector<std::string>& reply) {
    for (std::size_t i = 0; i < reply.size(); ++i)
      (void)handler.send(zmq::buffer(reply[i]), i + 1 < reply.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
  }

  void serve() {
    for (;;) {
      zmq_pollitem_t items[] = {{handler.handle(), 0, ZMQ_POLLIN, 0}, {stop_receiver.handle(), 0, ZMQ_POLLIN, 0}};
      try {
        zmq::poll(items, 2, std::chrono::milliseconds(-1));
        if ((items[1].revents & ZMQ_POLLIN) != 0) return;
        if ((items[0].revents & ZMQ_POLLIN) == 0) continue;
        const std::vector<zmq::message_t> request = read_request();
        if (request.empty()) continue;
        // A REP socket takes the next request only after a reply: every request gets one,
        // a refusal when anything goes wrong.
        std::vector<std::string> reply;
        try {
          reply = answer(request);
        } catch (const std::exception&) {
          reply = {"1.0", request.size() > 1 ? request[1].to_string() : std::string(), "500", "internal error", "", ""};
        }
        send_reply(reply);
      } catch (const zmq::error_t& e) {
        if (e.num() == ETERM) return;
        // EINTR: keep serving. A handshake left without an answer times out on its own
        // (ZMQ_HANDSHAKE_IVL) and is refused.
      } catch (const std::exception&) {
        // Out of memory reading a request, or recording a decision: nothing escapes this
        // thread (that would end the process); the handshake without an answer is refused
        // when it times out, and the next request is served.
      }
    }
  }
};

ZapAuthenticator::ZapAuthenticator(Context& context, std::vector<Policy> policies) : impl_(std::make_unique<Impl>()) {
  require_curve();
  impl_->context = context.state_;
  impl_->policies = std::move(policies);
  static std::atomic<std::uint64_t> counter{0};
  const std::string stop_endpoint = "inproc://stylecast.zap-stop." + std::to_string(counter++);
  zmq::context_t& zmq_context = impl_->context->context;
  try {
    impl_->handler = zmq::socket_t(zmq_context, zmq::socket_type::rep);
    impl_->handler.set(zmq::sockopt::linger, 0);
    impl_->handler.bind(kZapEndpoint);
  } catch (const zmq::error_t& e) {
    if (e.num() == EADDRINUSE)
      throw TransportError("a ZAP authenticator runs in this context already (one per context)", e.num());
    throw TransportError(std::string("binding the ZAP handler: ") + e.what(), e.num());
  }
  try {
    impl_->stop_receiver = zmq::socket_t(zmq_context, zmq::socket_type::pair);
    impl_->stop_receiver.set(zmq::sockopt::linger, 0);
    impl_->stop_receiver.bind(stop_endpoint);
    impl_->stop_sender = zmq::socket_t(zmq_context, zmq::socket_type::pair);
    impl_->stop_sender.set(zmq::sockopt::linger, 0);
    impl_->stop_sender.connect(stop_endpoint);
  } catch (const zmq::error_t& e) {
    throw TransportError(std::string("creating the ZAP handler's control socket: ") + e.what(), e.num());
  }
  Impl* impl = impl_.get();
  impl_->thread = std::thread([impl] { impl->serve(); });
}

ZapAuthenticator::~ZapAuthenticator() {
  try {
    (void)impl_->stop_sender.send(zmq::str_buffer("stop"), zmq::send_flags::dontwait);
  } catch (const zmq::error_t&) {
    // The thread also ends when the context terminates; nothing else can stop it.
  }
  if (impl_->thread.joinable()) impl_->thread.join();
}

std::vector<ZapAuthenticator::Decision> ZapAuthenticator::take_decisions() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<Decision> out(std::make_move_iterator(impl_->decisions.begin()),
                            std::make_move_iterator(impl_->decisions.end()));
  impl_->decisions.clear();
  return out;
}

std::uint64_t ZapAuthenticator::dropped_decisions() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->dropped;
}

ZapAuthenticator::Counts ZapAuthenticator::counts(std::string_view domain) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const auto it = impl_->counts.find(domain);
  return it == impl_->counts.end() ? Counts{} : it->second;
}

}  // namespace stylecast::transport
