// The wire format of docs/protocol.md: round trips, golden bytes, and every refusal.
#include <gtest/gtest.h>

#include <cstring>

#include <bit>
#include <fstream>
#include <iterator>

#include "golden_examples.hpp"
#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/messages.hpp"

using namespace plexus::protocol;

namespace {

using Bytes = std::vector<std::byte>;

std::vector<Bytes> owned_frames(const Message& m) {
  const Frames f = encode(m);
  std::vector<Bytes> out;
  for (std::size_t i = 0; i < f.count(); ++i) out.emplace_back(f.frame(i).begin(), f.frame(i).end());
  return out;
}

Message decode_owned(const std::vector<Bytes>& frames, const Limits& limits = {}) {
  std::vector<std::span<const std::byte>> spans(frames.begin(), frames.end());
  return decode(spans, limits);
}

DecodeFault fault_of(const std::vector<Bytes>& frames, const Limits& limits = {}) {
  try {
    decode_owned(frames, limits);
  } catch (const DecodeError& e) {
    return e.fault();
  }
  ADD_FAILURE() << "frames were accepted";
  return DecodeFault::missing_key;
}

void put_u16(Bytes& b, std::size_t at, std::uint16_t v) {
  b[at] = std::byte(v & 0xff);
  b[at + 1] = std::byte(v >> 8);
}
void put_u64(Bytes& b, std::size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + i] = std::byte(static_cast<std::uint8_t>(v >> (8 * i)));
}

Message sample() {
  static const std::array<double, 6> x = {1e-6, 2e-6, 3e-6, -4e-6, 5e-6, 6e-6};
  static const std::array<double, 6> f = {1e-12, 0, -1e-12, 2e-12, 0, 0};
  return make_positions_forces(7, 7e-7, 1e-7, x, f, "membrane/0");
}

}  // namespace

// Every type survives encode -> decode with all header fields, descriptors, arrays, keys.
TEST(Codec, RoundTripOfEveryMessageType) {
  const auto examples = golden::examples();
  ASSERT_EQ(examples.size(), std::size_t{max_message_type});
  for (const auto& [file, m] : examples) {
    const Message d = decode_owned(owned_frames(m));
    EXPECT_EQ(d.header.type, m.header.type) << file;
    EXPECT_EQ(d.header.session, m.header.session) << file;
    EXPECT_EQ(d.header.sequence, m.header.sequence) << file;
    EXPECT_EQ(d.header.step, m.header.step) << file;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(d.header.time), std::bit_cast<std::uint64_t>(m.header.time)) << file;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(d.header.dt), std::bit_cast<std::uint64_t>(m.header.dt)) << file;
    EXPECT_EQ(d.map, m.map) << file;
    ASSERT_EQ(d.fields.size(), m.fields.size()) << file;
    for (std::size_t i = 0; i < d.fields.size(); ++i) {
      EXPECT_EQ(d.fields[i].name(), m.fields[i].name());
      EXPECT_EQ(d.fields[i].descriptor().unit, m.fields[i].descriptor().unit);
      EXPECT_EQ(d.fields[i].descriptor().count, m.fields[i].descriptor().count);
      EXPECT_TRUE(std::equal(d.fields[i].bytes().begin(), d.fields[i].bytes().end(), m.fields[i].bytes().begin(),
                             m.fields[i].bytes().end()));
    }
  }
}

TEST(Codec, TypedReadersReturnWhatWasWritten) {
  const auto h = read_hello(make_hello({"fluid", "plexus 0.1.0", {"checkpoint", "output"}}));
  EXPECT_EQ(h.role, "fluid");
  EXPECT_EQ(h.capabilities, (std::vector<std::string>{"checkpoint", "output"}));
  const auto w = read_welcome(decode_owned(owned_frames(make_welcome({42, "a = 1\n", "SI"}))));
  EXPECT_EQ(w.session, 42u);
  EXPECT_EQ(w.config, "a = 1\n");
  const NodeData n = read_node_data(decode_owned(owned_frames(sample())));
  ASSERT_EQ(n.positions.size(), 6u);
  EXPECT_EQ(n.positions[3], -4e-6);
  EXPECT_EQ(n.forces[2], -1e-12);
  EXPECT_EQ(n.origin, "membrane/0");
  const auto e = read_error(make_error(DecodeError(DecodeFault::unknown_type, "type 99", "a type 1-14", "99"),
                                       "coupler", "membrane/0"));
  EXPECT_EQ(e.fault, "unknown_type");
  EXPECT_EQ(e.peer, "membrane/0");
  EXPECT_NE(e.reason.find("coupler refused type 99 from membrane/0"), std::string::npos) << e.reason;
  EXPECT_EQ(read_files(make_output_done(3, {"a.h5", "b.csv"})), (std::vector<std::string>{"a.h5", "b.csv"}));
  EXPECT_EQ(read_abort(make_abort({"fluid", "NaN in the density"})).origin, "fluid");
}

