// The Foxglove WebSocket server on Boost.Beast (HTTP and WebSocket on one port) and Boost.Asio
// (one thread owns every socket and every piece of state below; publish() posts to it).
#include "stylecast/view/foxglove_server.hpp"

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "stylecast/bag/bag.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::view {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using Json = nlohmann::json;

namespace {

constexpr const char* kSubprotocol = "foxglove.websocket.v1";
constexpr std::uint8_t kMessageData = 0x01;

std::string base64(std::string_view bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(kAlphabet[(v >> s) & 63]);
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

std::string html_escape(std::string_view text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out.push_back(c);
    }
  }
  return out;
}

std::string content_type(const std::filesystem::path& file) {
  const std::string ext = file.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript";
  if (ext == ".css") return "text/css";
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  return "application/octet-stream";
}

struct Channel {
  std::uint32_t id;
  std::string topic, type;
  Json advertisement;  // the entry of an advertise message
};

}  // namespace

// Handlers capture `this`: the io thread is joined before any member goes (stop()), and the
// handlers still queued are destroyed with io_, before the counters they touch.
class FoxgloveServer::Impl {
 public:
  class Session;

  explicit Impl(FoxgloveServerOptions options) : options_(std::move(options)), acceptor_(io_) {
    if (options_.scene) scene_.emplace(*options_.scene);
    beast::error_code ec;
    const auto address = net::ip::make_address(options_.address, ec);
    if (ec) throw InputError(options_.address, "not an IP address: " + ec.message());
    const tcp::endpoint endpoint(address, static_cast<unsigned short>(options_.port));
    acceptor_.open(endpoint.protocol(), ec);
    if (!ec) acceptor_.set_option(net::socket_base::reuse_address(true), ec);
    if (!ec) acceptor_.bind(endpoint, ec);
    if (!ec) acceptor_.listen(net::socket_base::max_listen_connections, ec);
    if (ec)
      throw InputError(options_.address + ":" + std::to_string(options_.port), "cannot listen: " + ec.message());
    port_ = acceptor_.local_endpoint().port();
  }

  void start() {
    accept();
    thread_ = std::thread([this] { io_.run(); });
  }

  void stop() {
    net::post(io_, [this] {
      beast::error_code ec;
      acceptor_.close(ec);
      close_sessions();
    });
    // Sessions end their operations once closed; then run() returns. A client that does not
    // answer the close handshake is cut off after a bound.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (!io_.stopped() && std::chrono::steady_clock::now() < deadline && sessions_alive_.load() > 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    io_.stop();
    if (thread_.joinable()) thread_.join();
  }

  int port() const { return port_; }

  bool publish(const transport::Multipart& frames, std::uint64_t receive_time_ns) {
    auto decoded = transport::decode(frames);
    if (!decoded) return false;
    ++counts_.messages_in;
    auto payload = std::make_shared<const std::string>(frames[2]);
    net::post(io_, [this, topic = frames[0], type = frames[1], payload, receive_time_ns] {
      deliver(topic, type, payload, receive_time_ns);
    });
    if (scene_) {
      std::lock_guard<std::mutex> lock(scene_mutex_);
      if (auto update = scene_->add(*decoded, std::chrono::steady_clock::now(), receive_time_ns)) {
        ++counts_.scene_updates;
        auto scene = std::make_shared<const std::string>(update->SerializeAsString());
        net::post(io_, [this, scene, receive_time_ns] {
          deliver(kSceneTopic, foxglove::SceneUpdate::descriptor()->full_name(), scene, receive_time_ns);
        });
      }
    }
    return true;
  }

  FoxgloveServerCounts counts() const {
    FoxgloveServerCounts c;
    c.clients_connected = counts_.clients_connected;
    c.clients_now = counts_.clients_now;
    c.channels = counts_.channels;
    c.messages_in = counts_.messages_in;
    c.scene_updates = counts_.scene_updates;
    c.messages_sent = counts_.messages_sent;
    c.messages_dropped = counts_.messages_dropped;
    c.http_requests = counts_.http_requests;
    return c;
  }

