// Transports: the in-process fake, ZeroMQ over inproc:// and tcp://127.0.0.1, liveness, CURVE.
// Every wait is bounded by poll timeouts; nothing blocks.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "plexus/protocol/messages.hpp"
#include "plexus/transport/curve.hpp"
#include "plexus/transport/fake.hpp"
#include "plexus/transport/zmq_endpoint.hpp"

using namespace plexus;
using namespace plexus::transport;
using namespace std::chrono_literals;

namespace {

RouterOptions router(std::uint64_t session, std::optional<CurveServer> curve = std::nullopt) {
  RouterOptions o;
  o.session = session;
  o.curve = std::move(curve);
  return o;
}

DealerOptions dealer(std::optional<CurveClient> curve) {
  DealerOptions o;
  o.curve = std::move(curve);
  return o;
}

// Polls until an event arrives, at most `attempts` times `slice`.
std::optional<Event> next_event(Endpoint& e, int attempts = 100, std::chrono::milliseconds slice = 50ms) {
  for (int i = 0; i < attempts; ++i) {
    if (auto event = e.poll(slice)) return event;
  }
  return std::nullopt;
}

Received expect_received(std::optional<Event> event) {
  EXPECT_TRUE(event.has_value()) << "no event";
  if (!event) return {};
  if (auto* r = std::get_if<Rejected>(&*event)) ADD_FAILURE() << "rejected: " << r->error.what();
  if (auto* l = std::get_if<PeerLost>(&*event)) ADD_FAILURE() << l->describe();
  auto* received = std::get_if<Received>(&*event);
  return received ? std::move(*received) : Received{};
}

// HELLO -> WELCOME -> POSITIONS_FORCES -> VELOCITIES between `coupler` and `membrane`.
void exchange(Endpoint& coupler, Endpoint& membrane, std::uint64_t session) {
  membrane.send(coupler_role, protocol::make_hello({membrane.role(), "plexus test", {}}));
  const Received hello = expect_received(next_event(coupler));
  EXPECT_EQ(hello.from, membrane.role());
  EXPECT_EQ(protocol::read_hello(hello.message).role, membrane.role());

  coupler.send(hello.from, protocol::make_welcome({session, "[cells]\n", "SI"}));
  const Received welcome = expect_received(next_event(membrane));
  EXPECT_EQ(welcome.from, coupler_role);
  EXPECT_EQ(protocol::read_welcome(welcome.message).session, session);

  const std::vector<double> x = {1e-6, 2e-6, 3e-6}, f = {1e-12, 0.0, -1e-12};
  membrane.send(coupler_role, protocol::make_positions_forces(4, 4e-7, 1e-7, x, f));
  const Received data = expect_received(next_event(coupler));
  EXPECT_TRUE(membrane.wait_released(2000ms));  // x and f may be overwritten from here on
  EXPECT_EQ(data.message.header.session, session);
  EXPECT_EQ(data.message.header.sequence, 1u);
  EXPECT_EQ(data.message.header.step, 4u);
  const auto nodes = protocol::read_node_data(data.message);
  EXPECT_EQ(std::vector<double>(nodes.forces.begin(), nodes.forces.end()), f);

  // The coupler forwards an owned (received) array without copying; it stays valid.
  coupler.send(hello.from, protocol::make_velocities(4, 4e-7, 1e-7, nodes.positions, hello.from));
  const Received velocities = expect_received(next_event(membrane));
  const auto u = protocol::read_node_data(velocities.message);
  EXPECT_EQ(std::vector<double>(u.velocities.begin(), u.velocities.end()), x);
  EXPECT_EQ(u.origin, "membrane/0");
}

}  // namespace