TEST(Codec, Int64FieldsAndEmptyArraysRoundTrip) {
  const std::array<std::int64_t, 6> triangles = {0, 1, 2, 2, 1, -3};
  Message m = make_step(1, 0, 1e-7);
  m.fields.push_back(Field::borrow("triangles", "", 3, std::span<const std::int64_t>(triangles)));
  m.fields.push_back(Field::borrow("none", "m", 3, std::span<const double>()));
  const Message d = decode_owned(owned_frames(m));
  ASSERT_EQ(d.field("triangles").i64().size(), 6u);
  EXPECT_EQ(d.field("triangles").i64()[5], -3);
  EXPECT_EQ(d.field("none").descriptor().count, 0u);
  EXPECT_THROW(d.field("triangles").f64(), DecodeError);
}

// With an owner of the frames (the ZeroMQ transport's received messages), an aligned array is used
// in place, kept alive by that owner; a misaligned one is still copied.
TEST(Codec, AlignedArraysAreUsedInPlaceWithAnOwner) {
  auto frames = std::make_shared<std::vector<Bytes>>(owned_frames(sample()));
  auto& f = *frames;
  const std::span<const std::byte> in_place = f[2];  // operator new aligns to 16 bytes
  ASSERT_EQ(reinterpret_cast<std::uintptr_t>(in_place.data()) % alignof(double), 0u);
  Bytes shifted(f[3].size() + 1);
  std::copy(f[3].begin(), f[3].end(), shifted.begin() + 1);
  std::vector<std::span<const std::byte>> spans = {f[0], f[1], in_place, std::span(shifted).subspan(1)};
  const Message d = decode(spans, {}, frames);
  EXPECT_EQ(d.field("positions").bytes().data(), in_place.data());
  EXPECT_EQ(d.field("positions").owner(), frames);
  EXPECT_NE(d.field("forces").bytes().data(), std::span(shifted).subspan(1).data());
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(d.field("forces").f64().data()) % alignof(double), 0u);
  EXPECT_EQ(d.field("forces").f64()[2], -1e-12);
}

// Received arrays live in 8-byte aligned storage even when the frame is not aligned.
TEST(Codec, ReceivedArraysAreAlignedCopies) {
  auto frames = owned_frames(sample());
  Bytes shifted(frames[2].size() + 1);
  std::copy(frames[2].begin(), frames[2].end(), shifted.begin() + 1);
  std::vector<std::span<const std::byte>> spans = {frames[0], frames[1], std::span(shifted).subspan(1), frames[3]};
  const Message d = decode(spans);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(d.field("positions").f64().data()) % alignof(double), 0u);
  EXPECT_EQ(d.field("positions").f64()[1], 2e-6);
}

// The golden files are the specification's examples: byte-exact.
TEST(Golden, FilesMatchTheEncoderByteForByte) {
  for (const auto& [file, m] : golden::examples()) {
    const std::string path = std::string(PLEXUS_SOURCE_DIR) + "/tests/protocol/golden/" + file + ".bin";
    std::ifstream in(path, std::ios::binary);
    ASSERT_TRUE(in) << path << " missing: regenerate with plexus-golden tests/protocol/golden";
    const std::vector<char> raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const Bytes expected = golden::container(encode(m));
    ASSERT_EQ(raw.size(), expected.size()) << file;
    EXPECT_TRUE(std::equal(raw.begin(), raw.end(), expected.begin(),
                           [](char a, std::byte b) { return static_cast<std::byte>(a) == b; }))
        << file;
  }
}

