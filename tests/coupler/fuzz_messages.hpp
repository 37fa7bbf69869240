// The message fuzzer of the test suite (docs/conformance.md, "Fuzzing"): malformed and forged
// messages made by mutating valid ones (the golden examples of docs/protocol.md and messages of
// the run under test), from a fixed seed, so that a failing case is found again by its seed and
// index. It makes frames only; test_fuzz.cpp sends them to plexus-coupler, plexus-fluid and
// plexus-membrane and judges the answers.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/message.hpp"

namespace plexus::fuzz {

// Frames as they go on the wire after the routing id (frame 0 the header).
using Frames = std::vector<std::vector<std::byte>>;
Frames frames_of(const protocol::Message& message);

// How a case was made from its base message.
enum class Family {
  bit_flip,          // 1-8 random bits of one frame flipped
  truncation,        // trailing frames dropped, or a frame cut at a field boundary or a random byte
  frame_count,       // frames added, duplicated or removed without telling the header
  huge_length,       // field count, tuple count, components, name, text or map lengths near 2^32 / 2^64
  dtype_unit,        // a descriptor's dtype or unit changed (unknown code, i64 for f64, "mm" for "m")
  unknown_type,      // type codes 0, 15..0xffff
  session_sequence,  // another session (0, random, the next one) or sequence (skipped, repeated, 2^64-1)
  bad_number,        // NaN, +-inf, 1e300, -1, 5e-324, -0 in the header's t, dt and step or in the arrays
  random_map,        // frame 1's control map replaced by random entries: known keys with other types,
                     // unknown tags, booleans other than 0/1, trailing bytes
  foreign_bytes,     // random bytes that are no plexus message (or start with "PLXS" and are not)
  version,           // protocol major 0, 2 or 0xffff; minor 0..0xffff
  map_flood,         // a control map of thousands of distinct keys, or one huge text value
};
inline constexpr int family_count = 12;
std::string_view name(Family family);

struct Case {
  Family family;
  std::string base;  // the type of the message it was made from ("STEP", "HELLO", ...)
  std::string what;  // the mutation, for a failure message ("frame 1 cut at 17 bytes")
  Frames frames;
};

// The seed and the number of cases: PLEXUS_FUZZ_SEED and PLEXUS_FUZZ_CASES when set (a case
// count scales each test's share), else the defaults.
struct Settings {
  std::uint64_t seed;
  double scale = 1.0;  // PLEXUS_FUZZ_CASES / the suite's default total
};
Settings settings_from_environment(std::uint64_t default_seed);
inline constexpr std::size_t default_total_cases = 1128;  // over the fuzz tests of test_fuzz.cpp
std::size_t scaled(std::size_t cases, const Settings& s);  // at least 1

class Generator {
 public:
  explicit Generator(std::uint64_t seed) : rng_(seed) {}
  // A mutation of one of `bases` by a family chosen at random (every family in turn, so that a
  // run of k * family_count cases has k of each).
  Case next(const std::vector<protocol::Message>& bases);
  Case mutate(const protocol::Message& base, Family family);
  // Every truncation of `base` at a frame boundary and at each header field boundary.
  std::vector<Case> boundary_truncations(const protocol::Message& base);
  // A routing id for a stranger: printable, binary (any byte but a leading 0), or a role name.
  std::string routing_id();
  std::uint64_t below(std::uint64_t n) { return n == 0 ? 0 : std::uniform_int_distribution<std::uint64_t>(0, n - 1)(rng_); }
  std::mt19937_64& rng() { return rng_; }
  // Entries of a map_flood case (7 bytes each on the wire); keep it under the receiver's max_frame.
  std::uint64_t flood_entries = 20000;

 private:
  std::mt19937_64 rng_;
  std::uint64_t turn_ = 0;
};

// The valid messages of the golden files (one of each type), stamped with this session.
std::vector<protocol::Message> golden_bases(std::uint64_t session);

// What the receiver's codec and channel make of frames: nullopt when they would be taken, else
// the refusal. One mirror per receiving channel; feed it every message sent to that receiver in
// order, and stamp the next well-formed message with next_sequence().
class ChannelMirror {
 public:
  explicit ChannelMirror(std::uint64_t session = 0, protocol::Limits limits = {}) : channel_(session), limits_(limits) {}
  std::optional<protocol::DecodeError> take(const Frames& frames);
  std::uint64_t next_sequence() const { return next_; }
  std::uint64_t session() const { return channel_.session(); }  // adopted from the first WELCOME

 private:
  protocol::Channel channel_;
  protocol::Limits limits_;
  std::uint64_t next_ = 0;
};

// The frames of `m` stamped with `session` and `sequence`.
Frames stamped(protocol::Message m, std::uint64_t session, std::uint64_t sequence);

}  // namespace plexus::fuzz