TEST(Fake, ExchangeAndPeerLost) {
  FakeNetwork network(77);
  auto coupler = network.endpoint(coupler_role);
  auto membrane = network.endpoint("membrane/0");
  exchange(*coupler, *membrane, 77);
  EXPECT_THROW(membrane->send("fluid", protocol::make_bye("")), plexus::Error);
  EXPECT_THROW(coupler->send("fluid", protocol::make_bye("")), plexus::Error);
  membrane.reset();
  const auto event = next_event(*coupler);
  ASSERT_TRUE(event && std::holds_alternative<PeerLost>(*event));
  EXPECT_EQ(std::get<PeerLost>(*event).describe(), "peer lost: membrane/0 (last seen at step 4): disconnected");
}

TEST(Fake, MalformedFramesBecomeRejectedNotCrashes) {
  FakeNetwork network(77);
  auto coupler = network.endpoint(coupler_role);
  network.inject("membrane/0", coupler_role, {{std::byte{'G'}, std::byte{'E'}, std::byte{'T'}}});
  const auto event = next_event(*coupler);
  ASSERT_TRUE(event && std::holds_alternative<Rejected>(*event));
  const auto& rejected = std::get<Rejected>(*event);
  EXPECT_EQ(rejected.error.fault(), protocol::DecodeFault::bad_magic);
  const auto error = protocol::read_error(protocol::make_error(rejected.error, coupler->role(), rejected.from));
  EXPECT_EQ(error.peer, "membrane/0");
  EXPECT_EQ(error.fault, "bad_magic");
}

// A frame refused before its sequence number was read (here a truncated STEP) leaves the
// receiver expecting that number; the ABORT that follows still ends the run (docs/protocol.md 5).
// Watched failing with the out_of_order exception for ABORT in transport/src/receive.hpp removed.
TEST(Fake, AbortAfterARefusedFrameIsReceivedWhateverItsSequence) {
  FakeNetwork network(77);
  auto coupler = network.endpoint(coupler_role);
  auto membrane = network.endpoint("membrane/0");
  membrane->send(coupler_role, protocol::make_hello({"membrane/0", "x", {}}));
  expect_received(next_event(*coupler));
  coupler->send("membrane/0", protocol::make_welcome({77, "[cells]\n", "SI"}));
  expect_received(next_event(*membrane));
  auto raw = [](protocol::Message m, std::uint64_t sequence) {
    m.header.session = 77;
    m.header.sequence = sequence;
    const protocol::Frames f = protocol::encode(m);
    std::vector<std::vector<std::byte>> frames;
    for (std::size_t i = 0; i < f.count(); ++i) frames.emplace_back(f.frame(i).begin(), f.frame(i).end());
    return frames;
  };
  auto truncated = raw(protocol::make_step(0, 0, 1e-7), 1);
  truncated[0].resize(40);
  network.inject(coupler_role, "membrane/0", truncated);
  const auto refused = next_event(*membrane);
  ASSERT_TRUE(refused && std::holds_alternative<Rejected>(*refused));
  network.inject(coupler_role, "membrane/0", raw(protocol::make_abort({"coupler", "over"}), 2));  // 1 expected
  const Received abort = expect_received(next_event(*membrane));
  EXPECT_EQ(abort.message.type(), protocol::MessageType::abort);
  // Other messages out of order are still refused.
  network.inject(coupler_role, "membrane/0", raw(protocol::make_step(1, 1e-7, 1e-7), 9));
  const auto step = next_event(*membrane);
  ASSERT_TRUE(step && std::holds_alternative<Rejected>(*step));
  EXPECT_EQ(std::get<Rejected>(*step).error.fault(), protocol::DecodeFault::out_of_order);
}

TEST(Zmq, PollTimeoutReturnsWithoutBlocking) {
  zmq::context_t context;
  ZmqRouter coupler(context, "inproc://plexus-poll", router(5));
  ZmqDealer fluid(context, "inproc://plexus-poll", "fluid");
  EXPECT_FALSE(coupler.poll(0ms).has_value());
  EXPECT_FALSE(coupler.poll(20ms).has_value());
  EXPECT_FALSE(fluid.poll(20ms).has_value());
}

