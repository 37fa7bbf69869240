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
#include <variant>

#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/message.hpp"

namespace plexus::transport {

inline const std::string coupler_role = "coupler";

// A decoded message that passed the session and sequence checks.
struct Received {
  std::string from;
  protocol::Message message;
};

// The connection to a peer is gone (closed, crashed, frozen past the heartbeat timeout,
// or refused by authentication).
struct PeerLost {
  std::string peer;
  std::optional<std::uint64_t> last_step;  // step of the last message received from it
  std::string cause;                       // "disconnected", "authentication refused (CURVE key not allowed)"
  // "peer lost: membrane/0 (last seen at step 12): disconnected"
  std::string describe() const;
};

// A message that was refused; answer it with protocol::make_error(error, role(), from).
struct Rejected {
  std::string from;
  protocol::DecodeError error;
};

using Event = std::variant<Received, PeerLost, Rejected>;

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