  // --- on the io thread -------------------------------------------------------------------
  void deliver(const std::string& topic, const std::string& type, const std::shared_ptr<const std::string>& payload,
               std::uint64_t receive_time_ns);
  Json server_info() const {
    return {{"op", "serverInfo"},
            {"name", options_.name},
            {"capabilities", Json::array()},
            {"metadata", {{"protocol", "stylecast topics (msgs/README.md)"}}},
            {"sessionId", session_id_}};
  }
  Json advertise_all() const {
    Json channels = Json::array();
    for (const auto& [topic, c] : channels_) channels.push_back(c.advertisement);
    return {{"op", "advertise"}, {"channels", channels}};
  }
  const std::map<std::string, Channel>& channels() const { return channels_; }
  const FoxgloveServerOptions& options() const { return options_; }
  void add(const std::shared_ptr<Session>& s);
  void remove(const std::shared_ptr<Session>& s);
  std::string status_page() const;

  struct AtomicCounts {
    std::atomic<std::uint64_t> clients_connected{0}, clients_now{0}, channels{0}, messages_in{0}, scene_updates{0}, messages_sent{0},
        messages_dropped{0}, http_requests{0};
  } counts_;
  std::atomic<int> sessions_alive_{0};

 private:
  void accept();
  void close_sessions();

  FoxgloveServerOptions options_;
  net::io_context io_;
  tcp::acceptor acceptor_;
  std::thread thread_;
  int port_ = 0;
  std::string session_id_ = std::to_string(std::chrono::system_clock::now().time_since_epoch().count());
  std::map<std::string, Channel> channels_;
  std::map<std::string, std::string> schemas_;  // type -> base64 FileDescriptorSet
  std::uint32_t next_channel_ = 1;
  std::set<std::shared_ptr<Session>> sessions_;
  // The scene is built on the publisher's thread (publish()), not the io thread.
  std::mutex scene_mutex_;
  std::optional<SceneBuilder> scene_;
};

// One WebSocket client.
class FoxgloveServer::Impl::Session : public std::enable_shared_from_this<Session> {
 public:
  Session(Impl& server, beast::tcp_stream stream) : server_(server), ws_(std::move(stream)) { ++server_.sessions_alive_; }
  ~Session() { --server_.sessions_alive_; }