TEST(Zmq, RouterDealerOverInproc) {
  zmq::context_t context;
  ZmqRouter coupler(context, "inproc://plexus-exchange", router(11));
  ZmqDealer membrane(context, "inproc://plexus-exchange", "membrane/0");
  exchange(coupler, membrane, 11);
  EXPECT_EQ(membrane.session(), 11u);
  EXPECT_TRUE(coupler.wait_released(2000ms));
}

TEST(Zmq, RouterDealerOverTcpWithEphemeralPort) {
  zmq::context_t context;
  ZmqRouter coupler(context, "tcp://127.0.0.1:*", router(12));
  ASSERT_TRUE(coupler.endpoint().starts_with("tcp://127.0.0.1:")) << coupler.endpoint();
  ZmqDealer membrane(context, coupler.endpoint(), "membrane/0");
  exchange(coupler, membrane, 12);
}

TEST(Zmq, SendToUnknownPeerIsAnError) {
  zmq::context_t context;
  ZmqRouter coupler(context, "inproc://plexus-unknown", router(3));
  try {
    coupler.send("membrane/9", protocol::make_step(0, 0, 1e-7));
    FAIL();
  } catch (const plexus::Error& e) {
    EXPECT_NE(std::string(e.what()).find("no such peer"), std::string::npos) << e.what();
  }
}

TEST(Zmq, ForeignBytesOverTcpAreRejectedWithTypedError) {
  zmq::context_t context;
  ZmqRouter coupler(context, "tcp://127.0.0.1:*", router(13));
  zmq::socket_t raw(context, zmq::socket_type::dealer);
  raw.set(zmq::sockopt::routing_id, "membrane/0");
  raw.set(zmq::sockopt::linger, 0);
  raw.connect(coupler.endpoint());
  raw.send(zmq::str_buffer("not a plexus message"), zmq::send_flags::none);
  const auto event = next_event(coupler);
  ASSERT_TRUE(event && std::holds_alternative<Rejected>(*event));
  EXPECT_EQ(std::get<Rejected>(*event).from, "membrane/0");
  EXPECT_EQ(std::get<Rejected>(*event).error.fault(), protocol::DecodeFault::bad_magic);
}

TEST(Zmq, PeerLostWhenDealerCloses) {
  zmq::context_t context;
  ZmqRouter coupler(context, "tcp://127.0.0.1:*", router(14));
  auto membrane = std::make_unique<ZmqDealer>(context, coupler.endpoint(), "membrane/0");
  membrane->send(coupler_role, protocol::make_hello({"membrane/0", "x", {}}));
  expect_received(next_event(coupler));
  coupler.send("membrane/0", protocol::make_welcome({14, "", "SI"}));
  expect_received(next_event(*membrane));
  membrane->send(coupler_role, protocol::make_step_done(9, 9e-7));
  const Received done = expect_received(next_event(coupler));
  EXPECT_EQ(done.message.header.step, 9u);
  membrane.reset();
  const auto event = next_event(coupler);
  ASSERT_TRUE(event && std::holds_alternative<PeerLost>(*event));
  EXPECT_EQ(std::get<PeerLost>(*event).describe(), "peer lost: membrane/0 (last seen at step 9): disconnected");
}

TEST(Zmq, PlaintextOnNetworkAddressIsRefused) {
  zmq::context_t context;
  EXPECT_FALSE(is_local_endpoint("tcp://0.0.0.0:5555"));
  EXPECT_TRUE(is_local_endpoint("tcp://127.0.0.1:5555"));
  EXPECT_THROW(ZmqRouter(context, "tcp://0.0.0.0:*", router(1)), plexus::Error);
}