// Frame 0 of the STEP example, written out by hand from docs/protocol.md §3.1.
TEST(Golden, StepHeaderMatchesTheSpecifiedLayout) {
  Message m = make_step(12, 1.2e-6, 1.0e-7);
  m.header.session = 0x0123456789abcdefULL;
  m.header.sequence = 3;
  const std::array<std::uint8_t, 56> spec = {
      'P', 'L', 'X', 'S', 1, 0, 3, 0, 4, 0, 0, 0, 0, 0, 0, 0,              // magic, 1.3, STEP, flags, 0 fields
      0xef, 0xcd, 0xab, 0x89, 0x67, 0x45, 0x23, 0x01,                      // session
      3, 0, 0, 0, 0, 0, 0, 0, 12, 0, 0, 0, 0, 0, 0, 0,                     // sequence, step
      0x76, 0x83, 0x0d, 0xf4, 0xf5, 0x21, 0xb4, 0x3e,                      // time 1.2e-6
      0x48, 0xaf, 0xbc, 0x9a, 0xf2, 0xd7, 0x7a, 0x3e};                     // dt 1e-7
  const Frames f = encode(m);
  ASSERT_EQ(f.header.size(), spec.size());
  for (std::size_t i = 0; i < spec.size(); ++i) EXPECT_EQ(std::to_integer<int>(f.header[i]), spec[i]) << "byte " << i;
  // Frame 1 of a message without fields or keys: the empty map, a u32 zero.
  EXPECT_EQ(f.meta, Bytes(4, std::byte{0}));
}

TEST(Malformed, BadMagicAndForeignBytes) {
  auto frames = owned_frames(sample());
  frames[0][0] = std::byte{'X'};
  EXPECT_EQ(fault_of(frames), DecodeFault::bad_magic);
  const std::string http = "GET / HTTP/1.1\r\nHost: coupler\r\n\r\n";
  EXPECT_EQ(fault_of({Bytes(reinterpret_cast<const std::byte*>(http.data()),
                            reinterpret_cast<const std::byte*>(http.data()) + http.size())}),
            DecodeFault::bad_magic);
}

TEST(Malformed, TruncatedHeaderAndDescriptor) {
  auto frames = owned_frames(sample());
  auto short_header = frames;
  short_header[0].resize(30);
  EXPECT_EQ(fault_of(short_header), DecodeFault::truncated);
  auto short_meta = frames;
  short_meta[1].resize(20);  // inside the first descriptor
  EXPECT_EQ(fault_of(short_meta), DecodeFault::truncated);
  auto missing_frame = frames;
  missing_frame.pop_back();
  EXPECT_EQ(fault_of(missing_frame), DecodeFault::frame_count);
  auto trailing = frames;
  trailing[1].push_back(std::byte{0});
  EXPECT_EQ(fault_of(trailing), DecodeFault::bad_map);
}

TEST(Malformed, ArrayLengthMismatch) {
  auto frames = owned_frames(sample());
  frames[3].resize(frames[3].size() - 8);  // forces: one value short
  try {
    decode_owned(frames);
    FAIL();
  } catch (const DecodeError& e) {
    EXPECT_EQ(e.fault(), DecodeFault::field_mismatch);
    EXPECT_NE(std::string(e.what()).find("'forces'"), std::string::npos) << e.what();
    EXPECT_EQ(e.expected(), "48 bytes (3 x 2 f64)");
    EXPECT_EQ(e.got(), "40 bytes in frame 3");
  }
}

TEST(Malformed, OversizedFrameAndFieldCount) {
  const auto frames = owned_frames(sample());
  Limits limits;
  limits.max_frame_bytes = 47;  // the 48-byte position frame is one byte over
  EXPECT_EQ(fault_of(frames, limits), DecodeFault::oversized);
  auto huge = frames;
  put_u64(huge[1], 2 + 9 + 1 + 4, std::uint64_t{1} << 61);  // count of "positions"
  EXPECT_EQ(fault_of(huge), DecodeFault::oversized);
  limits = {};
  limits.max_fields = 1;
  EXPECT_EQ(fault_of(frames, limits), DecodeFault::oversized);
}

