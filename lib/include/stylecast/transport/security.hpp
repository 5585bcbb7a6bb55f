#pragma once
// ZeroMQ CURVE for stylecast sockets (docs/security.md): key pairs and their files, allow-lists
// of public keys, and the ZAP authenticator that admits only listed peers. One implementation
// for the node, the simulator and the tools; ZeroMQ stays private.
//
// Roles: the side that authenticates is the CURVE server (CurveOptions::Role::kServer) and
// runs a ZapAuthenticator in its Context; the other side is a client that knows the server's
// public key. The node is the server of both its sockets: of the publishers its SUB connects
// to (poses, skeletons, styles) and of the subscribers of its PUB (predictions, status).
//
// Key files (text, czmq's certificate layout; ZPL, rfc.zeromq.org/spec:4):
//
//   # stylecast CURVE key pair 'sim-a': keep this file secret
//   metadata
//       name = "sim-a"
//   curve
//       public-key = "rq:rM>}U?@Lns47E1%kR.o@n%FcmmsL/@{H8]yf7"
//       secret-key = "JTKVSB%%)wK0E.X)V>+}o?pNmC{O&4W4b!Ni{Lh6"
//
// NAME.key holds both keys (mode 0600), NAME.pub the same without secret-key (to hand out).
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "stylecast/transport/socket.hpp"

namespace stylecast::transport {

/// ZAP domains of the node's sockets: its SUB (publishers' connections) and its PUB
/// (subscribers' connections). The authenticator has one policy per domain.
inline constexpr std::string_view kPublisherDomain = "stylecast.publishers";
inline constexpr std::string_view kSubscriberDomain = "stylecast.subscribers";

/// Whether this libzmq supports CURVE (zmq_has("curve")).
bool curve_available();

/// True for the 40-character Z85 text of a 32-byte key.
bool is_z85_key(std::string_view text);
/// A Z85 key of 32 zero bytes: refused as a key file's key, in an allow-list and in a
/// handshake (a low-order point: a handshake as that key needs no secret).
bool is_all_zero_key(std::string_view text);

struct CurveKeyPair {
  std::string public_key;  ///< Z85
  std::string secret_key;  ///< Z85
};

/// A new key pair (zmq_curve_keypair). Throws TransportError without CURVE.
CurveKeyPair generate_curve_key_pair();
/// The public key of a secret key (zmq_curve_public). Throws std::invalid_argument for a
/// string that is not a Z85 key, TransportError without CURVE.
std::string curve_public_key(std::string_view secret_key);

/// What a key file holds.
struct KeyFile {
  std::string name;        ///< metadata/name, or the file's stem when there is none
  std::string public_key;  ///< Z85
  std::string secret_key;  ///< Z85; empty in a public key file
};

/// Reads a key file (.key or .pub, the layout above). Throws InputError naming the file and
/// line: unreadable file, a line that is neither a section, a `key = "value"` entry nor a
/// comment, a key that is not 40 characters of Z85, a secret key whose public key is not the
/// file's, a missing curve/public-key.
KeyFile read_key_file(const std::filesystem::path& path);
/// A key file that must hold a secret key (a socket's own key pair): as read_key_file, and
/// InputError when secret-key is missing.
CurveKeyPair load_key_pair(const std::filesystem::path& path);
/// The public key of a .pub or .key file (a server's key, for a client).
std::string load_public_key(const std::filesystem::path& path);

/// The text of a key file; `with_secret` false gives the .pub.
std::string format_key_file(const std::string& name, const CurveKeyPair& keys, bool with_secret);

struct KeyFilePaths {
  std::filesystem::path secret_file;  ///< DIR/NAME.key, mode 0600
  std::filesystem::path public_file;  ///< DIR/NAME.pub, mode 0644
};
/// Writes DIR/NAME.key and DIR/NAME.pub (DIR created if needed). Refuses to replace an
/// existing file unless `overwrite`; the secret file is never readable by others, not even
/// while it is written. Throws InputError naming the file.
KeyFilePaths write_key_files(const std::filesystem::path& dir, const std::string& name, const CurveKeyPair& keys,
                             bool overwrite = false);

/// Whether a file is readable or writable by anyone but its owner (a secret key should not be).
bool is_open_to_others(const std::filesystem::path& path);

/// The public keys allowed to connect, each with a name for the log.
class AllowList {
 public:
  /// From a directory (every *.pub file in it; other files, NAME.key included, are ignored:
  /// an allow-list holds no secrets), a key file (metadata/curve sections), or a list file: one
  /// Z85 key per line, optionally followed by a name; a line starting with '#' is a comment.
  /// Throws InputError naming the file and line, also for a directory or list without a key.
  static AllowList load(const std::filesystem::path& path);

