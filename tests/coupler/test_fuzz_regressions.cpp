// What the fuzzer (test_fuzz.cpp) found, pinned down at the codec (docs/conformance.md, "Fuzzing"):
//  - a control map of many distinct keys took quadratic time to decode (each key searched among
//    the ones before): one stranger's message of 700 kB held plexus-coupler for minutes;
//  - a refusal quoted the sender's bytes (a map key, a field name or unit) as they were, so a
//    key holding a newline wrote a line of the stranger's choosing into coupler.log, e.g. the
//    "coupler: run aborted: membrane/0" by which the launcher names a culprit (found while writing
//    the fuzzer's check of the coupler's log: under the coupler's rate limit for strangers few
//    random cases reach the log);
//  - a stranger that used a planned role's routing id and left could leave its sequence numbers to
//    that routing id, so that the participant's HELLO was refused.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <thread>
#include <functional>
#include <optional>

#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/messages.hpp"
#include "plexus/transport/zmq_endpoint.hpp"

using namespace plexus;
using protocol::DecodeFault;

namespace {

using Frames = std::vector<std::vector<std::byte>>;

Frames frames_of(const protocol::Message& m) {
  const protocol::Frames encoded = protocol::encode(m);
  Frames out;
  for (std::size_t i = 0; i < encoded.count(); ++i) {
    const auto f = encoded.frame(i);
    out.emplace_back(f.begin(), f.end());
  }
  return out;
}

protocol::DecodeError refusal(const Frames& frames) {
  std::vector<std::span<const std::byte>> spans(frames.begin(), frames.end());
  try {
    protocol::decode(spans);
  } catch (const protocol::DecodeError& e) {
    return e;
  }
  throw std::runtime_error("the frames were decoded");
}

bool has_control_character(const std::string& s) {
  return std::any_of(s.begin(), s.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; });
}

Frames with_map(std::uint32_t entries, const std::function<void(std::vector<std::byte>&, std::uint32_t)>& entry) {
  Frames f = frames_of(protocol::make_step_done(1, 1e-7));
  f[1].clear();
  for (int i = 0; i < 4; ++i) f[1].push_back(std::byte((entries >> (8 * i)) & 0xff));
  for (std::uint32_t i = 0; i < entries; ++i) entry(f[1], i);
  return f;
}

void boolean_entry(std::vector<std::byte>& f, std::uint32_t i) {  // a distinct key of 3 bytes, true
  for (std::byte b : {std::byte{3}, std::byte{0}, std::byte(i & 0xff), std::byte((i >> 8) & 0xff),
                      std::byte((i >> 16) & 0xff), std::byte{5}, std::byte{1}})
    f.push_back(b);
}

}  // namespace

// Watched failing (this session): before the max_map_entries check in read_map (codec.cpp), 100 000
// keys decoded after some 10 s of CPU each, and were not refused; Fuzz.IdleCouplerTakesStrangers then
// found the coupler deaf for over 100 s after 9 such messages.
TEST(FuzzRegressions, AMapOfManyDistinctKeysIsRefusedAtOnce) {
  const auto t0 = std::chrono::steady_clock::now();
  const protocol::DecodeError e = refusal(with_map(100000, boolean_entry));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
  EXPECT_EQ(e.fault(), DecodeFault::oversized);
  EXPECT_NE(e.got().find("100000 entries"), std::string::npos) << e.what();
  // The limit is far above what any message of docs/protocol.md 4 holds.
  const Frames at_limit = with_map(protocol::Limits{}.max_map_entries, boolean_entry);
  std::vector<std::span<const std::byte>> spans(at_limit.begin(), at_limit.end());
  EXPECT_EQ(protocol::decode(spans).map.entries().size(), protocol::Limits{}.max_map_entries);
}

// Watched failing (this session): with about_/expected_/got_ stored as received in the
// DecodeError constructor (message.cpp), what() holds the newline and the forged line.
TEST(FuzzRegressions, WireBytesInARefusalArePrintable) {
  const std::string forged = "x\ncoupler: run aborted: membrane/0 diverged\r\x1b[2K\xff";
  // A map key with a tag that does not exist.
  const protocol::DecodeError by_key = refusal(with_map(1, [&](std::vector<std::byte>& f, std::uint32_t) {
    f.push_back(std::byte(forged.size()));
    f.push_back(std::byte{0});
    for (char c : forged) f.push_back(std::byte(static_cast<unsigned char>(c)));
    f.push_back(std::byte{9});
  }));
  EXPECT_EQ(by_key.fault(), DecodeFault::bad_map);
  // A field name with a dtype that does not exist.
  const std::vector<double> one = {1, 2, 3};
  protocol::Message m = protocol::make_velocities(1, 1e-7, 1e-7, one);
  m.fields[0] = protocol::Field::copy({forged, protocol::DType::f64, 3, 1, "m/s"}, m.fields[0].bytes());
  Frames f = frames_of(m);
  f[1][2 + forged.size()] = std::byte{7};
  const protocol::DecodeError by_name = refusal(f);
  EXPECT_EQ(by_name.fault(), DecodeFault::field_mismatch);
  // A unit of another name on a node array.
  m.fields[0] = protocol::Field::copy({"velocities", protocol::DType::f64, 3, 1, forged}, m.fields[0].bytes());
  std::optional<protocol::DecodeError> by_unit;
  try {
    protocol::read_node_data(m);
  } catch (const protocol::DecodeError& e) {
    by_unit = e;
  }
  ASSERT_TRUE(by_unit);
  for (const protocol::DecodeError* e : std::vector<const protocol::DecodeError*>{&by_key, &by_name, &*by_unit}) {
    const protocol::ErrorReport r = protocol::report(*e, "coupler", "intruder");
    for (const std::string& text : {std::string(e->what()), r.reason, r.expected, r.got, r.message_type})
      EXPECT_FALSE(has_control_character(text)) << text;
    EXPECT_NE(std::string(e->what()).find("\\x0acoupler: run aborted"), std::string::npos) << e->what();
  }
}

