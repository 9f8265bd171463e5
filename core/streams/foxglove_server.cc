#include "streams/foxglove_server.h"

#include <algorithm>
#include <deque>
#include <map>
#include <mutex>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <mimic/error.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

namespace mimic {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {
constexpr char kSubprotocol[] = "foxglove.websocket.v1";

nlohmann::json ChannelJson(const StreamChannel& c) {
  return {{"id", c.id},
          {"topic", c.topic},
          {"encoding", c.encoding},
          {"schemaName", c.schema_name},
          {"schema", c.schema},
          {"schemaEncoding", c.schema_encoding}};
}
}  // namespace

struct FoxgloveSession;

struct FoxgloveServer::Impl {
  FoxgloveServer* server = nullptr;
  Options options;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  std::mutex mutex;  // guards channels and sessions; taken before a session's own
  std::vector<StreamChannel> channels;
  std::vector<std::shared_ptr<FoxgloveSession>> sessions;
  std::string session_id;
  void Accept();
};

struct FoxgloveSession : std::enable_shared_from_this<FoxgloveSession> {
  FoxgloveSession(tcp::socket socket, FoxgloveServer::Impl* impl) : ws(std::move(socket)), impl(impl) {}

  websocket::stream<tcp::socket> ws;
  FoxgloveServer::Impl* impl;
  beast::flat_buffer buffer;
  http::request<http::string_body> request;
  struct Out {
    bool text;
    std::string data;
  };
  std::mutex mutex;  // guards what follows
  std::deque<Out> queue;
  size_t queued_bytes = 0;
  bool writing = false, kick_pending = false, open = false, dead = false;
  std::map<uint32_t, int> subscriptions;  // subscription id -> channel id
  std::map<int, uint32_t> by_channel;

  void Start() {
    auto self = shared_from_this();
    http::async_read(ws.next_layer(), buffer, request, [self](beast::error_code ec, size_t) { self->OnRequest(ec); });
  }

  void OnRequest(beast::error_code ec) {
    if (ec) return Drop();
    if (!websocket::is_upgrade(request)) return Drop();
    const std::string asked(request[http::field::sec_websocket_protocol]);
    const bool ours = asked.find(kSubprotocol) != std::string::npos;
    ws.set_option(websocket::stream_base::decorator([ours](websocket::response_type& res) {
      if (ours) res.set(http::field::sec_websocket_protocol, kSubprotocol);
      res.set(http::field::server, "mimic");
    }));
    auto self = shared_from_this();
    ws.async_accept(request, [self](beast::error_code ec) { self->OnAccept(ec); });
  }

  void OnAccept(beast::error_code ec) {
    if (ec) return Drop();
    impl->server->viewers_++;
    {
      std::lock_guard<std::mutex> lock(impl->mutex);
      nlohmann::json info = {{"op", "serverInfo"},
                             {"name", "mimic"},
                             {"capabilities", nlohmann::json::array()},
                             {"metadata", nlohmann::json::object()},
                             {"sessionId", impl->session_id}};
      Control(info.dump());
      nlohmann::json channels = nlohmann::json::array();
      for (const StreamChannel& c : impl->channels) channels.push_back(ChannelJson(c));
      Control(nlohmann::json{{"op", "advertise"}, {"channels", channels}}.dump());
      std::lock_guard<std::mutex> l(mutex);
      open = true;
    }
    spdlog::info("live view: a viewer connected from {}", beast::get_lowest_layer(ws).remote_endpoint(ec).address().to_string());
    Read();
  }

  void Read() {
    auto self = shared_from_this();
    ws.async_read(buffer, [self](beast::error_code ec, size_t) {
      if (ec) return self->Drop();
      if (self->ws.got_text()) self->OnText(beast::buffers_to_string(self->buffer.data()));
      self->buffer.consume(self->buffer.size());
      self->Read();
    });
  }

  void Status(int level, const std::string& message) {
    Control(nlohmann::json{{"op", "status"}, {"level", level}, {"message", message}}.dump());
  }

