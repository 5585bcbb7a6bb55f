// CURVE key files, allow-lists and the ZAP authenticator, with real sockets over tcp (the
// two sides in separate Contexts, as in separate processes). A refused peer is checked to
// deliver nothing for a bounded time after its refusal was seen, never with sleep-and-hope.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zmq.hpp>

#include <atomic>
#include <chrono>
#include <cstring>
#include <fstream>
#include <functional>
#include <thread>

#include "process_files.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/transport/security.hpp"
#include "transport_samples.hpp"

namespace stylecast::transport {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

struct TempDir : test::TempDir {
  TempDir() : test::TempDir("stylecast_security_test_") {}
};

void write_text(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

unsigned mode_of(const fs::path& path) {
  struct stat info {};
  EXPECT_EQ(::stat(path.c_str(), &info), 0) << path;
  return info.st_mode & 0777;
}

// The InputError message of `f`, or "" when it does not throw one.
std::string input_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}

// ---------------------------------------------------------------------------------------
// Keys and key files

TEST(CurveKeys, AGeneratedPairIsZ85AndTheSecretGivesThePublicKey) {
  ASSERT_TRUE(curve_available());
  const CurveKeyPair a = generate_curve_key_pair();
  const CurveKeyPair b = generate_curve_key_pair();
  EXPECT_TRUE(is_z85_key(a.public_key));
  EXPECT_TRUE(is_z85_key(a.secret_key));
  EXPECT_NE(a.public_key, b.public_key);
  EXPECT_EQ(curve_public_key(a.secret_key), a.public_key);
  EXPECT_FALSE(is_z85_key(a.public_key.substr(1)));
  EXPECT_FALSE(is_z85_key(std::string(40, '"')));  // not a Z85 digit
  EXPECT_THROW(curve_public_key("short"), std::invalid_argument);
}

TEST(KeyFiles, RoundTripKeepsBothKeysAndTheSecretFileIsPrivate) {
  TempDir dir;
  const CurveKeyPair keys = generate_curve_key_pair();
  const KeyFilePaths paths = write_key_files(dir.path() / "keys", "sim-a", keys);
  EXPECT_EQ(paths.secret_file, dir.path() / "keys" / "sim-a.key");
  EXPECT_EQ(paths.public_file, dir.path() / "keys" / "sim-a.pub");
  EXPECT_EQ(mode_of(paths.secret_file), 0600u);
  EXPECT_FALSE(is_open_to_others(paths.secret_file));
  EXPECT_TRUE(is_open_to_others(paths.public_file));

  const KeyFile secret = read_key_file(paths.secret_file);
  EXPECT_EQ(secret.name, "sim-a");
  EXPECT_EQ(secret.public_key, keys.public_key);
  EXPECT_EQ(secret.secret_key, keys.secret_key);
  const KeyFile pub = read_key_file(paths.public_file);
  EXPECT_EQ(pub.public_key, keys.public_key);
  EXPECT_TRUE(pub.secret_key.empty());
  EXPECT_EQ(test::read_text(paths.public_file).find(keys.secret_key), std::string::npos);

  const CurveKeyPair loaded = load_key_pair(paths.secret_file);
  EXPECT_EQ(loaded.public_key, keys.public_key);
  EXPECT_EQ(loaded.secret_key, keys.secret_key);
  EXPECT_EQ(load_public_key(paths.public_file), keys.public_key);
  EXPECT_EQ(load_public_key(paths.secret_file), keys.public_key);
}

TEST(KeyFiles, AnExistingKeyIsReplacedOnlyWhenAskedTo) {
  TempDir dir;
  const CurveKeyPair first = generate_curve_key_pair();
  const CurveKeyPair second = generate_curve_key_pair();
  write_key_files(dir.path(), "node", first);
  const std::string refused = input_error([&] { write_key_files(dir.path(), "node", second); });
  EXPECT_NE(refused.find("node.key"), std::string::npos) << refused;
  EXPECT_NE(refused.find("exists already"), std::string::npos) << refused;
  EXPECT_EQ(load_key_pair(dir.path() / "node.key").secret_key, first.secret_key);
  write_key_files(dir.path(), "node", second, /*overwrite=*/true);
  EXPECT_EQ(load_key_pair(dir.path() / "node.key").secret_key, second.secret_key);
  EXPECT_EQ(mode_of(dir.path() / "node.key"), 0600u);
  EXPECT_FALSE(fs::exists(dir.path() / "node.key.tmp"));
  EXPECT_FALSE(input_error([&] { write_key_files(dir.path(), "bad/name", first); }).empty());
}

TEST(KeyFiles, ACzmqCertificateIsRead) {
  // The layout czmq's zcert_save writes, with its header comments and extra metadata.
  TempDir dir;
  const CurveKeyPair keys = generate_curve_key_pair();
  const fs::path file = dir.path() / "client_cert.txt";
  write_text(file, "#   ****  Generated on 2024-01-01 by CZMQ  ****\n"
                   "#   ZeroMQ CURVE **Secret** Certificate\n"
                   "#   DO NOT PROVIDE THIS FILE TO OTHER USERS nor change its permissions.\n\n"
                   "metadata\n    name = \"robot-7\"\n    email = \"ops@example.org\"\n"
                   "curve\n    public-key = \"" + keys.public_key + "\"\n    secret-key = \"" + keys.secret_key + "\"\n");
  const KeyFile read = read_key_file(file);
  EXPECT_EQ(read.name, "robot-7");
  EXPECT_EQ(read.public_key, keys.public_key);
  EXPECT_EQ(read.secret_key, keys.secret_key);
}

TEST(KeyFiles, BadFilesNameTheFileAndLine) {
  TempDir dir;
  const CurveKeyPair keys = generate_curve_key_pair();
  const CurveKeyPair other = generate_curve_key_pair();
  struct Case {
    const char* name;
    std::string text;
    std::string expected;  // in what()
  };
  const std::vector<Case> cases = {
      {"short.key", "curve\n    public-key = \"" + keys.public_key.substr(0, 39) + "\"\n", "short.key:2: public-key"},
      {"mismatch.key",
       "curve\n    public-key = \"" + keys.public_key + "\"\n    secret-key = \"" + other.secret_key + "\"\n",
       "mismatch.key:3: secret-key does not belong"},
      {"nopublic.key", "metadata\n    name = \"x\"\n", "nopublic.key: no public-key"},
      {"orphan.key", "    public-key = \"" + keys.public_key + "\"\n", "orphan.key:1: an entry before any section"},
      {"quote.key", "curve\n    public-key = \"" + keys.public_key + "\n", "quote.key:2: unterminated"},
      {"noequals.key", "curve\n    public-key\n", "noequals.key:2: expected 'name = \"value\"'"},
      {"typo.key", "curve\n    publik-key = \"" + keys.public_key + "\"\n", "typo.key:2: unknown entry 'publik-key'"},
      {"twice.key", "curve\n    public-key = \"" + keys.public_key + "\"\n    public-key = \"" + keys.public_key + "\"\n",
       "twice.key:3: 'public-key' given twice"},
      {"section.key", "curve section\n", "section.key:1: expected a section name"},
  };
  for (const Case& c : cases) {
    write_text(dir.path() / c.name, c.text);
    const std::string what = input_error([&] { read_key_file(dir.path() / c.name); });
    EXPECT_NE(what.find(c.expected), std::string::npos) << c.name << ": " << what;
  }
  // The all-zero key: valid Z85, but a low-order point anyone can complete a handshake as.
  const std::string zero(40, '0');
  ASSERT_TRUE(is_z85_key(zero));
  ASSERT_TRUE(is_all_zero_key(zero));
  EXPECT_FALSE(is_all_zero_key(keys.public_key));
  write_text(dir.path() / "zero.key", "curve\n    public-key = \"" + zero + "\"\n");
  const std::string zero_file = input_error([&] { read_key_file(dir.path() / "zero.key"); });
  EXPECT_NE(zero_file.find("zero.key:2: public-key: an all-zero key"), std::string::npos) << zero_file;
  write_text(dir.path() / "zero-list.txt", keys.public_key + "\n" + zero + " nobody\n");
  const std::string zero_list = input_error([&] { AllowList::load(dir.path() / "zero-list.txt"); });
  EXPECT_NE(zero_list.find("zero-list.txt:2: an all-zero key"), std::string::npos) << zero_list;
  AllowList list;
  EXPECT_THROW(list.add(zero, "nobody"), std::invalid_argument);

  const std::string missing = input_error([&] { read_key_file(dir.path() / "absent.key"); });
  EXPECT_NE(missing.find("absent.key: cannot open"), std::string::npos) << missing;
  const std::string directory = input_error([&] { read_key_file(dir.path()); });
  EXPECT_NE(directory.find("is a directory"), std::string::npos) << directory;

  write_key_files(dir.path(), "pair", keys);
  const std::string no_secret = input_error([&] { load_key_pair(dir.path() / "pair.pub"); });
  EXPECT_NE(no_secret.find("pair.pub: no secret-key"), std::string::npos) << no_secret;
}

// ---------------------------------------------------------------------------------------
// Allow-lists

TEST(AllowList, ADirectoryListsItsPublicKeyFilesOnly) {
  TempDir dir;
  const CurveKeyPair a = generate_curve_key_pair(), b = generate_curve_key_pair(), c = generate_curve_key_pair();
  write_key_files(dir.path(), "alpha", a);  // alpha.key is ignored, alpha.pub counts
  write_key_files(dir.path() / "elsewhere", "beta", b);
  fs::copy_file(dir.path() / "elsewhere" / "beta.pub", dir.path() / "beta.pub");
  write_key_files(dir.path() / "elsewhere", "gamma", c);
  fs::copy_file(dir.path() / "elsewhere" / "gamma.key", dir.path() / "gamma.key");  // a secret file: not listed
  write_text(dir.path() / "README", "not a key\n");

  const AllowList list = AllowList::load(dir.path());
  EXPECT_EQ(list.size(), 2u);
  ASSERT_NE(list.find(a.public_key), nullptr);
  EXPECT_EQ(*list.find(a.public_key), "alpha");
  ASSERT_NE(list.find(b.public_key), nullptr);
  EXPECT_EQ(*list.find(b.public_key), "beta");
  EXPECT_EQ(list.find(c.public_key), nullptr);
  EXPECT_EQ(list.source(), dir.path().string());

  TempDir empty;
  EXPECT_NE(input_error([&] { AllowList::load(empty.path()); }).find("no *.pub key files"), std::string::npos);
}

TEST(AllowList, AListFileHasOneKeyPerLineWithOptionalNames) {
  TempDir dir;
  const CurveKeyPair a = generate_curve_key_pair(), b = generate_curve_key_pair();
  const fs::path file = dir.path() / "publishers.txt";
  write_text(file, "# publishers allowed on the lab network\n\n" + a.public_key + "  mocap rig 1\n" + b.public_key + "\n");
  const AllowList list = AllowList::load(file);
  EXPECT_EQ(list.size(), 2u);
  ASSERT_NE(list.find(a.public_key), nullptr);
  EXPECT_EQ(*list.find(a.public_key), "mocap rig 1");
  ASSERT_NE(list.find(b.public_key), nullptr);
  EXPECT_EQ(*list.find(b.public_key), "publishers:4");

  write_text(dir.path() / "bad.txt", a.public_key + "\nnot-a-key\n");
  const std::string bad = input_error([&] { AllowList::load(dir.path() / "bad.txt"); });
  EXPECT_NE(bad.find("bad.txt:2: expected a 40-character Z85 public key"), std::string::npos) << bad;
  write_text(dir.path() / "empty.txt", "# nobody\n");
  EXPECT_NE(input_error([&] { AllowList::load(dir.path() / "empty.txt"); }).find("no public keys"), std::string::npos);

  // A single key file is an allow-list of one.
  write_key_files(dir.path(), "solo", a);
  const AllowList one = AllowList::load(dir.path() / "solo.pub");
  EXPECT_EQ(one.size(), 1u);
  EXPECT_NE(one.find(a.public_key), nullptr);
}

// ---------------------------------------------------------------------------------------
// The authenticator, over tcp

constexpr auto kConnectDeadline = 5s;

// A CURVE server SUB (the node's role towards publishers) with its authenticator.
struct Server {
  Server(std::vector<ZapAuthenticator::Policy> policies, bool with_authenticator = true) {
    if (with_authenticator) authenticator.emplace(context, std::move(policies));
    SocketOptions options;
    options.curve = curve_server_options(keys, kPublisherDomain);
    sub.emplace(context, options);
    sub->subscribe_prefix("pose/");
  }
  CurveKeyPair keys = generate_curve_key_pair();
  Context context;
  std::optional<ZapAuthenticator> authenticator;
  std::optional<Subscriber> sub;
};

// A CURVE client PUB (a publisher's role), bound to a free port.
struct Client {
  Client(const std::string& server_key, const CurveKeyPair& own = generate_curve_key_pair()) : keys(own) {
    SocketOptions options;
    options.curve = curve_client_options(keys, server_key);
    pub.emplace(context, "client", options);
    endpoint = pub->bind("tcp://127.0.0.1:*");
  }
  CurveKeyPair keys;
  Context context;
  std::optional<Publisher> pub;
  std::string endpoint;
};

// Publishes until the subscriber has a message or the deadline passes; messages received.
int publish_and_receive(Publisher& pub, Subscriber& sub, Clock::duration duration, bool stop_at_first) {
  const auto until = Clock::now() + duration;
  int received = 0;
  while (Clock::now() < until) {
    pub.publish(pose_topic("S1"), test::sample_pose_msg());
    while (sub.receive_raw(10ms)) ++received;
    if (stop_at_first && received > 0) break;
  }
  return received;
}

// Waits (receiving, so the subscriber handles its events) until the authenticator has refused
// someone; the decisions so far.
std::vector<ZapAuthenticator::Decision> wait_for_refusal(Server& server, Publisher& pub, int& received) {
  std::vector<ZapAuthenticator::Decision> all;
  const auto until = Clock::now() + kConnectDeadline;
  while (Clock::now() < until) {
    received += publish_and_receive(pub, *server.sub, 20ms, false);
    for (auto& d : server.authenticator->take_decisions()) all.push_back(std::move(d));
    if (std::any_of(all.begin(), all.end(), [](const auto& d) { return !d.accepted; })) break;
  }
  return all;
}

TEST(ZapAuthenticator, AListedPublisherIsHeard) {
  const CurveKeyPair listed = generate_curve_key_pair();
  AllowList allowed;
  allowed.add(listed.public_key, "sim-a");
  Server server({{std::string(kPublisherDomain), allowed}});
  Client client(server.keys.public_key, listed);
  server.sub->connect(client.endpoint);
  EXPECT_GT(publish_and_receive(*client.pub, *server.sub, kConnectDeadline, true), 0);
  const auto decisions = server.authenticator->take_decisions();
  ASSERT_FALSE(decisions.empty());
  EXPECT_TRUE(decisions.front().accepted);
  EXPECT_EQ(decisions.front().name, "sim-a");
  EXPECT_EQ(decisions.front().public_key, listed.public_key);
  EXPECT_EQ(decisions.front().domain, kPublisherDomain);
  EXPECT_EQ(decisions.front().mechanism, "CURVE");
  EXPECT_EQ(decisions.front().address, "127.0.0.1");
  EXPECT_EQ(server.authenticator->counts(kPublisherDomain).accepted, decisions.size());
  EXPECT_EQ(server.authenticator->counts(kPublisherDomain).rejected, 0u);
}

TEST(ZapAuthenticator, AnUnlistedPublisherDeliversNothingIsLoggedAndRetriedSlowly) {
  AllowList allowed;
  allowed.add(generate_curve_key_pair().public_key, "someone-else");
  Server server({{std::string(kPublisherDomain), allowed}});
  Client intruder(server.keys.public_key);
  server.sub->connect(intruder.endpoint);

  int received = 0;
  const auto decisions = wait_for_refusal(server, *intruder.pub, received);
  ASSERT_FALSE(decisions.empty()) << "no ZAP request within " << kConnectDeadline.count() << " s";
  const ZapAuthenticator::Decision& refusal = decisions.back();
  EXPECT_FALSE(refusal.accepted);
  EXPECT_EQ(refusal.public_key, intruder.keys.public_key);
  EXPECT_NE(refusal.reason.find("not in the allow-list"), std::string::npos) << refusal.reason;
  // Two more seconds of publishing after the refusal: not one message, and the subscriber backs
  // off (0.5 s, then 1 s, ...) instead of handshaking again at once, hundreds of times.
  received += publish_and_receive(*intruder.pub, *server.sub, 2s, false);
  EXPECT_EQ(received, 0);
  const auto counts = server.authenticator->counts(kPublisherDomain);
  EXPECT_EQ(counts.accepted, 0u);
  EXPECT_GE(counts.rejected, 1u);
  EXPECT_LE(counts.rejected, 5u) << "reconnects are not backed off";
  EXPECT_GE(server.sub->handshake_failure_count(), 1u);
  ASSERT_TRUE(server.sub->last_handshake_failure());
  EXPECT_EQ(server.sub->last_handshake_failure()->endpoint, intruder.endpoint);
  EXPECT_NE(server.sub->last_handshake_failure()->reason.find("allow-list"), std::string::npos)
      << server.sub->last_handshake_failure()->reason;
}

TEST(ZapAuthenticator, AClientWithoutTheServersKeyOrWithoutCurveGetsNothing) {
  Server server({{std::string(kPublisherDomain), std::nullopt}});  // any CURVE client
  Client wrong_key(generate_curve_key_pair().public_key);
  Context plain_context;
  Publisher plain(plain_context, "plain");
  const std::string plain_endpoint = plain.bind("tcp://127.0.0.1:*");
  server.sub->connect(wrong_key.endpoint);
  server.sub->connect(plain_endpoint);
  int received = 0;
  const auto until = Clock::now() + 2s;
  while (Clock::now() < until) {
    wrong_key.pub->publish(pose_topic("S1"), test::sample_pose_msg());
    plain.publish(pose_topic("S1"), test::sample_pose_msg());
    while (server.sub->receive_raw(10ms)) ++received;
  }
  EXPECT_EQ(received, 0);
  EXPECT_GE(server.sub->handshake_failure_count(), 2u);
  // Neither reached the authenticator: the handshake failed before the client's key was known.
  EXPECT_EQ(server.authenticator->counts(kPublisherDomain).accepted, 0u);
}

TEST(ZapAuthenticator, AnyCurveClientIsHeardWhenTheDomainAllowsAny) {
  Server server({{std::string(kPublisherDomain), std::nullopt}});
  Client client(server.keys.public_key);
  server.sub->connect(client.endpoint);
  EXPECT_GT(publish_and_receive(*client.pub, *server.sub, kConnectDeadline, true), 0);
  EXPECT_GE(server.authenticator->counts(kPublisherDomain).accepted, 1u);
}

TEST(ZapAuthenticator, ADomainWithoutAPolicyIsRefused) {
  AllowList allowed;
  const CurveKeyPair listed = generate_curve_key_pair();
  allowed.add(listed.public_key, "listed");
  Server server({{"some.other.domain", allowed}});  // nothing for kPublisherDomain
  Client client(server.keys.public_key, listed);
  server.sub->connect(client.endpoint);
  int received = 0;
  const auto decisions = wait_for_refusal(server, *client.pub, received);
  ASSERT_FALSE(decisions.empty());
  EXPECT_NE(decisions.back().reason.find("no policy"), std::string::npos) << decisions.back().reason;
  EXPECT_EQ(received, 0);
}

TEST(ZapAuthenticator, ACurveServerWithoutAnAuthenticatorRefusesEveryone) {
  Server server({}, /*with_authenticator=*/false);
  Client client(server.keys.public_key);
  server.sub->connect(client.endpoint);
  EXPECT_EQ(publish_and_receive(*client.pub, *server.sub, 2s, true), 0);
  EXPECT_GE(server.sub->handshake_failure_count(), 1u);
}

TEST(ZapAuthenticator, SubscribersOfACurveServerPubAreAuthenticatedToo) {
  // The node's PUB side: the subscriber is the client.
  const CurveKeyPair server_keys = generate_curve_key_pair();
  const CurveKeyPair listed = generate_curve_key_pair();
  AllowList allowed;
  allowed.add(listed.public_key, "dashboard");
  Context server_context;
  ZapAuthenticator authenticator(server_context, {{std::string(kSubscriberDomain), allowed}});
  SocketOptions server_options;
  server_options.curve = curve_server_options(server_keys, kSubscriberDomain);
  Publisher pub(server_context, "node", server_options);
  const std::string endpoint = pub.bind("tcp://127.0.0.1:*");

  auto subscriber = [&](Context& context, std::optional<CurveKeyPair> own) {
    SocketOptions options;
    if (own) options.curve = curve_client_options(*own, server_keys.public_key);
    Subscriber sub(context, options);
    sub.connect(endpoint);
    sub.subscribe_prefix("pose/");
    return sub;
  };
  Context c1, c2, c3;
  Subscriber keyed = subscriber(c1, listed);
  Subscriber unlisted = subscriber(c2, generate_curve_key_pair());
  Subscriber plain = subscriber(c3, std::nullopt);
  int keyed_received = 0, others_received = 0;
  const auto until = Clock::now() + kConnectDeadline;
  while (Clock::now() < until && (keyed_received == 0 || unlisted.handshake_failure_count() == 0 ||
                                  plain.handshake_failure_count() == 0)) {
    pub.publish(pose_topic("S1"), test::sample_pose_msg());
    while (keyed.receive_raw(5ms)) ++keyed_received;
    while (unlisted.receive_raw(5ms)) ++others_received;
    while (plain.receive_raw(5ms)) ++others_received;
  }
  EXPECT_GT(keyed_received, 0);
  EXPECT_EQ(others_received, 0);
  ASSERT_TRUE(unlisted.last_handshake_failure());
  EXPECT_NE(unlisted.last_handshake_failure()->reason.find("server refused"), std::string::npos)
      << unlisted.last_handshake_failure()->reason;
  ASSERT_TRUE(plain.last_handshake_failure());
  // A mismatch, or the server closing first (which one libzmq reports is a race).
  EXPECT_NE(plain.last_handshake_failure()->reason.find("CURVE"), std::string::npos)
      << plain.last_handshake_failure()->reason;
  EXPECT_GE(authenticator.counts(kSubscriberDomain).rejected, 1u);
}

TEST(ZapAuthenticator, OnePerContextAndBadKeysAreRefusedAtSocketCreation) {
  Context context;
  ZapAuthenticator first(context, {});
  EXPECT_THROW(ZapAuthenticator(context, {}), TransportError);

  SocketOptions options;
  options.curve = curve_server_options(CurveKeyPair{"not a key", "not a key"}, kPublisherDomain);
  EXPECT_THROW(Subscriber(context, options), std::invalid_argument);
  options.curve = curve_client_options(generate_curve_key_pair(), "not a key");
  EXPECT_THROW(Publisher(context, "p", options), std::invalid_argument);
  options.curve = curve_server_options(generate_curve_key_pair(), "");
  EXPECT_THROW(Subscriber(context, options), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Handshakes that never reach the authenticator, as libzmq's own test_security_curve checks
// them: each case delivers 0 messages, and the socket's monitor events (counted by
// handshake_failure_count) say why. The peers here are raw libzmq sockets and raw TCP, not
// our own classes, so nothing of ours can make them behave.

// The 64-byte ZMTP 3.0 greeting announcing CURVE, then a command no CURVE peer can parse.
std::string forged_zmtp_bytes(bool as_server) {
  std::string g(64, '\0');
  g[0] = '\xFF';
  g[9] = '\x7F';
  g[10] = 3;  // version 3.0
  std::memcpy(&g[12], "CURVE", 5);
  g[32] = as_server ? 1 : 0;
  g += std::string("\x04\x07GARBAGE", 9);  // a command frame whose name length runs past its body
  return g;
}

// Reads what the ZeroMQ side answers until it closes (or 200 ms of silence), then closes.
void drain_and_close(int fd) {
  timeval timeout{0, 200000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  char sink[256];
  while (::read(fd, sink, sizeof sink) > 0) {
  }
  ::close(fd);
}

// A TCP peer that is not ZeroMQ: it sends forged_zmtp_bytes and reads whatever comes back.
class RawTcpPeer {
 public:
  // Listens on a free loopback port; every connection gets the bytes (the peer plays a server).
  static RawTcpPeer listening() {
    RawTcpPeer p;
    p.listener_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(p.listener_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    EXPECT_EQ(::listen(p.listener_, 8), 0);
    socklen_t len = sizeof addr;
    ::getsockname(p.listener_, reinterpret_cast<sockaddr*>(&addr), &len);
    p.endpoint_ = "tcp://127.0.0.1:" + std::to_string(ntohs(addr.sin_port));
    p.thread_ = std::thread([fd = p.listener_, stop = p.stop_] {
      while (!stop->load()) {
        timeval tv{0, 50000};
        fd_set set;
        FD_ZERO(&set);
        FD_SET(fd, &set);
        if (::select(fd + 1, &set, nullptr, nullptr, &tv) <= 0) continue;
        const int c = ::accept(fd, nullptr, nullptr);
        if (c < 0) continue;
        const std::string bytes = forged_zmtp_bytes(true);
        (void)!::write(c, bytes.data(), bytes.size());
        ::shutdown(c, SHUT_WR);
        drain_and_close(c);
      }
    });
    return p;
  }
  // Connects to `port` on loopback and sends the bytes as a client would.
  static bool connect_and_send(int port) {
    const int c = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    bool ok = ::connect(c, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
    const std::string bytes = forged_zmtp_bytes(false);
    ok = ok && ::write(c, bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size());
    drain_and_close(c);
    return ok;
  }
  RawTcpPeer(RawTcpPeer&& o) noexcept
      : listener_(std::exchange(o.listener_, -1)), endpoint_(std::move(o.endpoint_)), stop_(o.stop_),
        thread_(std::move(o.thread_)) {}
  ~RawTcpPeer() {
    stop_->store(true);
    if (thread_.joinable()) thread_.join();
    if (listener_ >= 0) ::close(listener_);
  }
  const std::string& endpoint() const { return endpoint_; }

 private:
  RawTcpPeer() = default;
  int listener_ = -1;
  std::string endpoint_;
  std::shared_ptr<std::atomic<bool>> stop_ = std::make_shared<std::atomic<bool>>(false);
  std::thread thread_;
};

int port_of(const std::string& endpoint) { return std::stoi(endpoint.substr(endpoint.rfind(':') + 1)); }

// A raw libzmq PUB bound to a free port that sends poses' topic frames; configured by `setup`.
struct RawPublisher {
  explicit RawPublisher(const std::function<void(zmq::socket_t&)>& setup) : socket(context, zmq::socket_type::pub) {
    socket.set(zmq::sockopt::linger, 0);
    setup(socket);
    socket.bind("tcp://127.0.0.1:*");
    endpoint = socket.get(zmq::sockopt::last_endpoint);
  }
  void send() {
    socket.send(zmq::buffer(pose_topic("S1")), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    socket.send(zmq::str_buffer("stylecast.msgs.PoseFrame"), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    socket.send(zmq::buffer(test::sample_pose_msg().SerializeAsString()), zmq::send_flags::dontwait);
  }
  zmq::context_t context;
  zmq::socket_t socket;
  std::string endpoint;
};

// Receives on the server until its subscription has failed `count` handshakes; messages seen.
int receive_until_failures(Server& server, std::uint64_t count, const std::function<void()>& send) {
  int received = 0;
  const auto until = Clock::now() + kConnectDeadline;
  while (server.sub->handshake_failure_count() < count && Clock::now() < until) {
    send();
    while (server.sub->receive_raw(10ms)) ++received;
  }
  return received;
}

TEST(Handshake, PlainZeroKeyAndForgedPublishersDeliverNothingToACurveSubscription) {
  const CurveKeyPair listed = generate_curve_key_pair();
  AllowList allowed;
  allowed.add(listed.public_key, "listed");
  Server server({{std::string(kPublisherDomain), allowed}});

  // PLAIN: a mechanism mismatch, seen in the greeting.
  RawPublisher plain([](zmq::socket_t& s) {
    s.set(zmq::sockopt::plain_username, "user");
    s.set(zmq::sockopt::plain_password, "password");
  });
  server.sub->connect(plain.endpoint);
  EXPECT_EQ(receive_until_failures(server, 1, [&] { plain.send(); }), 0);
  ASSERT_GE(server.sub->handshake_failure_count(), 1u) << "no handshake failure for a PLAIN publisher";
  // A mismatch, or the PLAIN side closing first (which of the two libzmq reports is a race):
  // either way the reason names CURVE.
  EXPECT_NE(server.sub->last_handshake_failure()->reason.find("CURVE"), std::string::npos)
      << server.sub->last_handshake_failure()->reason;

  // An all-zero public key (a low-order point) with the server's real key: refused.
  RawPublisher zero([&](zmq::socket_t& s) {
    s.set(zmq::sockopt::curve_serverkey, server.keys.public_key);
    s.set(zmq::sockopt::curve_publickey, std::string(40, '0'));  // Z85 of 32 zero bytes
    s.set(zmq::sockopt::curve_secretkey, generate_curve_key_pair().secret_key);
  });
  const std::uint64_t before_zero = server.sub->handshake_failure_count();
  server.sub->connect(zero.endpoint);
  EXPECT_EQ(receive_until_failures(server, before_zero + 1, [&] { zero.send(); }), 0);
  EXPECT_GT(server.sub->handshake_failure_count(), before_zero) << "the all-zero key was not refused";

  // Not ZeroMQ at all: a greeting that claims CURVE, then garbage.
  RawTcpPeer forged = RawTcpPeer::listening();
  const std::uint64_t before_forged = server.sub->handshake_failure_count();
  server.sub->connect(forged.endpoint());
  EXPECT_EQ(receive_until_failures(server, before_forged + 1, [] {}), 0);
  EXPECT_GT(server.sub->handshake_failure_count(), before_forged) << "the forged greeting was not counted";

  // None of them was ever admitted, and the listed key still is.
  EXPECT_EQ(server.authenticator->counts(kPublisherDomain).accepted, 0u);
  Client good(server.keys.public_key, listed);
  server.sub->connect(good.endpoint);
  EXPECT_GT(publish_and_receive(*good.pub, *server.sub, kConnectDeadline, true), 0);
}

TEST(Handshake, AnUnlistedKeyIsRefusedWithZapStatus400) {
  AllowList allowed;
  allowed.add(generate_curve_key_pair().public_key, "someone-else");
  Server server({{std::string(kPublisherDomain), allowed}});
  Client intruder(server.keys.public_key);
  server.sub->connect(intruder.endpoint);
  EXPECT_EQ(receive_until_failures(server, 1, [&] { intruder.pub->publish(pose_topic("S1"), test::sample_pose_msg()); }), 0);
  ASSERT_TRUE(server.sub->last_handshake_failure());
  EXPECT_NE(server.sub->last_handshake_failure()->reason.find("status 400"), std::string::npos)
      << server.sub->last_handshake_failure()->reason;
}

TEST(Handshake, NullPlainAndForgedSubscribersOfACurvePublisherAreCountedAndGetNothing) {
  const CurveKeyPair server_keys = generate_curve_key_pair();
  Context server_context;
  ZapAuthenticator authenticator(server_context, {{std::string(kSubscriberDomain), std::nullopt}});
  SocketOptions server_options;
  server_options.curve = curve_server_options(server_keys, kSubscriberDomain);
  Publisher pub(server_context, "node", server_options);
  const std::string endpoint = pub.bind("tcp://127.0.0.1:*");
  EXPECT_EQ(pub.handshake_failure_count(), 0u);

  auto wait_for = [&](std::uint64_t count, const std::function<int()>& receive) {
    int received = 0;
    const auto until = Clock::now() + kConnectDeadline;
    while (pub.handshake_failure_count() < count && Clock::now() < until) {
      pub.publish(pose_topic("S1"), test::sample_pose_msg());
      received += receive();
    }
    return received;
  };
  // NULL: our own Subscriber without CURVE.
  Context null_context;
  Subscriber null_sub(null_context);
  null_sub.subscribe_prefix("");
  null_sub.connect(endpoint);
  EXPECT_EQ(wait_for(1, [&] { return null_sub.receive_raw(10ms) ? 1 : 0; }), 0);
  ASSERT_GE(pub.handshake_failure_count(), 1u) << "a NULL subscriber was not counted";
  // A mismatch, or the NULL side closing first (a race in libzmq): the reason names CURVE.
  EXPECT_NE(pub.last_handshake_failure()->reason.find("CURVE"), std::string::npos) << pub.last_handshake_failure()->reason;

  // PLAIN: a raw libzmq SUB.
  zmq::context_t raw_context;
  zmq::socket_t plain(raw_context, zmq::socket_type::sub);
  plain.set(zmq::sockopt::linger, 0);
  plain.set(zmq::sockopt::plain_username, "user");
  plain.set(zmq::sockopt::plain_password, "password");
  plain.set(zmq::sockopt::subscribe, "");
  plain.connect(endpoint);
  const std::uint64_t before_plain = pub.handshake_failure_count();
  EXPECT_EQ(wait_for(before_plain + 1,
                     [&] {
                       zmq::message_t m;
                       return plain.recv(m, zmq::recv_flags::dontwait) ? 1 : 0;
                     }),
            0);
  EXPECT_GT(pub.handshake_failure_count(), before_plain) << "a PLAIN subscriber was not counted";

  // Raw TCP: a forged greeting.
  const std::uint64_t before_forged = pub.handshake_failure_count();
  EXPECT_TRUE(RawTcpPeer::connect_and_send(port_of(endpoint)));
  EXPECT_EQ(wait_for(before_forged + 1, [] { return 0; }), 0);
  EXPECT_GT(pub.handshake_failure_count(), before_forged) << "the forged greeting was not counted";
  EXPECT_EQ(authenticator.counts(kSubscriberDomain).accepted, 0u);
}

}  // namespace
}  // namespace stylecast::transport
