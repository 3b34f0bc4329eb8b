#include "terrain/foxglove_bridge/ws_server.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <nlohmann/json.hpp>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include "terrain/core/logging.h"

namespace terrain {
namespace foxglove_bridge {
namespace {

using WsServer = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;
using Json = nlohmann::json;

constexpr uint8_t kMessageDataOpcode = 0x01;        // server -> client
constexpr uint8_t kClientMessageDataOpcode = 0x01;  // client -> server
constexpr long kPumpPeriodMs = 5;                   // queue pump while data waits [ms]

void PutLe32(uint32_t v, char* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((v >> (8 * i)) & 0xff);
}
void PutLe64(uint64_t v, char* out) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((v >> (8 * i)) & 0xff);
}
uint32_t GetLe32(const char* in) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<uint8_t>(in[i])) << (8 * i);
  return v;
}

uint64_t NowNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

Json ChannelJson(ChannelId id, const ChannelSpec& spec) {
  Json c = {{"id", id},
            {"topic", spec.topic},
            {"encoding", spec.encoding},
            {"schemaName", spec.schema_name},
            {"schema", spec.schema}};
  if (!spec.schema_encoding.empty()) c["schemaEncoding"] = spec.schema_encoding;
  return c;
}

// A non-negative integer field of `j` that fits uint32; throws std::invalid_argument naming it.
uint32_t U32Field(const Json& j, const char* name, const char* op) {
  if (!j.is_object() || !j.contains(name)) {
    throw std::invalid_argument(std::string(op) + ": missing '" + name + "'");
  }
  const Json& v = j.at(name);
  if (!v.is_number_integer() || v.get<int64_t>() < 0 || v.get<int64_t>() > 0xffffffffLL) {
    throw std::invalid_argument(std::string(op) + ": '" + name +
                                "' must be an integer in [0, 2^32)");
  }
  return static_cast<uint32_t>(v.get<int64_t>());
}

std::string StringField(const Json& j, const char* name, const char* op, bool required) {
  if (!j.contains(name) || j.at(name).is_null()) {
    if (required) throw std::invalid_argument(std::string(op) + ": missing '" + name + "'");
    return "";
  }
  if (!j.at(name).is_string())
    throw std::invalid_argument(std::string(op) + ": '" + name + "' must be a string");
  return j.at(name).get<std::string>();
}

const Json& ArrayField(const Json& j, const char* name, const char* op) {
  if (!j.contains(name) || !j.at(name).is_array()) {
    throw std::invalid_argument(std::string(op) + ": '" + name + "' must be an array");
  }
  return j.at(name);
}

}  // namespace

class FoxgloveServer::Impl {
 public:
  explicit Impl(ServerOptions options) : options_(std::move(options)) {}

  struct Outgoing {
    std::string data;
    bool binary = false;
    bool droppable = false;
    bool catch_up = false;  // fed by a CatchUpSource: never dropped, counted in catch_up_bytes
  };
  struct CatchUp {
    ChannelId channel = 0;
    std::shared_ptr<CatchUpSource> next;
  };
  struct Client {
    ClientId id = 0;
    Hdl hdl;
    std::string remote;
    std::map<uint32_t, ChannelId> subscriptions;   // subscription id -> channel
    std::map<ChannelId, uint32_t> by_channel;      // channel -> subscription id
    std::map<uint32_t, ClientChannel> advertised;  // client channels
    std::deque<Outgoing> queue;
    size_t stream_bytes = 0;        // droppable bytes queued
    size_t reliable_bytes = 0;      // never-dropped bytes queued
    size_t catch_up_bytes = 0;      // catch-up bytes queued
    std::deque<CatchUp> catch_ups;  // the first one is being fed
    bool stuck = false;             // over reliable_byte_limit: being closed
    bool close_sent = false;
  };

