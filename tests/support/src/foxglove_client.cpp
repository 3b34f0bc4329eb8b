#include "terrain/testing/foxglove_client.h"

#include <stdexcept>
#include <thread>

#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

namespace terrain {
namespace testing {

using WsClient = websocketpp::client<websocketpp::config::asio_client>;

class FoxgloveTestClient::Impl {
 public:
  WsClient ws;
  websocketpp::connection_hdl hdl;
  // Held here: websocketpp's endpoint does not own its connections, pending reads do; a client
  // that stops reading would otherwise lose its connection (the socket closes).
  WsClient::connection_ptr connection;
  std::thread thread;
  mutable std::mutex mutex;
  std::condition_variable cv;
  bool open = false;
  bool closed = false;
  std::string failure;
  std::string close_reason;
  std::string subprotocol;
  std::vector<Json> texts;
  std::vector<Data> data;

  template <typename Pred>
  bool Wait(std::unique_lock<std::mutex>& lock, std::chrono::milliseconds timeout, Pred pred) {
    return cv.wait_for(lock, timeout, pred);
  }
};

FoxgloveTestClient::FoxgloveTestClient(uint16_t port, const std::string& subprotocol, bool read,
                                       std::chrono::milliseconds timeout)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.ws.clear_access_channels(websocketpp::log::alevel::all);
  s.ws.clear_error_channels(websocketpp::log::elevel::all);
  s.ws.init_asio();
  // Keeps the I/O loop running when no read is pending (a client that stopped reading still
  // sends): run() returns when it runs out of work otherwise.
  s.ws.start_perpetual();
  s.ws.set_max_message_size(512u << 20);
  s.ws.set_open_handler([&s, read](websocketpp::connection_hdl h) {
    auto con = s.ws.get_con_from_hdl(h);
    if (!read) con->pause_reading();
    std::lock_guard<std::mutex> lock(s.mutex);
    s.open = true;
    s.subprotocol = con->get_response_header("Sec-WebSocket-Protocol");
    s.cv.notify_all();
  });
  s.ws.set_fail_handler([&s](websocketpp::connection_hdl h) {
    auto con = s.ws.get_con_from_hdl(h);
    std::lock_guard<std::mutex> lock(s.mutex);
    s.closed = true;
    s.failure = con->get_ec().message() + " (HTTP " +
                std::to_string(static_cast<int>(con->get_response_code())) + ")";
    s.cv.notify_all();
  });
  s.ws.set_close_handler([&s](websocketpp::connection_hdl h) {
    auto con = s.ws.get_con_from_hdl(h);
    std::lock_guard<std::mutex> lock(s.mutex);
    s.closed = true;
    s.close_reason =
        std::to_string(con->get_remote_close_code()) + " " + con->get_remote_close_reason();
    s.cv.notify_all();
  });
  s.ws.set_message_handler([&s](websocketpp::connection_hdl, WsClient::message_ptr msg) {
    const uint64_t now =
        static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                  std::chrono::system_clock::now().time_since_epoch())
                                  .count());
    std::lock_guard<std::mutex> lock(s.mutex);
    const std::string& p = msg->get_payload();
    if (msg->get_opcode() == websocketpp::frame::opcode::text) {
      s.texts.push_back(Json::parse(p, nullptr, false));
    } else if (p.size() >= 13 && static_cast<uint8_t>(p[0]) == 0x01) {
      Data d;
      d.local_ns = now;
      for (int i = 0; i < 4; ++i)
        d.subscription |= static_cast<uint32_t>(static_cast<uint8_t>(p[1 + i])) << (8 * i);
      for (int i = 0; i < 8; ++i)
        d.receive_ns |= static_cast<uint64_t>(static_cast<uint8_t>(p[5 + i])) << (8 * i);
      d.payload = p.substr(13);
      s.data.push_back(std::move(d));
    }
    s.cv.notify_all();
  });
  websocketpp::lib::error_code ec;
  auto con = s.ws.get_connection("ws://127.0.0.1:" + std::to_string(port) + "/", ec);
  if (ec) throw std::runtime_error("foxglove test client: " + ec.message());
  if (!subprotocol.empty()) con->add_subprotocol(subprotocol);
  s.hdl = con->get_handle();
  s.connection = con;
  s.ws.connect(con);
  s.thread = std::thread([&s] { s.ws.run(); });
  std::unique_lock<std::mutex> lock(s.mutex);
  if (!s.Wait(lock, timeout, [&s] { return s.open || s.closed; }) || !s.open) {
    const std::string why = s.failure.empty() ? "timeout" : s.failure;
    lock.unlock();
    s.ws.stop();
    s.thread.join();
    throw std::runtime_error("foxglove test client: connection to port " + std::to_string(port) +
                             " failed: " + why);
  }
}

FoxgloveTestClient::~FoxgloveTestClient() {
  Impl& s = *impl_;
  websocketpp::lib::error_code ec;
  s.ws.close(s.hdl, websocketpp::close::status::normal, "done", ec);
  {
    std::unique_lock<std::mutex> lock(s.mutex);
    s.Wait(lock, std::chrono::milliseconds(500), [&s] { return s.closed; });
  }
  s.ws.stop_perpetual();
  s.ws.stop();
  if (s.thread.joinable()) s.thread.join();
}