TEST(Curve, AllowedKeyConnectsUnknownKeyIsRefused) {
  const CurveKeyPair server = generate_curve_keypair(), allowed = generate_curve_keypair(),
                     stranger = generate_curve_keypair();
  zmq::context_t context;
  ZmqRouter coupler(context, "tcp://127.0.0.1:*",
                    router(21, CurveServer{server, {allowed.public_key}}));
  {
    ZmqDealer membrane(context, coupler.endpoint(), "membrane/0",
                       dealer(CurveClient{allowed, server.public_key}));
    exchange(coupler, membrane, 21);
  }
  ZmqDealer intruder(context, coupler.endpoint(), "membrane/1", dealer(CurveClient{stranger, server.public_key}));
  intruder.send(coupler_role, protocol::make_hello({"membrane/1", "x", {}}));
  std::optional<PeerLost> refused;
  std::vector<PeerLost> logged;  // the coupler's side of the refusal (its ZAP handler)
  for (int i = 0; i < 100 && (!refused || logged.empty()); ++i) {
    if (auto e = coupler.poll(20ms)) {
      ASSERT_TRUE(std::holds_alternative<PeerLost>(*e)) << "the coupler received a message from a refused key";
      const PeerLost& lost = std::get<PeerLost>(*e);
      if (lost.peer != "membrane/0") logged.push_back(lost);  // not the allowed one, closed above
    }
    if (auto e = intruder.poll(0ms)) refused = std::get<PeerLost>(*e);
  }
  ASSERT_TRUE(refused.has_value()) << "the refused participant was not told";
  EXPECT_NE(refused->cause.find("authentication refused"), std::string::npos) << refused->describe();
  // The coupler reports the refused key and where it came from, once (libzmq retries the handshake).
  // Watched failing (this session): with the `if (!allowed)` block of ZmqRouter::answer_zap removed.
  ASSERT_EQ(logged.size(), 1u);
  EXPECT_NE(logged[0].cause.find("authentication refused: CURVE public key " + stranger.public_key), std::string::npos)
      << logged[0].describe();
  EXPECT_EQ(logged[0].address, "127.0.0.1");
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(coupler.poll(50ms).has_value());
}

