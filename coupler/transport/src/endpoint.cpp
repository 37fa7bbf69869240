#include "plexus/transport/endpoint.hpp"

namespace plexus::transport {

std::string PeerLost::describe() const {
  std::string s = "peer lost: " + printable_id(peer);
  s += last_step ? " (last seen at step " + std::to_string(*last_step) + ")" : " (never heard from)";
  if (!cause.empty()) s += ": " + cause;
  return s;
}

std::string printable_id(std::string_view routing_id, std::size_t max_bytes) {
  static const char* hex = "0123456789abcdef";
  std::string s;
  for (std::size_t i = 0; i < routing_id.size() && i < max_bytes; ++i) {
    const auto c = static_cast<unsigned char>(routing_id[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      s += static_cast<char>(c);
    } else {
      s += "\\x";
      s += hex[c >> 4];
      s += hex[c & 0xf];
    }
  }
  if (routing_id.size() > max_bytes) s += "...";
  return s;
}

std::string describe_peer(std::string_view routing_id, std::string_view address) {
  std::string s = "'" + printable_id(routing_id) + "'";
  if (!address.empty()) s += " (" + printable_id(address) + ")";
  return s;
}

}  // namespace plexus::transport