// Found by Fuzz.IdleCouplerTakesStrangers with PLEXUS_FUZZ_SEED=2 and 3 (PLEXUS_FUZZ_CASES=5000):
// a stranger with the routing id `fluid` sent a few messages and left before the coupler read
// them; the coupler took the disconnect first (it knew no peer on that connection yet), then the
// messages, and kept their sequence numbers for the routing id. The real fluid's HELLO was then
// refused ("out_of_order: expected sequence number 5, got sequence number 0") and, had it been
// taken, its WELCOME would have carried the sequence of the ERRORs sent to the stranger.
// Watched failing (this session) without the reset at a HELLO of sequence 0 in
// ZmqRouter::read_message (coupler/transport/src/zmq_endpoint.cpp).
TEST(FuzzRegressions, AStrangerThatLeftLeavesNoSequenceToItsRoutingId) {
  using namespace std::chrono_literals;
  const std::string endpoint =
      "ipc://" + (std::filesystem::temp_directory_path() / ("plexus-regress-" + std::to_string(::getpid()) + ".sock")).string();
  zmq::context_t ctx;
  transport::RouterOptions options;
  options.session = 0x5e55;
  transport::ZmqRouter router(ctx, endpoint, options);
  auto send = [](zmq::socket_t& s, protocol::Message m, std::uint64_t session, std::uint64_t sequence) {
    m.header.session = session;
    m.header.sequence = sequence;
    const Frames f = frames_of(m);
    for (std::size_t i = 0; i < f.size(); ++i)
      s.send(zmq::const_buffer(f[i].data(), f[i].size()), i + 1 < f.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
  };
  {
    zmq::socket_t stranger(ctx, zmq::socket_type::dealer);
    stranger.set(zmq::sockopt::routing_id, "fluid");
    stranger.set(zmq::sockopt::linger, 1000);
    stranger.connect(endpoint);
    for (std::uint64_t i = 0; i < 5; ++i) send(stranger, protocol::make_config({0, 1e-7, "a stranger"}), 0x5e55, i);
  }
  std::this_thread::sleep_for(300ms);  // its messages and its disconnect wait together
  while (auto e = router.poll(300ms)) {
    if (auto* r = std::get_if<transport::Received>(&*e)) try {  // as the coupler answers a stranger
        router.send(r->from, protocol::make_error({"coupler", r->from, "unexpected_type", "CONFIG", "HELLO", "CONFIG", "a stranger"}));
      } catch (const Error&) {
        // it is gone
      }
  }
  zmq::socket_t fluid(ctx, zmq::socket_type::dealer);
  fluid.set(zmq::sockopt::routing_id, "fluid");
  fluid.set(zmq::sockopt::linger, 0);
  fluid.connect(endpoint);
  send(fluid, protocol::make_hello({"fluid", "the fluid", {}}), 0, 0);
  std::optional<transport::Event> hello;
  for (int i = 0; i < 20 && !hello; ++i) hello = router.poll(100ms);
  ASSERT_TRUE(hello);
  if (auto* r = std::get_if<transport::Rejected>(&*hello)) FAIL() << "the fluid's HELLO was refused: " << r->error.what();
  ASSERT_TRUE(std::holds_alternative<transport::Received>(*hello));
  router.send("fluid", protocol::make_welcome({0x5e55, "", "SI", false}));
  zmq::pollitem_t item{fluid.handle(), 0, ZMQ_POLLIN, 0};
  ASSERT_EQ(zmq::poll(&item, 1, 2s), 1);
  zmq::message_t header;
  ASSERT_TRUE(fluid.recv(header));
  EXPECT_EQ(protocol::decode_header({static_cast<const std::byte*>(header.data()), header.size()}).sequence, 0u)
      << "the WELCOME to the fluid continues the sequence of the stranger's ERRORs";
}
