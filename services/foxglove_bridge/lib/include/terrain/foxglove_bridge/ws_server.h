#pragma once
// A Foxglove WebSocket protocol server (subprotocol foxglove.websocket.v1, the spec is
// foxglove/ws-protocol docs/spec.md) on websocketpp: serverInfo, advertise / unadvertise,
// subscribe / unsubscribe, binary Message Data (opcode 0x01: subscription id, receive
// timestamp [ns], payload), and with the clientPublish capability client advertise /
// unadvertise and Client Message Data (opcode 0x01: channel id, payload). Errors in what a
// client sends (malformed JSON, unknown op, unknown channel, ...) get a status message
// (level error) to that client; the server goes on. No DDS here.
//
// Traffic is bounded per client: every outgoing message goes through the client's queue.
// Stream channels (ChannelSpec::droppable) share queue_byte_limit: a new message pushes out
// the oldest queued stream messages (counted as dropped). Messages that are never dropped
// (plans, advertisements, status) have reliable_byte_limit; a client that lets more pile up is
// stuck and is disconnected. The queue hands messages to the socket only while less than
// in_flight_byte_limit is waiting there, so a slow client never holds more than about
// queue_byte_limit + reliable_byte_limit + 2 * in_flight_byte_limit, and the other clients
// and the publishing threads never wait for it.
//
//   FoxgloveServer server(options);
//   server.SetClientMessageHandler([](ClientId c, const ClientChannel& ch, const std::string& p) {
//     return std::string();  // or an error message, sent to that client as a status
//   });
//   server.Start();
//   ChannelId grid = server.AddChannel({"/grid", "protobuf", "foxglove.Grid", schema_b64,
//   "protobuf"}); server.Publish(grid, stamp_ns, serialized);  // any thread
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace terrain {
namespace foxglove_bridge {

inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";

using ClientId = uint64_t;
using ChannelId = uint32_t;

struct ServerOptions {
  std::string address = "127.0.0.1";       // bind address
  uint16_t port = 8765;                    // 0 = ephemeral (see FoxgloveServer::port())
  size_t queue_byte_limit = 8u << 20;      // stream messages queued per client [bytes]
  size_t in_flight_byte_limit = 1u << 20;  // handed to the socket, not yet sent [bytes]
  size_t reliable_byte_limit = 64u << 20;  // never-dropped messages queued per client [bytes]
  size_t max_incoming_message_bytes = 1u
                                      << 20;  // larger client messages close the connection [bytes]
  // Clients connected at once; one more gets an error status and is closed with code 1013
  // (try again later) and a reason naming the limit. Each client may hold up to about
  // queue_byte_limit + reliable_byte_limit + 2 * in_flight_byte_limit, so this bounds memory.
  size_t max_clients = 32;
  std::string name = "terrain-foxglove-bridge";                         // serverInfo name
  std::vector<std::string> supported_encodings = {"json", "protobuf"};  // client publishing
  // Plain HTTP on the same port (requests without a WebSocket upgrade): GET / serves
  // http_root/index.html, GET /NAME the file NAME of http_root (letters, digits, '.', '_', '-';
  // no subdirectories); anything else is 404 (405 for methods other than GET / HEAD). Empty: no
  // page, every request gets a short text naming the WebSocket endpoint.
  std::string http_root;
};

// A server channel as advertised.
struct ChannelSpec {
  std::string topic;
  std::string encoding;         // "protobuf", "json", "cdr"
  std::string schema_name;      // "foxglove.Grid", "terrain::msg::grid::GridTile"
  std::string schema;           // protobuf: base64 FileDescriptorSet; omgidl: IDL text
  std::string schema_encoding;  // "protobuf", "jsonschema", "omgidl"; empty: not sent
  bool droppable = true;        // stream (drop-oldest); false: never dropped (plans)
};

// A channel a client advertised (clientAdvertise).
struct ClientChannel {
  uint32_t id = 0;
  std::string topic;
  std::string encoding;
  std::string schema_name;
  std::string schema;
  std::string schema_encoding;
};

enum class StatusLevel { kInfo = 0, kWarning = 1, kError = 2 };

struct ServerStats {
  uint64_t clients = 0;               // connected now
  uint64_t clients_total = 0;         // connections accepted since start
  uint64_t messages_sent = 0;         // handed to a socket (data, status, advertisements)
  uint64_t bytes_sent = 0;            // [bytes] of those
  uint64_t messages_dropped = 0;      // stream messages dropped from full queues
  uint64_t client_errors = 0;         // error statuses sent for bad client input
  uint64_t clients_disconnected = 0;  // stuck clients closed (reliable_byte_limit)
  uint64_t client_messages = 0;       // Client Message Data accepted
  uint64_t clients_refused = 0;       // connections closed at once: max_clients reached
  uint64_t catch_up_messages = 0;     // catch-up messages fed from CatchUpSources
};

class FoxgloveServer {
 public:
  // Called on the server's I/O thread for every Client Message Data on an advertised client
  // channel. A non-empty return value is sent to that client as an error status. Keep it
  // short: the I/O thread serves every client.
  using ClientMessageHandler = std::function<std::string(
      ClientId client, const ClientChannel& channel, const std::string& payload)>;

  // Throws std::invalid_argument for empty address / name or zero limits (max_clients too).
  explicit FoxgloveServer(ServerOptions options);
  ~FoxgloveServer();  // Stop()
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  // Called on the I/O thread after a client subscribed to `channel` (e.g. to send it the
  // current state with SendTo).
  using SubscribeHandler = std::function<void(ClientId client, ChannelId channel)>;

  void SetClientMessageHandler(ClientMessageHandler handler);  // before Start()
  void SetSubscribeHandler(SubscribeHandler handler);          // before Start()
  // Listens on address:port and starts the I/O thread. Throws std::runtime_error naming the
  // address and port when it cannot listen.
  void Start();
  // Closes every connection and stops the I/O thread (idempotent).
  void Stop();
  uint16_t port() const;  // the bound port (after Start)

  // Channels: advertised to every connected client and to every client that connects later.
  // Thread-safe. Throws std::invalid_argument for an empty topic / encoding / schema name.
  ChannelId AddChannel(const ChannelSpec& spec);
  void RemoveChannel(ChannelId channel);  // unadvertise; subscriptions to it end
  // Queues a Message Data to every client subscribed to `channel`. Thread-safe, never blocks on
  // a client. Unknown channels are ignored.
  void Publish(ChannelId channel, uint64_t receive_timestamp_ns, const std::string& payload);
  // A Message Data on `channel` to one subscribed client only; never dropped (catch-up of map
  // state for a new subscriber). False when the client is gone or not subscribed.
  bool SendTo(ClientId client, ChannelId channel, uint64_t receive_timestamp_ns,
              const std::string& payload);
  // The next message of a paced catch-up: fills `receive_ns` and `payload` and returns true, or
  // returns false when there is nothing more. Called on the I/O thread only.
  using CatchUpSource = std::function<bool(uint64_t* receive_ns, std::string* payload)>;
  // A catch-up (e.g. every tile of the map) for one subscribed client, fed into its queue as the
  // queue drains: `next` is called while the client's queued stream and catch-up bytes are below
  // queue_byte_limit (so at most one message above it). Catch-up messages are never dropped and
  // do not count against reliable_byte_limit, so a map of any size reaches a slow client without
  // disconnecting it, and a client that never reads holds at most about queue_byte_limit of it.
  // Several catch-ups of a client run one after the other; one ends when its source returns
  // false or the client unsubscribes from `channel`. False when the client is gone or not
  // subscribed.
  bool StartCatchUp(ClientId client, ChannelId channel, CatchUpSource next);
  // A status message to one client (never dropped). Unknown clients are ignored.
  void SendStatus(ClientId client, StatusLevel level, const std::string& message);

  size_t SubscriberCount(ChannelId channel) const;
  ServerStats stats() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace foxglove_bridge
}  // namespace terrain
