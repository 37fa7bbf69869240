// One interface for moving plexus messages between the coupler and its participants:
// ZeroMQ (zmq_endpoint.hpp) in the programs, an in-process fake (fake.hpp) in unit tests.
//
// Topology: a star. The coupler's endpoint has the role "coupler"; each participant's
// endpoint has its role ("fluid", "membrane/0") and can only talk to "coupler".
//
// Ownership of arrays (zero copy): send() hands the payload of every field to the
// transport without copying it.
//  - An owned field (every received field, Field::copy) is kept alive by the transport
//    until it has been sent; nothing to do.
//  - A borrowed field (Field::borrow, make_positions_forces, ...) points into the caller's
//    memory, which must stay alive and unchanged until the transport releases it:
//    call wait_released() before overwriting or freeing that memory. A reply to the
//    message cannot arrive before it was sent, so in the step loop the wait returns at once.
#pragma once
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/message.hpp"

namespace plexus::transport {

inline const std::string coupler_role = "coupler";

// Which connection an event came over, where the transport knows it (the coupler's ZeroMQ
// router: the source socket of the message, ZMQ_SRCFD, plus 1); 0 where it does not (inproc://,
// a participant's single connection). A routing id names a role only on the connection it was
// welcomed on (docs/protocol.md 4.1.1): the coupler compares both.
using Connection = std::uint64_t;

// A decoded message that passed the session and sequence checks.
struct Received {
  std::string from;
  protocol::Message message;
  Connection connection = 0;
  std::string address;  // the peer's address where the transport knows it ("127.0.0.1"), else ""
};

// The connection to a peer is gone (closed, crashed, frozen past the heartbeat timeout,
// or refused by authentication).
struct PeerLost {
  std::string peer;
  std::optional<std::uint64_t> last_step;  // step of the last message received from it
  std::string cause;                       // "disconnected", "authentication refused (CURVE key not allowed)"
  Connection connection = 0;
  std::string address;
  // "peer lost: membrane/0 (last seen at step 12): disconnected"
  std::string describe() const;
};

// A message that was refused; answer it with protocol::make_error(error, role(), from).
struct Rejected {
  std::string from;
  protocol::DecodeError error;
  Connection connection = 0;
  std::string address;
};

using Event = std::variant<Received, PeerLost, Rejected>;

// A routing id as a log line can show it: printable ASCII as it is, every other byte as \xHH
// (a ROUTER gives a peer without ZMQ_ROUTING_ID a binary id that starts with 0), at most
// `max_bytes` bytes of the id followed by "..." (ids are up to 255 bytes).
std::string printable_id(std::string_view routing_id, std::size_t max_bytes = 64);

// Who sent something, for a log line: "'membrane/0'" or "'\x00k\x8bEg' (127.0.0.1)".
std::string describe_peer(std::string_view routing_id, std::string_view address);

class Endpoint {
 public:
  virtual ~Endpoint() = default;
  virtual const std::string& role() const = 0;
  // Stamps session and sequence (a copy of the header; `message` is unchanged) and queues
  // the message for `to`. Never blocks; throws plexus::Error if `to` is not connected.
  virtual void send(const std::string& to, const protocol::Message& message) = 0;
  // Waits at most `timeout` for one event; nullopt when none came. Never blocks longer.
  virtual std::optional<Event> poll(std::chrono::milliseconds timeout) = 0;
  // Waits at most `timeout` until every borrowed array sent so far is released; false if not.
  virtual bool wait_released(std::chrono::milliseconds timeout) = 0;
};

}  // namespace plexus::transport