  void accept(http::request<http::string_body> request) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& response) {
      response.set(http::field::sec_websocket_protocol, kSubprotocol);
      response.set(http::field::server, "stylecast view");
    }));
    ws_.async_accept(request, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->server_.add(self);
      self->send_text(self->server_.server_info().dump());
      self->send_text(self->server_.advertise_all().dump());
      self->read();
    });
  }

  /// Text frames are never dropped (protocol state); Message Data is, when the queue is full.
  void send_text(std::string text) { enqueue(std::make_shared<const std::string>(std::move(text)), false); }
  void send_message(std::uint32_t channel, const std::shared_ptr<const std::string>& payload, std::uint64_t time_ns) {
    const auto it = subscription_of_channel_.find(channel);
    if (it == subscription_of_channel_.end()) return;
    if (queue_.size() >= server_.options().client_queue) {
      ++server_.counts_.messages_dropped;
      return;
    }
    std::string frame;
    frame.reserve(13 + payload->size());
    frame.push_back(static_cast<char>(kMessageData));
    for (int i = 0; i < 4; ++i) frame.push_back(static_cast<char>((it->second >> (8 * i)) & 0xff));
    for (int i = 0; i < 8; ++i) frame.push_back(static_cast<char>((time_ns >> (8 * i)) & 0xff));
    frame += *payload;
    ++server_.counts_.messages_sent;
    enqueue(std::make_shared<const std::string>(std::move(frame)), true);
  }

  /// Beast allows no close while a write is in flight: the close then follows that write.
  void close() {
    closing_ = true;
    if (!writing_) send_close();
  }

 private:
  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->server_.remove(self);
        return;
      }
      const std::string text = beast::buffers_to_string(self->buffer_.data());
      self->buffer_.consume(self->buffer_.size());
      if (self->ws_.got_text())
        self->handle(text);
      else
        self->status(2, "binary messages from clients are not supported (no clientPublish capability)");
      self->read();
    });
  }

  void status(int level, const std::string& message) {
    send_text(Json{{"op", "status"}, {"level", level}, {"message", message}}.dump());
  }

  void handle(const std::string& text) {
    const Json request = Json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (!request.is_object() || !request.contains("op") || !request["op"].is_string()) {
      status(2, "not a JSON object with an 'op'");
      return;
    }
    const std::string op = request["op"];
    if (op == "subscribe" && request.contains("subscriptions") && request["subscriptions"].is_array()) {
      for (const Json& s : request["subscriptions"]) {
        if (!s.is_object() || !s.contains("id") || !s.contains("channelId") || !s["id"].is_number_unsigned() ||
            !s["channelId"].is_number_unsigned()) {
          status(2, "subscribe: each subscription needs a numeric id and channelId");
          continue;
        }
        const auto id = s["id"].get<std::uint32_t>();
        const auto channel = s["channelId"].get<std::uint32_t>();
        bool known = false;
        for (const auto& [topic, c] : server_.channels()) known = known || c.id == channel;
        if (!known) {
          status(1, "subscribe: no channel " + std::to_string(channel));
        } else if (channel_of_subscription_.count(id) != 0) {
          status(2, "subscribe: subscription id " + std::to_string(id) + " is in use");
        } else if (subscription_of_channel_.count(channel) != 0) {
          status(2, "subscribe: channel " + std::to_string(channel) + " is already subscribed");
        } else {
          channel_of_subscription_[id] = channel;
          subscription_of_channel_[channel] = id;
        }
      }
    } else if (op == "unsubscribe" && request.contains("subscriptionIds") && request["subscriptionIds"].is_array()) {
      for (const Json& id : request["subscriptionIds"]) {
        if (!id.is_number_unsigned()) continue;
        const auto it = channel_of_subscription_.find(id.get<std::uint32_t>());
        if (it == channel_of_subscription_.end()) continue;
        subscription_of_channel_.erase(it->second);
        channel_of_subscription_.erase(it);
      }
    } else {
      status(1, "op '" + op + "' is not supported by this server");
    }
  }

  void enqueue(std::shared_ptr<const std::string> frame, bool binary) {
    if (closing_) return;
    queue_.push_back({std::move(frame), binary});
    if (!writing_) write();
  }

  void send_close() {
    queue_.clear();
    ws_.async_close(websocket::close_code::going_away, [self = shared_from_this()](beast::error_code) {});
  }

  void write() {
    writing_ = true;
    ws_.binary(queue_.front().binary);
    ws_.async_write(net::buffer(*queue_.front().bytes), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->queue_.pop_front();
      self->writing_ = false;
      if (ec) {
        self->server_.remove(self);
        return;
      }
      if (self->closing_)
        self->send_close();
      else if (!self->queue_.empty())
        self->write();
    });
  }

  struct Outgoing {
    std::shared_ptr<const std::string> bytes;
    bool binary;
  };
  Impl& server_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  std::deque<Outgoing> queue_;
  bool writing_ = false;
  bool closing_ = false;
  std::map<std::uint32_t, std::uint32_t> channel_of_subscription_, subscription_of_channel_;
};

namespace {

// One HTTP connection: a request, and either a WebSocket upgrade or one response.
class HttpConnection : public std::enable_shared_from_this<HttpConnection> {
 public:
  HttpConnection(FoxgloveServer::Impl& server, tcp::socket socket) : server_(server), stream_(std::move(socket)) {}

  void start() {
    stream_.expires_after(std::chrono::seconds(10));
    http::async_read(stream_, buffer_, request_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (!ec) self->handle();
    });
  }

 private:
  void handle() {
    ++server_.counts_.http_requests;
    if (websocket::is_upgrade(request_)) {
      const std::string offered(request_[http::field::sec_websocket_protocol]);
      if (offered.find(kSubprotocol) == std::string::npos) {
        respond(http::status::bad_request, "text/plain",
                "this server speaks the WebSocket subprotocol foxglove.websocket.v1 only\n");
        return;
      }
      stream_.expires_never();
      std::make_shared<FoxgloveServer::Impl::Session>(server_, std::move(stream_))->accept(std::move(request_));
      return;
    }
    if (request_.method() != http::verb::get) {
      respond(http::status::method_not_allowed, "text/plain", "GET only\n");
      return;
    }
    std::string target(request_.target());
    if (const auto q = target.find('?'); q != std::string::npos) target.resize(q);
    // The status page at /status, and at / when there is no page to serve.
    if (target == "/status" || (target == "/" && server_.options().web_root.empty())) {
      respond(http::status::ok, "text/html; charset=utf-8", server_.status_page());
      return;
    }
    if (target.find("..") != std::string::npos || target.empty() || target[0] != '/' || server_.options().web_root.empty()) {
      respond(http::status::not_found, "text/plain", "not found\n");
      return;
    }
    const std::filesystem::path file = server_.options().web_root / (target == "/" ? "index.html" : target.substr(1));
    std::ifstream in(file, std::ios::binary);
    if (!in) {
      respond(http::status::not_found, "text/plain", "not found\n");
      return;
    }
    std::ostringstream body;
    body << in.rdbuf();
    respond(http::status::ok, content_type(file), body.str());
  }