  void OnText(const std::string& text) {
    nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (!j.is_object() || !j.contains("op") || !j["op"].is_string()) {
      Status(2, "not a JSON object with an 'op' field");
      return;
    }
    const std::string op = j["op"];
    if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
      for (const auto& s : j["subscriptions"]) {
        if (!s.is_object() || !s.contains("id") || !s.contains("channelId") || !s["id"].is_number_unsigned() ||
            !s["channelId"].is_number_integer()) {
          Status(2, "subscribe: each subscription needs 'id' and 'channelId'");
          continue;
        }
        const uint32_t id = s["id"];
        const int channel = s["channelId"];
        bool known = false;
        {
          std::lock_guard<std::mutex> lock(impl->mutex);
          for (const StreamChannel& c : impl->channels) known = known || c.id == channel;
        }
        std::lock_guard<std::mutex> lock(mutex);
        if (!known || channel >= FoxgloveServer::kMaxChannels) {
          QueueLocked(true, nlohmann::json{{"op", "status"}, {"level", 2}, {"message", "subscribe: no channel " + std::to_string(channel)}}.dump());
        } else if (subscriptions.count(id) || by_channel.count(channel)) {
          QueueLocked(true, nlohmann::json{{"op", "status"}, {"level", 1}, {"message", "subscribe: subscription " + std::to_string(id) + " or channel " + std::to_string(channel) + " is taken"}}.dump());
        } else {
          subscriptions[id] = channel;
          by_channel[channel] = id;
          impl->server->subscribers_[size_t(channel)]++;
          impl->server->subscriptions_++;
        }
      }
    } else if (op == "unsubscribe" && j.contains("subscriptionIds") && j["subscriptionIds"].is_array()) {
      std::lock_guard<std::mutex> lock(mutex);
      for (const auto& id : j["subscriptionIds"]) {
        if (!id.is_number_unsigned()) continue;
        const auto it = subscriptions.find(id.get<uint32_t>());
        if (it == subscriptions.end()) continue;
        impl->server->subscribers_[size_t(it->second)]--;
        by_channel.erase(it->second);
        subscriptions.erase(it);
      }
    } else {
      Status(1, "mimic's live view does not support '" + op + "'");
    }
  }

  // A control message: always queued (they are few).
  void Control(std::string text) {
    std::lock_guard<std::mutex> lock(mutex);
    QueueLocked(true, std::move(text));
  }

  void QueueLocked(bool text, std::string data) {
    if (dead) return;
    queued_bytes += data.size();
    queue.push_back({text, std::move(data)});
    if (!writing && !kick_pending) {
      kick_pending = true;
      net::post(ws.get_executor(), [self = shared_from_this()] { self->DoWrite(); });
    }
  }

  // A message of `channel` if subscribed: a binary Message Data frame, unless the queue is full.
  void Offer(int channel, uint64_t time_ns, std::string_view data) {
    std::lock_guard<std::mutex> lock(mutex);
    if (!open || dead) return;
    const auto it = by_channel.find(channel);
    if (it == by_channel.end()) return;
    const size_t size = 1 + 4 + 8 + data.size();
    if (queue.size() >= impl->options.max_messages || queued_bytes + size > impl->options.max_bytes) {
      impl->server->dropped_++;
      return;
    }
    std::string frame;
    frame.reserve(size);
    frame.push_back(char(0x01));
    for (int i = 0; i < 4; ++i) frame.push_back(char((it->second >> (8 * i)) & 0xff));
    for (int i = 0; i < 8; ++i) frame.push_back(char((time_ns >> (8 * i)) & 0xff));
    frame.append(data.data(), data.size());
    impl->server->sent_++;
    QueueLocked(false, std::move(frame));
  }