  // --- queueing (mutex_ held) ---
  void EnqueueLocked(Client& c, Outgoing&& m) {
    if (c.stuck) return;
    const size_t size = m.data.size();
    if (m.droppable) {
      if (size > options_.queue_byte_limit) {
        ++dropped_;
        return;
      }
      // Drop the oldest stream messages until the new one fits.
      for (auto it = c.queue.begin();
           c.stream_bytes + size > options_.queue_byte_limit && it != c.queue.end();) {
        if (it->droppable) {
          c.stream_bytes -= it->data.size();
          it = c.queue.erase(it);
          ++dropped_;
        } else {
          ++it;
        }
      }
      c.stream_bytes += size;
    } else {
      if (c.reliable_bytes + size > options_.reliable_byte_limit) {
        c.stuck = true;
        log::Warn("foxglove") << "client " << c.id << " (" << c.remote << ") has "
                              << c.reliable_bytes
                              << " bytes of plans/status unsent: disconnecting it";
        return;
      }
      c.reliable_bytes += size;
    }
    c.queue.push_back(std::move(m));
  }

  void EnqueueText(Client& c, const Json& j) {
    Outgoing m;
    m.data = j.dump(-1, ' ', false, Json::error_handler_t::replace);
    m.binary = false;
    m.droppable = false;
    EnqueueLocked(c, std::move(m));
  }

