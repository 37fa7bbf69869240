// Encoding a Message into frames and decoding frames into a Message (docs/protocol.md §3),
// and the per-peer session and sequence check (§5).
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "plexus/protocol/message.hpp"

namespace plexus::protocol {

inline constexpr std::size_t header_bytes = 56;
inline constexpr std::uint8_t magic[4] = {'P', 'L', 'X', 'S'};

// Refusal limits for received frames (a configured size limit, docs/protocol.md §3.5).
struct Limits {
  std::size_t max_frame_bytes = std::size_t{1} << 30;  // any single frame, 1 GiB
  std::uint32_t max_fields = 64;
  // Entries of a control map. Every message of docs/protocol.md 4 has fewer than 10; the limit
  // bounds the work and the memory of decoding one (a frame of 1 MiB holds 150 000 entries).
  std::uint32_t max_map_entries = 256;
};

// Frames of one encoded message. header and meta are owned; arrays view the payloads of
// the message's fields (not copied): they stay valid as long as the Message and the
// memory its borrowed fields point to.
struct Frames {
  std::vector<std::byte> header;               // frame 0
  std::vector<std::byte> meta;                 // frame 1: descriptors, then the map
  std::vector<std::span<const std::byte>> arrays;  // frames 2..
  std::size_t count() const { return 2 + arrays.size(); }
  std::span<const std::byte> frame(std::size_t i) const;
};

Frames encode(const Message& message);

// Decodes frames as received (any alignment); field payloads are copied into aligned
// storage. Checks magic, version, type, sizes and descriptors; throws DecodeError.
// Session and sequence are checked by Channel. With `keep` (an owner of the frames' memory, e.g.
// the transport's received messages), payloads that are 8-byte aligned are used in place and
// share `keep` instead of being copied (Field::adopt).
Message decode(std::span<const std::span<const std::byte>> frames, const Limits& limits = {},
               std::shared_ptr<const void> keep = {});

// Reads only frame 0 (e.g. to name the type of a message whose body is refused).
Header decode_header(std::span<const std::byte> frame0);

// The state of the conversation with one peer: stamps outgoing headers with the session
// and the next sequence number, and checks incoming ones.
//  - A coupler-side channel knows the session from the start; an incoming HELLO must carry
//    session 0, everything else the session.
//  - A participant-side channel starts with session 0 (unknown), accepts any session until
//    the WELCOME, and adopts the WELCOME's session.
//  - Incoming sequence numbers must be 0, 1, 2, ...; after an out_of_order refusal the
//    channel resumes after the received number, so one lost message is reported once.
class Channel {
 public:
  explicit Channel(std::uint64_t session = 0) : session_(session) {}
  std::uint64_t session() const { return session_; }
  void stamp(Header& header);
  void check(const Header& header);  // throws DecodeError(wrong_session | out_of_order)

 private:
  std::uint64_t session_;
  std::uint64_t next_out_ = 0;
  std::uint64_t next_in_ = 0;
};

}  // namespace plexus::protocol
