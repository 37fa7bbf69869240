// An in-process transport with the same interface and checks as ZeroMQ, for unit tests of
// the step loop: messages are encoded, copied and decoded with the real codec, and the
// session/sequence rules apply. Thread-safe: endpoints may be polled from different threads.
#pragma once
#include <memory>
#include <optional>
#include <string>

#include "plexus/transport/endpoint.hpp"

namespace plexus::transport {

class FakeNetwork {
 public:
  explicit FakeNetwork(std::uint64_t session, protocol::Limits limits = {});
  // The endpoint for `role` ("coupler" is the hub). Destroying a participant's endpoint
  // delivers PeerLost to the coupler; destroying the coupler's delivers it to everyone.
  std::unique_ptr<Endpoint> endpoint(const std::string& role);
  // Delivers raw frames to `to` as if `from` had sent them (malformed-input tests), over
  // `connection`; by default the connection of the endpoint `from` if it exists, else a new one
  // (a stranger that took that routing id).
  void inject(const std::string& from, const std::string& to, std::vector<std::vector<std::byte>> frames,
              std::optional<Connection> connection = std::nullopt);
  // Delivers PeerLost of `from` over `connection` to `to` (a stranger that disconnects).
  void inject_lost(const std::string& from, const std::string& to, Connection connection);
  // A connection number no endpoint has: the connection of a stranger.
  Connection new_connection();

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace plexus::transport
