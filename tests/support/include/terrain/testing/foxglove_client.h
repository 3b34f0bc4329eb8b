#pragma once
// A real Foxglove WebSocket protocol client for tests (websocketpp, its own I/O thread): connects
// with the foxglove.websocket.v1 subprotocol, records every text and binary message, subscribes,
// advertises client channels and publishes on them.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace terrain {
namespace testing {

class FoxgloveTestClient {
 public:
  using Json = nlohmann::json;
  struct Data {
    uint32_t subscription = 0;
    uint64_t receive_ns = 0;  // the server's receive timestamp in the Message Data [ns]
    uint64_t local_ns = 0;    // this client's wall clock when the message arrived [ns]
    std::string payload;
  };

  // Connects to ws://127.0.0.1:port offering `subprotocol` (empty: none). `read` false: the
  // client stops reading right after the handshake (a stuck client). Throws std::runtime_error
  // when the connection is not open within `timeout` (failure() says why).
  explicit FoxgloveTestClient(uint16_t port,
                              const std::string& subprotocol = "foxglove.websocket.v1",
                              bool read = true,
                              std::chrono::milliseconds timeout = std::chrono::seconds(10));
  ~FoxgloveTestClient();
  FoxgloveTestClient(const FoxgloveTestClient&) = delete;
  FoxgloveTestClient& operator=(const FoxgloveTestClient&) = delete;

  std::string subprotocol() const;  // the one the server selected
  bool closed() const;
  // The server's close code and reason ("1013 too many clients"); empty while open.
  std::string close_reason() const;
  // Waits until the connection is closed; false on timeout.
  bool WaitForClose(std::chrono::milliseconds timeout);

  void SendText(const std::string& text);
  void SendJson(const Json& j) { SendText(j.dump()); }
  void SendBinary(const std::string& data);

  void Subscribe(uint32_t subscription, uint32_t channel);
  void Advertise(uint32_t channel, const std::string& topic, const std::string& encoding,
                 const std::string& schema_name);
  void Publish(uint32_t channel, const std::string& payload);  // Client Message Data (0x01)

  // The first text message (from the start of the connection) for which `pred` holds.
  std::optional<Json> WaitForText(const std::function<bool(const Json&)>& pred,
                                  std::chrono::milliseconds timeout);
  std::optional<Json> WaitForOp(const std::string& op, std::chrono::milliseconds timeout);
  // A status message whose text contains `part`.
  std::optional<Json> WaitForStatus(const std::string& part, std::chrono::milliseconds timeout);
  // The advertised channel (JSON object) of `topic`.
  std::optional<Json> WaitForChannel(const std::string& topic, std::chrono::milliseconds timeout);
  // The `index`-th Message Data (0 = first) of `subscription`.
  std::optional<Data> WaitForData(uint32_t subscription, std::chrono::milliseconds timeout,
                                  size_t index = 0);
  size_t DataCount(uint32_t subscription) const;
  std::vector<Data> AllData(uint32_t subscription) const;
  std::vector<Json> Texts() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testing
}  // namespace terrain