  void respond(http::status status, const std::string& type, std::string body) {
    auto response = std::make_shared<http::response<http::string_body>>(status, request_.version());
    response->set(http::field::server, "stylecast view");
    response->set(http::field::content_type, type);
    response->set(http::field::cache_control, "no-store");
    response->keep_alive(false);
    response->body() = std::move(body);
    response->prepare_payload();
    http::async_write(stream_, *response, [self = shared_from_this(), response](beast::error_code, std::size_t) {
      beast::error_code ec;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    });
  }

  FoxgloveServer::Impl& server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> request_;
};

}  // namespace

void FoxgloveServer::Impl::accept() {
  acceptor_.async_accept(net::make_strand(io_), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) return;  // closed (stop), or out of descriptors: stop accepting rather than spin
    std::make_shared<HttpConnection>(*this, std::move(socket))->start();
    accept();
  });
}

void FoxgloveServer::Impl::add(const std::shared_ptr<Session>& s) {
  sessions_.insert(s);
  ++counts_.clients_connected;
  counts_.clients_now = sessions_.size();
}

void FoxgloveServer::Impl::remove(const std::shared_ptr<Session>& s) {
  sessions_.erase(s);
  counts_.clients_now = sessions_.size();
}

void FoxgloveServer::Impl::close_sessions() {
  for (const auto& s : sessions_) s->close();
  sessions_.clear();
  counts_.clients_now = 0;
}

void FoxgloveServer::Impl::deliver(const std::string& topic, const std::string& type,
                                   const std::shared_ptr<const std::string>& payload, std::uint64_t receive_time_ns) {
  auto it = channels_.find(topic);
  if (it == channels_.end()) {
    auto schema = schemas_.find(type);
    if (schema == schemas_.end()) {
      const auto* descriptor = google::protobuf::DescriptorPool::generated_pool()->FindMessageTypeByName(type);
      schema = schemas_.emplace(type, base64(bag::descriptor_set_of(*descriptor))).first;
    }
    Channel c{next_channel_++, topic, type, {}};
    c.advertisement = {{"id", c.id},          {"topic", topic},     {"encoding", "protobuf"},
                       {"schemaName", type},  {"schema", schema->second}, {"schemaEncoding", "protobuf"}};
    const std::string advertise = Json{{"op", "advertise"}, {"channels", Json::array({c.advertisement})}}.dump();
    it = channels_.emplace(topic, std::move(c)).first;
    counts_.channels = channels_.size();
    for (const auto& s : sessions_) s->send_text(advertise);
  }
  for (const auto& s : sessions_) s->send_message(it->second.id, payload, receive_time_ns);
}

std::string FoxgloveServer::Impl::status_page() const {
  std::ostringstream page;
  page << "<!doctype html><html><head><meta charset=\"utf-8\"><title>stylecast view</title></head><body>"
       << "<h1>stylecast view</h1><p>Foxglove: open a connection to <code>ws://HOST:" << port_
       << "</code> (Foxglove WebSocket). " << counts_.clients_now.load() << " client(s) connected.</p>"
       << "<table><tr><th>channel</th><th>topic</th><th>type</th></tr>";
  for (const auto& [topic, c] : channels_)
    page << "<tr><td>" << c.id << "</td><td>" << html_escape(topic) << "</td><td>" << html_escape(c.type) << "</td></tr>";
  page << "</table></body></html>\n";
  return page.str();
}

FoxgloveServer::FoxgloveServer(FoxgloveServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  impl_->start();
}

FoxgloveServer::~FoxgloveServer() { impl_->stop(); }

int FoxgloveServer::port() const { return impl_->port(); }

bool FoxgloveServer::publish(const transport::Multipart& frames, std::uint64_t receive_time_ns) {
  return impl_->publish(frames, receive_time_ns);
}

FoxgloveServerCounts FoxgloveServer::counts() const { return impl_->counts(); }

}  // namespace stylecast::view