std::string FoxgloveTestClient::subprotocol() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->subprotocol;
}

std::string FoxgloveTestClient::close_reason() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->close_reason;
}

bool FoxgloveTestClient::WaitForClose(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  return impl_->Wait(lock, timeout, [this] { return impl_->closed; });
}

bool FoxgloveTestClient::closed() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->closed;
}

void FoxgloveTestClient::SendText(const std::string& text) {
  websocketpp::lib::error_code ec;
  impl_->ws.send(impl_->hdl, text, websocketpp::frame::opcode::text, ec);
  if (ec) throw std::runtime_error("foxglove test client: send failed: " + ec.message());
}

void FoxgloveTestClient::SendBinary(const std::string& data) {
  websocketpp::lib::error_code ec;
  impl_->ws.send(impl_->hdl, data, websocketpp::frame::opcode::binary, ec);
  if (ec) throw std::runtime_error("foxglove test client: send failed: " + ec.message());
}

void FoxgloveTestClient::Subscribe(uint32_t subscription, uint32_t channel) {
  SendJson({{"op", "subscribe"},
            {"subscriptions", Json::array({{{"id", subscription}, {"channelId", channel}}})}});
}

void FoxgloveTestClient::Advertise(uint32_t channel, const std::string& topic,
                                   const std::string& encoding, const std::string& schema_name) {
  SendJson({{"op", "advertise"},
            {"channels", Json::array({{{"id", channel},
                                       {"topic", topic},
                                       {"encoding", encoding},
                                       {"schemaName", schema_name}}})}});
}

void FoxgloveTestClient::Publish(uint32_t channel, const std::string& payload) {
  std::string data(5, '\0');
  data[0] = 0x01;
  for (int i = 0; i < 4; ++i) data[1 + i] = static_cast<char>((channel >> (8 * i)) & 0xff);
  SendBinary(data + payload);
}

std::optional<FoxgloveTestClient::Json> FoxgloveTestClient::WaitForText(
    const std::function<bool(const Json&)>& pred, std::chrono::milliseconds timeout) {
  Impl& s = *impl_;
  std::unique_lock<std::mutex> lock(s.mutex);
  std::optional<Json> found;
  s.Wait(lock, timeout, [&] {
    for (const auto& t : s.texts) {
      if (pred(t)) {
        found = t;
        return true;
      }
    }
    return false;
  });
  return found;
}

std::optional<FoxgloveTestClient::Json> FoxgloveTestClient::WaitForOp(
    const std::string& op, std::chrono::milliseconds timeout) {
  return WaitForText([&](const Json& j) { return j.is_object() && j.value("op", "") == op; },
                     timeout);
}

std::optional<FoxgloveTestClient::Json> FoxgloveTestClient::WaitForStatus(
    const std::string& part, std::chrono::milliseconds timeout) {
  return WaitForText(
      [&](const Json& j) {
        return j.is_object() && j.value("op", "") == "status" &&
               j.value("message", "").find(part) != std::string::npos;
      },
      timeout);
}

std::optional<FoxgloveTestClient::Json> FoxgloveTestClient::WaitForChannel(
    const std::string& topic, std::chrono::milliseconds timeout) {
  auto adv = WaitForText(
      [&](const Json& j) {
        if (!j.is_object() || j.value("op", "") != "advertise" || !j.contains("channels"))
          return false;
        for (const auto& c : j.at("channels")) {
          if (c.value("topic", "") == topic) return true;
        }
        return false;
      },
      timeout);
  if (!adv) return std::nullopt;
  for (const auto& c : adv->at("channels")) {
    if (c.value("topic", "") == topic) return c;
  }
  return std::nullopt;
}

std::optional<FoxgloveTestClient::Data> FoxgloveTestClient::WaitForData(
    uint32_t subscription, std::chrono::milliseconds timeout, size_t index) {
  Impl& s = *impl_;
  std::unique_lock<std::mutex> lock(s.mutex);
  std::optional<Data> found;
  s.Wait(lock, timeout, [&] {
    size_t n = 0;
    for (const auto& d : s.data) {
      if (d.subscription != subscription) continue;
      if (n++ == index) {
        found = d;
        return true;
      }
    }
    return false;
  });
  return found;
}

size_t FoxgloveTestClient::DataCount(uint32_t subscription) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  size_t n = 0;
  for (const auto& d : impl_->data) n += d.subscription == subscription;
  return n;
}

std::vector<FoxgloveTestClient::Data> FoxgloveTestClient::AllData(uint32_t subscription) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<Data> out;
  for (const auto& d : impl_->data) {
    if (d.subscription == subscription) out.push_back(d);
  }
  return out;
}

std::vector<FoxgloveTestClient::Json> FoxgloveTestClient::Texts() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->texts;
}

}  // namespace testing
}  // namespace terrain
