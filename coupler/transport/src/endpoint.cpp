#include "plexus/transport/endpoint.hpp"

namespace plexus::transport {

std::string PeerLost::describe() const {
  std::string s = "peer lost: " + peer;
  s += last_step ? " (last seen at step " + std::to_string(*last_step) + ")" : " (never heard from)";
  if (!cause.empty()) s += ": " + cause;
  return s;
}

}  // namespace plexus::transport
