// Shared by the transports: frames received from a peer become one Event.
#pragma once
#include <optional>
#include <span>
#include <string>

#include "plexus/transport/endpoint.hpp"

namespace plexus::transport::detail {

// `keep` owns the frames' memory: aligned arrays are used in place (protocol::decode).
inline Event to_event(std::string from, std::span<const std::span<const std::byte>> frames,
                      protocol::Channel& channel, const protocol::Limits& limits,
                      std::optional<std::uint64_t>& last_step, std::shared_ptr<const void> keep = {}) {
  try {
    protocol::Message message = protocol::decode(frames, limits, std::move(keep));
    try {
      channel.check(message.header);
    } catch (const protocol::DecodeError& e) {
      // An ABORT ends the run whatever its sequence number (docs/protocol.md 5): a receiver that
      // refused a frame before it could read its number still expects that number. The channel
      // has moved on after the ABORT's number; its session was checked.
      if (e.fault() != protocol::DecodeFault::out_of_order || message.type() != protocol::MessageType::abort) throw;
    }
    last_step = message.header.step;
    return Received{std::move(from), std::move(message), 0, {}};
  } catch (const protocol::DecodeError& error) {
    return Rejected{std::move(from), error, 0, {}};
  }
}

}  // namespace plexus::transport::detail