TEST(Curve, KeyFilesRoundTripAndBadFilesAreRefused) {
  const auto dir = std::filesystem::temp_directory_path() / ("plexus-keys-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const CurveKeyPair keys = generate_curve_keypair();
  const std::string path = (dir / "membrane.key_secret").string();
  write_key_file(path, keys.secret_key, "membrane/0 secret key");
  EXPECT_EQ(read_key_file(path), keys.secret_key);
  struct stat st{};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const std::string bad = (dir / "bad.key").string();
  std::ofstream(bad) << "not-a-key\n";
  EXPECT_THROW(read_key_file(bad), plexus::Error);
  EXPECT_THROW(read_key_file((dir / "missing.key").string()), plexus::Error);
  std::filesystem::remove_all(dir);
}

// Routing ids in log lines: printable ASCII as it is, other bytes as \xHH, long ids cut.
// Watched failing (this session): with printable_id() returning the id unchanged.
TEST(Transport, RoutingIdsArePrintable) {
  EXPECT_EQ(printable_id("membrane/0"), "membrane/0");
  EXPECT_EQ(printable_id(std::string("\x00k\x8b" "Eg", 5)), "\\x00k\\x8bEg");
  EXPECT_EQ(printable_id("a\\b\n"), "a\\x5cb\\x0a");
  EXPECT_EQ(printable_id(std::string(300, 'x')), std::string(64, 'x') + "...");
  EXPECT_EQ(describe_peer("fluid", "10.0.0.7"), "'fluid' (10.0.0.7)");
}

// docs/protocol.md 8 lists localhost as local: tcp://localhost:PORT binds (as 127.0.0.1) and
// participants connect to it by that name. Watched failing (this session): with
// socket_.bind(endpoint) instead of bind_address(endpoint) ("cannot bind ... No such device").
TEST(Zmq, LocalhostCanBeBound) {
  zmq::context_t context;
  EXPECT_EQ(bind_address("tcp://localhost:5555"), "tcp://127.0.0.1:5555");
  EXPECT_EQ(bind_address("tcp://10.1.2.3:5555"), "tcp://10.1.2.3:5555");
  ZmqRouter coupler(context, "tcp://localhost:*", router(15));
  const std::string bound = coupler.endpoint();
  ASSERT_TRUE(bound.starts_with("tcp://127.0.0.1:")) << bound;
  ZmqDealer membrane(context, "tcp://localhost:" + bound.substr(bound.rfind(':') + 1), "membrane/0");
  exchange(coupler, membrane, 15);
}

// The coupler tells connections apart (ZMQ_SRCFD) and knows their address: two peers have two
// connections, a peer's PeerLost carries the connection of its messages. Watched failing (this
// session): with `e.connection = ...` in ZmqRouter::read_message removed (connection 0).
TEST(Zmq, EventsNameTheConnectionAndTheAddress) {
  zmq::context_t context;
  ZmqRouter coupler(context, "tcp://127.0.0.1:*", router(16));
  auto a = std::make_unique<ZmqDealer>(context, coupler.endpoint(), "membrane/0");
  ZmqDealer b(context, coupler.endpoint(), "membrane/1");
  a->send(coupler_role, protocol::make_hello({"membrane/0", "x", {}}));
  const Received from_a = expect_received(next_event(coupler));
  b.send(coupler_role, protocol::make_hello({"membrane/1", "x", {}}));
  const Received from_b = expect_received(next_event(coupler));
  EXPECT_NE(from_a.connection, 0u);
  EXPECT_NE(from_b.connection, 0u);
  EXPECT_NE(from_a.connection, from_b.connection);
  EXPECT_EQ(from_a.address, "127.0.0.1");
  a.reset();
  const auto event = next_event(coupler);
  ASSERT_TRUE(event && std::holds_alternative<PeerLost>(*event));
  EXPECT_EQ(std::get<PeerLost>(*event).connection, from_a.connection);
}

// A frame above the limit is never held: ZeroMQ drops the connection (ZMQ_MAXMSGSIZE), which
// the coupler sees as the peer lost, not as a message. Watched failing (this session): with the
// maxmsgsize option not set (a Rejected `oversized` arrives: the 1 MiB frame was received whole).
TEST(Zmq, FrameAboveTheLimitDropsTheConnection) {
  zmq::context_t context;
  RouterOptions options = router(17);
  options.limits.max_frame_bytes = 64 * 1024;
  ZmqRouter coupler(context, "tcp://127.0.0.1:*", options);
  zmq::socket_t raw(context, zmq::socket_type::dealer);
  raw.set(zmq::sockopt::routing_id, "membrane/0");
  raw.set(zmq::sockopt::linger, 0);
  raw.set(zmq::sockopt::reconnect_ivl, -1);  // stay away once dropped
  raw.connect(coupler.endpoint());
  ZmqDealer hello_sender(context, coupler.endpoint(), "membrane/1");
  hello_sender.send(coupler_role, protocol::make_hello({"membrane/1", "x", {}}));
  expect_received(next_event(coupler));
  // A valid header, then 1 MiB of descriptors: the frame length alone exceeds the limit.
  protocol::Frames hello = protocol::encode(protocol::make_hello({"membrane/0", "x", {}}));
  raw.send(zmq::buffer(hello.header.data(), hello.header.size()), zmq::send_flags::sndmore);
  hello.meta.resize(1 << 20);
  raw.send(zmq::buffer(hello.meta.data(), hello.meta.size()), zmq::send_flags::none);
  for (int i = 0; i < 20; ++i)
    if (auto e = coupler.poll(50ms)) {
      EXPECT_FALSE(std::holds_alternative<Received>(*e));
      EXPECT_FALSE(std::holds_alternative<Rejected>(*e)) << std::get<Rejected>(*e).error.what();
    }
}