  /// Adds a key (std::invalid_argument if it is not Z85). A key listed twice keeps its first name.
  void add(const std::string& public_key, const std::string& name);
  /// The name of a listed key; nullptr when it is not listed.
  const std::string* find(std::string_view public_key) const;
  std::size_t size() const { return keys_.size(); }
  bool empty() const { return keys_.empty(); }
  /// Where the keys were loaded from ("" when built in code), for messages.
  const std::string& source() const { return source_; }

 private:
  std::map<std::string, std::string, std::less<>> keys_;  // Z85 -> name
  std::string source_;
};

/// Socket options of a CURVE server (authenticates its peers in `zap_domain`) and of a client.
CurveOptions curve_server_options(const CurveKeyPair& own, std::string_view zap_domain);
CurveOptions curve_client_options(const CurveKeyPair& own, const std::string& server_public_key);

/// The ZAP handler (RFC 27) of one Context: a REP socket bound to inproc://zeromq.zap.01 and
/// served by its own thread, which answers each CURVE server's request for a connecting
/// client: 200 when the client's key is allowed in the socket's domain, 400 otherwise.
/// Construct it before the server sockets bind or connect, destroy it after them (a CURVE
/// server socket refuses every client while no authenticator runs). One per Context.
class ZapAuthenticator {
 public:
  struct Policy {
    std::string domain;
    /// nullopt: any CURVE client is admitted (it still needs the server's public key, and the
    /// traffic is encrypted); otherwise only these keys.
    std::optional<AllowList> allowed;
  };

  /// One connection attempt and what became of it.
  struct Decision {
    std::chrono::system_clock::time_point time;
    std::string domain;
    std::string address;     ///< the client's IP address as libzmq gives it
    std::string mechanism;   ///< "CURVE" (other mechanisms are refused)
    std::string public_key;  ///< the client's key, Z85; empty for another mechanism
    std::string name;        ///< the allow-list name of an admitted key ("" under an allow-any policy)
    bool accepted = false;
    std::string reason;      ///< why it was refused
  };

  struct Counts {
    std::uint64_t accepted = 0;
    std::uint64_t rejected = 0;
  };

  /// Binds the handler and starts its thread. A request for a domain without a policy is
  /// refused. Throws TransportError when the Context already has a ZAP handler.
  ZapAuthenticator(Context& context, std::vector<Policy> policies);
  /// Stops the thread (at once: it waits on a control socket too) and unbinds.
  ~ZapAuthenticator();
  ZapAuthenticator(const ZapAuthenticator&) = delete;
  ZapAuthenticator& operator=(const ZapAuthenticator&) = delete;

  /// The decisions since the last call, oldest first. At most kMaxKeptDecisions are kept
  /// between calls (a flood of connection attempts cannot grow memory); dropped_decisions()
  /// counts the rest.
  std::vector<Decision> take_decisions();
  std::uint64_t dropped_decisions() const;
  /// Totals since the start, for one domain.
  Counts counts(std::string_view domain) const;

  static constexpr std::size_t kMaxKeptDecisions = 1000;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stylecast::transport