  void StatusLocked(Client& c, StatusLevel level, const std::string& message) {
    if (level == StatusLevel::kError) ++client_errors_;
    EnqueueText(c,
                Json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}});
  }

  void SchedulePump() {
    if (!running_.load() || pump_posted_.exchange(true)) return;
    ws_.get_io_service().post([this] { Pump(); });
  }

  static size_t& QueuedBytes(Client& c, const Outgoing& m) {
    return m.droppable ? c.stream_bytes : (m.catch_up ? c.catch_up_bytes : c.reliable_bytes);
  }

  // On the I/O thread: tops up the queues of clients with a catch-up in progress, up to
  // queue_byte_limit of stream + catch-up bytes. The sources run without mutex_ (they take
  // their owner's locks).
  void FeedCatchUps() {
    struct Feed {
      ClientId client;
      ChannelId channel;
      std::shared_ptr<CatchUpSource> next;
      size_t room;  // [bytes]
    };
    std::vector<Feed> feeds;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& [id, c] : clients_) {
        if (c.stuck) continue;
        while (!c.catch_ups.empty() && c.by_channel.count(c.catch_ups.front().channel) == 0)
          c.catch_ups.pop_front();  // unsubscribed: that catch-up ends
        const size_t queued = c.stream_bytes + c.catch_up_bytes;
        if (c.catch_ups.empty() || queued >= options_.queue_byte_limit) continue;
        feeds.push_back({id, c.catch_ups.front().channel, c.catch_ups.front().next,
                         options_.queue_byte_limit - queued});
      }
    }
    for (auto& f : feeds) {
      std::vector<std::pair<uint64_t, std::string>> messages;
      size_t bytes = 0;
      bool done = false;
      while (bytes < f.room) {
        uint64_t stamp = 0;
        std::string payload;
        if (!(*f.next)(&stamp, &payload)) {
          done = true;
          break;
        }
        bytes += 13 + payload.size();
        messages.emplace_back(stamp, std::move(payload));
      }
      std::lock_guard<std::mutex> lock(mutex_);
      auto cit = clients_.find(f.client);
      if (cit == clients_.end()) continue;
      Client& c = cit->second;
      const bool current = !c.catch_ups.empty() && c.catch_ups.front().next == f.next;
      auto sub = c.by_channel.find(f.channel);
      if (!current || c.stuck || sub == c.by_channel.end()) continue;
      for (auto& [stamp, payload] : messages) {
        Outgoing m = DataFrame(sub->second, stamp, payload, /*droppable=*/false);
        m.catch_up = true;
        c.catch_up_bytes += m.data.size();
        c.queue.push_back(std::move(m));
        ++catch_up_messages_;
      }
      if (done) c.catch_ups.pop_front();
    }
  }

  // On the I/O thread: moves queued messages to the sockets that have room.
  void Pump() {
    pump_posted_.store(false);
    FeedCatchUps();
    struct Send {
      Hdl hdl;
      Outgoing m;
    };
    std::vector<Send> sends;
    std::vector<Hdl> to_close;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& [id, c] : clients_) {
        if (c.stuck) {
          if (!c.close_sent) {
            c.close_sent = true;
            c.queue.clear();
            c.catch_ups.clear();
            c.stream_bytes = c.reliable_bytes = c.catch_up_bytes = 0;
            ++disconnected_;
            to_close.push_back(c.hdl);
          }
          continue;
        }
        if (c.queue.empty()) continue;
        websocketpp::lib::error_code ec;
        auto con = ws_.get_con_from_hdl(c.hdl, ec);
        if (ec || !con || con->get_state() != websocketpp::session::state::open) continue;
        size_t buffered = con->get_buffered_amount();
        while (!c.queue.empty() && buffered < options_.in_flight_byte_limit) {
          Outgoing m = std::move(c.queue.front());
          c.queue.pop_front();
          QueuedBytes(c, m) -= m.data.size();
          buffered += m.data.size();
          sends.push_back({c.hdl, std::move(m)});
        }
      }
    }
    for (auto& s : sends) {
      websocketpp::lib::error_code ec;
      ws_.send(s.hdl, s.m.data,
               s.m.binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text,
               ec);
      if (!ec) {
        ++messages_sent_;
        bytes_sent_ += s.m.data.size();
      }
    }
    for (auto& hdl : to_close) {
      websocketpp::lib::error_code ec;
      ws_.close(hdl, websocketpp::close::status::policy_violation, "send queue over its limit", ec);
    }
  }

  void ArmTimer() {
    ws_.set_timer(kPumpPeriodMs, [this](const websocketpp::lib::error_code& ec) {
      if (ec || !running_.load()) return;
      Pump();
      ArmTimer();
    });
  }

  // --- websocketpp handlers (I/O thread) ---
  bool OnValidate(Hdl hdl) {
    auto con = ws_.get_con_from_hdl(hdl);
    const auto& requested = con->get_requested_subprotocols();
    if (std::find(requested.begin(), requested.end(), kSubprotocol) == requested.end()) {
      log::Warn("foxglove") << "refused a connection from " << con->get_remote_endpoint()
                            << " without the subprotocol " << kSubprotocol;
      con->set_status(websocketpp::http::status_code::bad_request);
      con->set_body(std::string("this server speaks the WebSocket subprotocol ") + kSubprotocol +
                    "\n");
      return false;
    }
    con->select_subprotocol(kSubprotocol);
    return true;
  }

  void OnHttp(Hdl hdl) {
    auto con = ws_.get_con_from_hdl(hdl);
    const std::string method = con->get_request().get_method();
    std::string path = con->get_resource();
    const size_t query = path.find_first_of("?#");
    if (query != std::string::npos) path.resize(query);
    if (options_.http_root.empty()) {
      con->set_status(websocketpp::http::status_code::ok);
      con->append_header("Content-Type", "text/plain");
      con->set_body(options_.name + ": a Foxglove WebSocket server (subprotocol " + kSubprotocol +
                    "); connect Foxglove to ws://<host>:" + std::to_string(port_) + "\n");
      return;
    }
    auto reply = [&con](websocketpp::http::status_code::value code, const std::string& type,
                        const std::string& body) {
      con->set_status(code);
      con->append_header("Content-Type", type);
      con->append_header("Cache-Control", "no-cache");
      con->set_body(body);
    };
    if (method != "GET" && method != "HEAD") {
      reply(websocketpp::http::status_code::method_not_allowed, "text/plain",
            "method " + method + " not allowed: the operator page is read with GET\n");
      return;
    }
    const std::string name = path == "/" ? "index.html" : path.substr(1);
    const bool plain_name = !name.empty() && name[0] != '.' && path[0] == '/' &&
                            std::all_of(name.begin(), name.end(), [](char ch) {
                              return std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' ||
                                     ch == '_' || ch == '-';
                            });
    std::string body;
    if (plain_name) {
      std::ifstream in(options_.http_root + "/" + name, std::ios::binary);
      if (in) {
        std::ostringstream text;
        text << in.rdbuf();
        body = text.str();
      }
    }
    if (!plain_name || body.empty()) {
      reply(websocketpp::http::status_code::not_found, "text/plain",
            "404 not found: " + path + " (this server has the operator page at / and the " +
                "Foxglove WebSocket protocol, subprotocol " + kSubprotocol +
                ", on the same port)\n");
      return;
    }
    static const std::map<std::string, std::string> kTypes = {
        {"html", "text/html; charset=utf-8"},
        {"js", "text/javascript; charset=utf-8"},
        {"mjs", "text/javascript; charset=utf-8"},
        {"css", "text/css; charset=utf-8"},
        {"png", "image/png"},
        {"svg", "image/svg+xml"},
        {"json", "application/json"},
        {"ico", "image/x-icon"}};
    const size_t dot = name.rfind('.');
    const auto type = dot == std::string::npos ? kTypes.end() : kTypes.find(name.substr(dot + 1));
    reply(websocketpp::http::status_code::ok,
          type == kTypes.end() ? "application/octet-stream" : type->second,
          method == "HEAD" ? std::string() : body);
  }

  void OnOpen(Hdl hdl) {
    auto con = ws_.get_con_from_hdl(hdl);
    std::unique_lock<std::mutex> lock(mutex_);
    if (clients_.size() >= options_.max_clients) {
      lock.unlock();
      ++clients_refused_;
      const std::string why = "too many clients: " + std::to_string(options_.max_clients) +
                              " are connected (server.max_clients); try again later";
      log::Warn("foxglove") << "refused a client from " << con->get_remote_endpoint() << ": "
                            << why;
      // An error status first (Foxglove shows it), then the close with the reason (a browser's
      // WebSocket close event carries it).
      websocketpp::lib::error_code ec;
      ws_.send(
          hdl,
          Json{{"op", "status"}, {"level", static_cast<int>(StatusLevel::kError)}, {"message", why}}
              .dump(),
          websocketpp::frame::opcode::text, ec);
      ws_.close(hdl, websocketpp::close::status::try_again_later, "too many clients", ec);
      return;
    }
    const ClientId id = next_client_++;
    Client& c = clients_[id];
    c.id = id;
    c.hdl = hdl;
    c.remote = con->get_remote_endpoint();
    by_hdl_[hdl] = id;
    ++clients_total_;
    Json info = {{"op", "serverInfo"},
                 {"name", options_.name},
                 {"capabilities", Json::array({"clientPublish"})},
                 {"supportedEncodings", options_.supported_encodings},
                 {"metadata", Json::object()},
                 {"sessionId", session_id_}};
    EnqueueText(c, info);
    Json channels = Json::array();
    for (const auto& [cid, spec] : channels_) channels.push_back(ChannelJson(cid, spec));
    EnqueueText(c, Json{{"op", "advertise"}, {"channels", channels}});
    log::Info("foxglove") << "client " << id << " connected from " << c.remote;
    SchedulePump();
  }

  void OnClose(Hdl hdl) {
    websocketpp::lib::error_code ec;
    auto con = ws_.get_con_from_hdl(hdl, ec);
    std::string why;
    if (con) {
      why = websocketpp::close::status::get_string(con->get_remote_close_code());
      if (!con->get_remote_close_reason().empty())
        why += " '" + con->get_remote_close_reason() + "'";
      if (con->get_ec()) why += ", " + con->get_ec().message();
      const auto local = con->get_local_close_code();
      if (local != websocketpp::close::status::normal &&
          local != websocketpp::close::status::blank) {
        why += "; closed by the server: " + websocketpp::close::status::get_string(local) + " '" +
               con->get_local_close_reason() + "'";
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = by_hdl_.find(hdl);
    if (it == by_hdl_.end()) return;
    auto c = clients_.find(it->second);
    if (c != clients_.end()) {
      log::Info("foxglove") << "client " << c->first << " (" << c->second.remote
                            << ") disconnected: " << why;
      clients_.erase(c);
    }
    by_hdl_.erase(it);
  }

  void OnMessage(Hdl hdl, WsServer::message_ptr msg) {
    ClientId id = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = by_hdl_.find(hdl);
      if (it == by_hdl_.end()) return;
      id = it->second;
    }
    std::string error;
    try {
      if (msg->get_opcode() == websocketpp::frame::opcode::text) {
        HandleText(id, msg->get_payload());
      } else {
        HandleBinary(id, msg->get_payload());
      }
    } catch (const std::exception& e) {
      error = e.what();
    }
    if (!error.empty()) {
      std::lock_guard<std::mutex> lock(mutex_);
      auto c = clients_.find(id);
      if (c != clients_.end()) StatusLocked(c->second, StatusLevel::kError, error);
      log::Debug("foxglove") << "client " << id << ": " << error;
    }
    SchedulePump();
  }

  // Throws std::invalid_argument with the message for the client.
  void HandleText(ClientId id, const std::string& text) {
    std::vector<ChannelId> subscribed;
    HandleTextLocked(id, text, &subscribed);
    if (subscribe_handler_) {
      for (ChannelId ch : subscribed) subscribe_handler_(id, ch);
    }
  }

  void HandleTextLocked(ClientId id, const std::string& text, std::vector<ChannelId>* subscribed) {
    Json j;
    try {
      j = Json::parse(text);
    } catch (const Json::exception& e) {
      throw std::invalid_argument(std::string("malformed JSON: ") + e.what());
    }
    if (!j.is_object() || !j.contains("op") || !j.at("op").is_string()) {
      throw std::invalid_argument("a text message must be a JSON object with a string 'op'");
    }
    const std::string op = j.at("op").get<std::string>();
    std::lock_guard<std::mutex> lock(mutex_);
    auto cit = clients_.find(id);
    if (cit == clients_.end()) return;
    Client& c = cit->second;
    std::vector<std::string> errors;  // one op may carry several bad entries; the rest apply
    if (op == "subscribe") {
      for (const Json& s : ArrayField(j, "subscriptions", "subscribe")) {
        try {
          const uint32_t sub = U32Field(s, "id", "subscribe");
          const uint32_t channel = U32Field(s, "channelId", "subscribe");
          if (channels_.count(channel) == 0) {
            throw std::invalid_argument("subscribe: unknown channel id " + std::to_string(channel));
          }
          if (c.subscriptions.count(sub) != 0) {
            throw std::invalid_argument("subscribe: subscription id " + std::to_string(sub) +
                                        " is already in use");
          }
          if (c.by_channel.count(channel) != 0) {
            throw std::invalid_argument("subscribe: channel " + std::to_string(channel) +
                                        " is already subscribed (subscription " +
                                        std::to_string(c.by_channel.at(channel)) + ")");
          }
          c.subscriptions[sub] = channel;
          c.by_channel[channel] = sub;
          subscribed->push_back(channel);
        } catch (const std::invalid_argument& e) {
          errors.push_back(e.what());
        }
      }
    } else if (op == "unsubscribe") {
      for (const Json& s : ArrayField(j, "subscriptionIds", "unsubscribe")) {
        if (!s.is_number_integer() || c.subscriptions.count(s.get<int64_t>()) == 0) {
          errors.push_back("unsubscribe: unknown subscription id " + s.dump());
          continue;
        }
        const uint32_t sub = static_cast<uint32_t>(s.get<int64_t>());
        c.by_channel.erase(c.subscriptions.at(sub));
        c.subscriptions.erase(sub);
      }
    } else if (op == "advertise") {
      for (const Json& a : ArrayField(j, "channels", "advertise")) {
        try {
          ClientChannel ch;
          ch.id = U32Field(a, "id", "advertise");
          ch.topic = StringField(a, "topic", "advertise", true);
          ch.encoding = StringField(a, "encoding", "advertise", true);
          ch.schema_name = StringField(a, "schemaName", "advertise", true);
          ch.schema = StringField(a, "schema", "advertise", false);
          ch.schema_encoding = StringField(a, "schemaEncoding", "advertise", false);
          const auto& enc = options_.supported_encodings;
          if (std::find(enc.begin(), enc.end(), ch.encoding) == enc.end()) {
            std::string list;
            for (const auto& e : enc) list += (list.empty() ? "" : ", ") + e;
            throw std::invalid_argument("advertise: channel " + std::to_string(ch.id) + " ('" +
                                        ch.topic + "'): encoding '" + ch.encoding +
                                        "' is not supported (" + list + ")");
          }
          if (c.advertised.count(ch.id) != 0) {
            throw std::invalid_argument("advertise: client channel id " + std::to_string(ch.id) +
                                        " is already advertised");
          }
          log::Info("foxglove") << "client " << id << " advertised '" << ch.topic << "' ("
                                << ch.encoding << ", " << ch.schema_name << ")";
          c.advertised[ch.id] = std::move(ch);
        } catch (const std::invalid_argument& e) {
          errors.push_back(e.what());
        }
      }
    } else if (op == "unadvertise") {
      for (const Json& s : ArrayField(j, "channelIds", "unadvertise")) {
        if (!s.is_number_integer() || c.advertised.erase(s.get<int64_t>()) == 0) {
          errors.push_back("unadvertise: unknown client channel id " + s.dump());
        }
      }
    } else if (op == "getParameters" || op == "setParameters" ||
               op == "subscribeParameterUpdates" || op == "unsubscribeParameterUpdates" ||
               op == "subscribeConnectionGraph" || op == "unsubscribeConnectionGraph" ||
               op == "fetchAsset") {
      errors.push_back("op '" + op +
                       "' needs a capability this server does not have (it has: clientPublish)");
    } else {
      errors.push_back("unknown op '" + op + "'");
    }
    for (const auto& e : errors) StatusLocked(c, StatusLevel::kError, e);
  }

  void HandleBinary(ClientId id, const std::string& data) {
    if (data.empty()) throw std::invalid_argument("empty binary message");
    const uint8_t opcode = static_cast<uint8_t>(data[0]);
    if (opcode != kClientMessageDataOpcode) {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "0x%02x", opcode);
      throw std::invalid_argument(std::string("unsupported binary opcode ") + hex);
    }
    if (data.size() < 5)
      throw std::invalid_argument("client message data shorter than its 5-byte header");
    const uint32_t channel_id = GetLe32(data.data() + 1);
    ClientChannel channel;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto c = clients_.find(id);
      if (c == clients_.end()) return;
      auto ch = c->second.advertised.find(channel_id);
      if (ch == c->second.advertised.end()) {
        throw std::invalid_argument("message on client channel " + std::to_string(channel_id) +
                                    ", which was not advertised");
      }
      channel = ch->second;
    }
    ++client_messages_;
    if (!handler_) return;
    const std::string error = handler_(id, channel, data.substr(5));
    if (!error.empty()) throw std::invalid_argument(error);
  }

  static Outgoing DataFrame(uint32_t subscription, uint64_t stamp_ns, const std::string& payload,
                            bool droppable) {
    Outgoing m;
    m.binary = true;
    m.droppable = droppable;
    m.data.resize(13 + payload.size());
    m.data[0] = static_cast<char>(kMessageDataOpcode);
    PutLe32(subscription, &m.data[1]);
    PutLe64(stamp_ns, &m.data[5]);
    if (!payload.empty()) std::memcpy(&m.data[13], payload.data(), payload.size());
    return m;
  }

  ServerOptions options_;
  ClientMessageHandler handler_;
  SubscribeHandler subscribe_handler_;
  WsServer ws_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<bool> pump_posted_{false};
  uint16_t port_ = 0;
  std::string session_id_ = std::to_string(NowNs());

  mutable std::mutex mutex_;
  std::map<ChannelId, ChannelSpec> channels_;
  ChannelId next_channel_ = 1;
  std::map<ClientId, Client> clients_;
  std::map<Hdl, ClientId, std::owner_less<Hdl>> by_hdl_;
  ClientId next_client_ = 1;

  std::atomic<uint64_t> clients_total_{0}, messages_sent_{0}, bytes_sent_{0}, dropped_{0},
      client_errors_{0}, disconnected_{0}, client_messages_{0}, clients_refused_{0},
      catch_up_messages_{0};
};