  void DoWrite() {
    Out* front = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex);
      kick_pending = false;
      if (writing || queue.empty() || dead) return;
      writing = true;
      front = &queue.front();  // a deque keeps it in place while others are pushed behind
    }
    ws.text(front->text);
    auto self = shared_from_this();
    ws.async_write(net::buffer(front->data), [self](beast::error_code ec, size_t) {
      {
        std::lock_guard<std::mutex> lock(self->mutex);
        self->writing = false;
        if (!self->queue.empty()) {
          self->queued_bytes -= self->queue.front().data.size();
          self->queue.pop_front();
        }
      }
      if (ec) return self->Drop();
      self->DoWrite();
    });
  }

  void Drop() {
    std::shared_ptr<FoxgloveSession> keep = shared_from_this();
    {
      std::lock_guard<std::mutex> lock(impl->mutex);
      {
        std::lock_guard<std::mutex> l(mutex);
        if (dead) return;
        dead = true;
        for (const auto& [id, channel] : subscriptions) impl->server->subscribers_[size_t(channel)]--;
        subscriptions.clear();
        by_channel.clear();
        if (open) spdlog::info("live view: a viewer left");
      }
      auto& s = impl->sessions;
      s.erase(std::remove(s.begin(), s.end(), keep), s.end());
    }
    beast::error_code ec;
    beast::get_lowest_layer(ws).close(ec);
  }
};

void FoxgloveServer::Impl::Accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) return;  // closed
    auto session = std::make_shared<FoxgloveSession>(std::move(socket), this);
    {
      std::lock_guard<std::mutex> lock(mutex);
      sessions.push_back(session);
    }
    session->Start();
    Accept();
  });
}

FoxgloveServer::FoxgloveServer(const Options& options) : impl_(std::make_unique<Impl>()) {
  impl_->server = this;
  impl_->options = options;
  impl_->session_id = std::to_string(StreamBus::NowNs());
  const std::string where = options.address + ":" + std::to_string(options.port);
  beast::error_code ec;
  const net::ip::address address = net::ip::make_address(options.address, ec);
  if (ec) throw Error("--live-address '" + options.address + "': not an IP address (" + ec.message() + ")");
  const tcp::endpoint endpoint(address, uint16_t(options.port));
  impl_->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl_->acceptor.bind(endpoint, ec);
  if (!ec) impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) throw Error("live view: cannot listen on " + where + ": " + ec.message() + " (is another run using --live " + std::to_string(options.port) + "? choose another port)");
  port_ = impl_->acceptor.local_endpoint().port();
  impl_->Accept();
  thread_ = std::thread([this] { impl_->ioc.run(); });
}

FoxgloveServer::~FoxgloveServer() { Close(); }

void FoxgloveServer::Advertise(const StreamChannel& channel) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->channels.push_back(channel);
  const std::string text = nlohmann::json{{"op", "advertise"}, {"channels", {ChannelJson(channel)}}}.dump();
  for (const auto& s : impl_->sessions) {
    std::lock_guard<std::mutex> l(s->mutex);
    if (s->open) s->QueueLocked(true, text);
  }
}

bool FoxgloveServer::Wants(const StreamChannel& channel) const {
  return channel.id < kMaxChannels && subscribers_[size_t(channel.id)].load(std::memory_order_relaxed) > 0;
}

void FoxgloveServer::Write(const StreamChannel& channel, uint64_t log_time_ns, std::string_view data) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (const auto& s : impl_->sessions) s->Offer(channel.id, log_time_ns, data);
}

void FoxgloveServer::Close() {
  if (closed_) return;
  closed_ = true;
  net::post(impl_->ioc, [impl = impl_.get()] {
    beast::error_code ec;
    impl->acceptor.close(ec);
    std::vector<std::shared_ptr<FoxgloveSession>> sessions;
    {
      std::lock_guard<std::mutex> lock(impl->mutex);
      sessions = impl->sessions;
    }
    for (const auto& s : sessions) beast::get_lowest_layer(s->ws).close(ec);
    impl->ioc.stop();
  });
  if (thread_.joinable()) thread_.join();
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->sessions.clear();
  }
  spdlog::info("live view: closed; {} viewer connection(s), {} messages sent, {} dropped (slow viewers)", viewers(),
               sent(), dropped());
}

}  // namespace mimic