TEST(Malformed, UnknownTypeNamesTheCode) {
  auto frames = owned_frames(sample());
  put_u16(frames[0], 8, 99);
  try {
    decode_owned(frames);
    FAIL();
  } catch (const DecodeError& e) {
    EXPECT_EQ(e.fault(), DecodeFault::unknown_type);
    EXPECT_EQ(e.got(), "unknown message type 99");
    const ErrorReport r = report(e, "coupler", "membrane/0");
    EXPECT_EQ(r.reason.find("coupler refused type 99 from membrane/0 (unknown_type)"), 0u) << r.reason;
  }
}

TEST(Malformed, MajorMismatchRefusedMinorAccepted) {
  auto frames = owned_frames(make_hello({"membrane/0", "x", {}}));
  auto newer_minor = frames;
  put_u16(newer_minor[0], 6, 7);
  EXPECT_EQ(decode_owned(newer_minor).header.minor, 7);
  auto newer_major = frames;
  put_u16(newer_major[0], 4, 2);
  put_u16(newer_major[0], 6, 0);
  try {
    decode_owned(newer_major);
    FAIL();
  } catch (const DecodeError& e) {
    EXPECT_EQ(e.fault(), DecodeFault::major_mismatch);
    EXPECT_EQ(e.got(), "protocol 2.0");  // both versions are named
    EXPECT_NE(e.expected().find("1." + std::to_string(version_minor)), std::string::npos) << e.expected();
  }
}

TEST(Channel, WrongSessionIsRefused) {
  Channel coupler(42);
  Header h;
  h.type = MessageType::hello;  // HELLO comes before the session exists: session 0
  coupler.check(h);
  h.type = MessageType::config;
  h.session = 41;
  h.sequence = 1;
  try {
    coupler.check(h);
    FAIL();
  } catch (const DecodeError& e) {
    EXPECT_EQ(e.fault(), DecodeFault::wrong_session);
    EXPECT_EQ(e.expected(), "session 42");
    EXPECT_EQ(e.got(), "session 41");
  }
}

TEST(Channel, ParticipantAdoptsTheWelcomeSession) {
  Channel coupler(42), participant;
  Header welcome;
  welcome.type = MessageType::welcome;
  coupler.stamp(welcome);
  participant.check(welcome);
  EXPECT_EQ(participant.session(), 42u);
  Header step;
  step.type = MessageType::step;
  step.session = 7;
  step.sequence = 1;
  EXPECT_THROW(participant.check(step), DecodeError);
}

TEST(Channel, OutOfOrderSequenceIsRefusedOnce) {
  Channel sender(5), receiver(5);
  Header a, b, c;
  a.type = b.type = c.type = MessageType::step_done;
  sender.stamp(a);
  sender.stamp(b);  // lost
  sender.stamp(c);
  receiver.check(a);
  try {
    receiver.check(c);
    FAIL();
  } catch (const DecodeError& e) {
    EXPECT_EQ(e.fault(), DecodeFault::out_of_order);
    EXPECT_EQ(e.expected(), "sequence number 1");
    EXPECT_EQ(e.got(), "sequence number 2");
  }
  Header d;
  d.type = MessageType::step_done;
  sender.stamp(d);
  EXPECT_NO_THROW(receiver.check(d));
}

TEST(Messages, WrongTypeAndMissingContentAreTypedErrors) {
  try {
    read_hello(make_step(0, 0, 0));
    FAIL();
  } catch (const DecodeError& e) {
    EXPECT_EQ(e.fault(), DecodeFault::unexpected_type);
    EXPECT_EQ(e.expected(), "HELLO");
    EXPECT_EQ(e.got(), "STEP");
  }
  Message hello = make_hello({"fluid", "x", {}});
  hello.map = {};
  try {
    read_hello(hello);
    FAIL();
  } catch (const DecodeError& e) {
    EXPECT_EQ(e.fault(), DecodeFault::missing_key);
  }
  Message velocities = make_velocities(1, 0, 0, {});
  velocities.fields.clear();
  try {
    read_node_data(velocities);
    FAIL();
  } catch (const DecodeError& e) {
    EXPECT_EQ(e.fault(), DecodeFault::missing_field);
  }
  const std::array<double, 6> x{};
  const std::array<double, 3> f{};
  EXPECT_THROW(make_positions_forces(0, 0, 0, x, f), plexus::Error);
  EXPECT_THROW(Field::borrow("x", "m", 3, std::span<const double>(x).first(4)), plexus::Error);
}