FoxgloveServer::FoxgloveServer(ServerOptions options) {
  if (options.address.empty()) throw std::invalid_argument("foxglove server: empty address");
  if (options.name.empty()) throw std::invalid_argument("foxglove server: empty name");
  if (options.queue_byte_limit == 0 || options.in_flight_byte_limit == 0 ||
      options.reliable_byte_limit == 0 || options.max_incoming_message_bytes == 0) {
    throw std::invalid_argument("foxglove server: byte limits must be positive");
  }
  if (options.max_clients == 0) {
    throw std::invalid_argument("foxglove server: max_clients must be positive");
  }
  impl_ = std::make_unique<Impl>(std::move(options));
}

FoxgloveServer::~FoxgloveServer() { Stop(); }

void FoxgloveServer::SetClientMessageHandler(ClientMessageHandler handler) {
  impl_->handler_ = std::move(handler);
}
void FoxgloveServer::SetSubscribeHandler(SubscribeHandler handler) {
  impl_->subscribe_handler_ = std::move(handler);
}

void FoxgloveServer::Start() {
  Impl& s = *impl_;
  if (s.running_.load()) return;
  s.ws_.clear_access_channels(websocketpp::log::alevel::all);
  s.ws_.clear_error_channels(websocketpp::log::elevel::all);
  s.ws_.init_asio();
  s.ws_.set_reuse_addr(true);
  s.ws_.set_max_message_size(s.options_.max_incoming_message_bytes);
  s.ws_.set_validate_handler([&s](Hdl h) { return s.OnValidate(h); });
  s.ws_.set_http_handler([&s](Hdl h) { s.OnHttp(h); });
  s.ws_.set_open_handler([&s](Hdl h) { s.OnOpen(h); });
  s.ws_.set_close_handler([&s](Hdl h) { s.OnClose(h); });
  s.ws_.set_fail_handler([&s](Hdl h) { s.OnClose(h); });
  s.ws_.set_message_handler([&s](Hdl h, WsServer::message_ptr m) { s.OnMessage(h, m); });
  const std::string where = s.options_.address + ":" + std::to_string(s.options_.port);
  websocketpp::lib::error_code ec;
  boost::system::error_code aec;
  const auto address = boost::asio::ip::make_address(s.options_.address, aec);
  if (aec)
    throw std::runtime_error("foxglove server: bad address '" + s.options_.address +
                             "': " + aec.message());
  // websocketpp reports a failed bind as "Underlying Transport Error" and logs the system error:
  // capture that log line for the message.
  std::ostringstream listen_log;
  s.ws_.get_elog().set_ostream(&listen_log);
  s.ws_.set_error_channels(websocketpp::log::elevel::all);
  s.ws_.listen(boost::asio::ip::tcp::endpoint(address, s.options_.port), ec);
  s.ws_.clear_error_channels(websocketpp::log::elevel::all);
  s.ws_.get_elog().set_ostream(&std::cerr);
  if (ec) {
    std::string detail = listen_log.str();
    const auto at = detail.find("] ");
    if (at != std::string::npos) detail = detail.substr(detail.rfind("] ") + 2);
    while (!detail.empty() && (detail.back() == '\n' || detail.back() == ' ')) detail.pop_back();
    throw std::runtime_error("foxglove server: cannot listen on " + where + ": " +
                             (detail.empty() ? ec.message() : detail));
  }
  s.ws_.start_accept(ec);
  if (ec)
    throw std::runtime_error("foxglove server: cannot accept on " + where + ": " + ec.message());
  const auto local = s.ws_.get_local_endpoint(aec);
  if (aec)
    throw std::runtime_error("foxglove server: no local endpoint on " + where + ": " +
                             aec.message());
  s.port_ = local.port();
  s.running_.store(true);
  s.ArmTimer();
  s.thread_ = std::thread([&s] {
    try {
      s.ws_.run();
    } catch (const std::exception& e) {
      log::Error("foxglove") << "server I/O thread ended: " << e.what();
    }
  });
}

void FoxgloveServer::Stop() {
  Impl& s = *impl_;
  if (!s.running_.exchange(false)) return;
  s.ws_.get_io_service().post([&s] {
    websocketpp::lib::error_code ec;
    s.ws_.stop_listening(ec);
    std::vector<Hdl> hdls;
    {
      std::lock_guard<std::mutex> lock(s.mutex_);
      for (auto& [id, c] : s.clients_) hdls.push_back(c.hdl);
    }
    for (auto& h : hdls)
      s.ws_.close(h, websocketpp::close::status::going_away, "server stopping", ec);
  });
  // Give the close handshakes a moment, then stop the loop.
  for (int i = 0; i < 50; ++i) {
    {
      std::lock_guard<std::mutex> lock(s.mutex_);
      if (s.clients_.empty()) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  s.ws_.stop();
  if (s.thread_.joinable()) s.thread_.join();
}

uint16_t FoxgloveServer::port() const { return impl_->port_; }

ChannelId FoxgloveServer::AddChannel(const ChannelSpec& spec) {
  if (spec.topic.empty() || spec.encoding.empty() || spec.schema_name.empty()) {
    throw std::invalid_argument(
        "foxglove channel: topic, encoding and schema name must not be empty (topic '" +
        spec.topic + "')");
  }
  Impl& s = *impl_;
  ChannelId id;
  {
    std::lock_guard<std::mutex> lock(s.mutex_);
    id = s.next_channel_++;
    s.channels_[id] = spec;
    const Json msg = {{"op", "advertise"}, {"channels", Json::array({ChannelJson(id, spec)})}};
    for (auto& [cid, c] : s.clients_) s.EnqueueText(c, msg);
  }
  s.SchedulePump();
  return id;
}

void FoxgloveServer::RemoveChannel(ChannelId channel) {
  Impl& s = *impl_;
  {
    std::lock_guard<std::mutex> lock(s.mutex_);
    if (s.channels_.erase(channel) == 0) return;
    const Json msg = {{"op", "unadvertise"}, {"channelIds", Json::array({channel})}};
    for (auto& [cid, c] : s.clients_) {
      auto sub = c.by_channel.find(channel);
      if (sub != c.by_channel.end()) {
        c.subscriptions.erase(sub->second);
        c.by_channel.erase(sub);
      }
      s.EnqueueText(c, msg);
    }
  }
  s.SchedulePump();
}

void FoxgloveServer::Publish(ChannelId channel, uint64_t receive_timestamp_ns,
                             const std::string& payload) {
  Impl& s = *impl_;
  bool any = false;
  {
    std::lock_guard<std::mutex> lock(s.mutex_);
    auto spec = s.channels_.find(channel);
    if (spec == s.channels_.end()) return;
    for (auto& [cid, c] : s.clients_) {
      auto sub = c.by_channel.find(channel);
      if (sub == c.by_channel.end()) continue;
      s.EnqueueLocked(
          c, Impl::DataFrame(sub->second, receive_timestamp_ns, payload, spec->second.droppable));
      any = true;
    }
  }
  if (any) s.SchedulePump();
}

bool FoxgloveServer::SendTo(ClientId client, ChannelId channel, uint64_t receive_timestamp_ns,
                            const std::string& payload) {
  Impl& s = *impl_;
  {
    std::lock_guard<std::mutex> lock(s.mutex_);
    auto c = s.clients_.find(client);
    if (c == s.clients_.end()) return false;
    auto sub = c->second.by_channel.find(channel);
    if (sub == c->second.by_channel.end()) return false;
    s.EnqueueLocked(c->second, Impl::DataFrame(sub->second, receive_timestamp_ns, payload, false));
  }
  s.SchedulePump();
  return true;
}

bool FoxgloveServer::StartCatchUp(ClientId client, ChannelId channel, CatchUpSource next) {
  if (!next) throw std::invalid_argument("foxglove server: StartCatchUp without a source");
  Impl& s = *impl_;
  {
    std::lock_guard<std::mutex> lock(s.mutex_);
    auto c = s.clients_.find(client);
    if (c == s.clients_.end() || c->second.by_channel.count(channel) == 0) return false;
    c->second.catch_ups.push_back({channel, std::make_shared<CatchUpSource>(std::move(next))});
  }
  s.SchedulePump();
  return true;
}

void FoxgloveServer::SendStatus(ClientId client, StatusLevel level, const std::string& message) {
  Impl& s = *impl_;
  {
    std::lock_guard<std::mutex> lock(s.mutex_);
    auto c = s.clients_.find(client);
    if (c == s.clients_.end()) return;
    s.StatusLocked(c->second, level, message);
  }
  s.SchedulePump();
}

size_t FoxgloveServer::SubscriberCount(ChannelId channel) const {
  std::lock_guard<std::mutex> lock(impl_->mutex_);
  size_t n = 0;
  for (const auto& [cid, c] : impl_->clients_) n += c.by_channel.count(channel);
  return n;
}

ServerStats FoxgloveServer::stats() const {
  const Impl& s = *impl_;
  ServerStats st;
  {
    std::lock_guard<std::mutex> lock(s.mutex_);
    st.clients = s.clients_.size();
  }
  st.clients_total = s.clients_total_.load();
  st.messages_sent = s.messages_sent_.load();
  st.bytes_sent = s.bytes_sent_.load();
  st.messages_dropped = s.dropped_.load();
  st.client_errors = s.client_errors_.load();
  st.clients_disconnected = s.disconnected_.load();
  st.client_messages = s.client_messages_.load();
  st.clients_refused = s.clients_refused_.load();
  st.catch_up_messages = s.catch_up_messages_.load();
  return st;
}

}  // namespace foxglove_bridge
}  // namespace terrain
