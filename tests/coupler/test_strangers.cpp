// coupler::StepLoop against strangers and lying participants on the in-process transport
// (docs/protocol.md 4.1.1, 3.5, 6): a connection that has not completed HELLO/WELCOME cannot
// affect the run, whatever it sends and whenever it leaves; the origin of an ERROR or ABORT is
// the sender as the coupler knows it; a participant's messages ahead of the step are bounded by
// the node counts it announced.
//
// Each test names the mutation of coupler/src/step_loop.cpp it was watched failing under.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <functional>
#include <mutex>
#include <iomanip>
#include <sstream>
#include <thread>

#include "plexus/common/config.hpp"
#include "plexus/coupler/scene.hpp"
#include "plexus/coupler/step_loop.hpp"
#include "plexus/protocol/codec.hpp"
#include "plexus/transport/fake.hpp"

namespace fs = std::filesystem;
using namespace plexus;
using namespace std::chrono_literals;
using protocol::MessageType;

namespace {

constexpr double dt = 1e-7;  // s, the fake fluid's dt_max
constexpr std::uint64_t session = 0x5e55;
constexpr std::uint64_t steps = 4;

// What a fake participant saw: "<- STEP 1", "-> VELOCITIES 1", with the data it carried.
class Journal {
 public:
  void add(const std::string& who, bool in, const protocol::Message& m) {
    std::ostringstream line;
    line << std::setprecision(17);
    line << (in ? "<- " : "-> ") << protocol::name(m.type()) << " " << m.header.step << " t=" << m.header.time;
    if (auto o = m.map.text("origin")) line << " " << *o;
    for (const auto& f : m.fields)
      for (double v : f.f64().first(std::min<std::size_t>(f.f64().size(), 6))) line << " " << v;
    std::lock_guard lock(mutex_);
    lines_[who].push_back(line.str());
  }
  std::vector<std::string> of(const std::string& who) {
    std::lock_guard lock(mutex_);
    return lines_[who];
  }

 private:
  std::mutex mutex_;
  std::map<std::string, std::vector<std::string>> lines_;
};

// How a fake participant misbehaves at `at_step`.
enum class Lie {
  none,
  abort_as_other,  // ABORT whose origin names the other participant
  bare_abort,      // ABORT without origin and reason
  bare_error,      // ERROR without any key
  flood,           // the membrane: POSITIONS_FORCES(n) ten times more
  oversized,       // the membrane: POSITIONS_FORCES of 100 000 nodes after announcing 2, twice
};

struct Spec {
  Lie lie = Lie::none;
  std::uint64_t at_step = 1;
  std::function<void(std::uint64_t)> before_step = {};  // called on STEP n, before answering it
};

std::vector<double> positions_at(std::uint64_t n) { return {1e-6 * n, 2e-6, 3e-6, 4e-6, 5e-6, 6e-6}; }
std::vector<double> forces_at(std::uint64_t n) { return {1e-12 * n, -1e-12, 0, 0, 1e-12, 2e-12}; }
std::vector<double> velocities_at(std::uint64_t n) { return {1e-5 * n, 0, -1e-5, 2e-5, 0, 1e-5}; }

// A classic (not streamed) participant of docs/protocol.md 4.2; every wait bounded (10 s).
void play(transport::Endpoint& link, Journal& journal, const Spec& spec) {
  const std::string me = link.role();
  const std::string other = me == "fluid" ? "membrane/0" : "fluid";
  auto out = [&](const protocol::Message& m) {
    journal.add(me, false, m);
    link.send(transport::coupler_role, m);
    link.wait_released(1000ms);
  };
  out(protocol::make_hello({me, "fake 1", {"output", "checkpoint"}}));
  std::vector<double> x, f, u, big;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < deadline) {
    auto event = link.poll(50ms);
    if (!event) continue;
    auto* r = std::get_if<transport::Received>(&*event);
    if (!r) return;
    const protocol::Message& m = r->message;
    const std::uint64_t n = m.header.step;
    journal.add(me, true, m);
    const bool lying = spec.lie != Lie::none && n == spec.at_step;
    switch (m.type()) {
      case MessageType::welcome:
        out(protocol::make_config({me == "fluid" ? 0 : 2, me == "fluid" ? dt : 0, me + " ready"}));
        break;
      case MessageType::step:
        if (spec.before_step) spec.before_step(n);
        if (lying && spec.lie == Lie::abort_as_other) {
          out(protocol::make_abort({other, "forged: " + other + " diverged"}));
          break;
        }
        if (lying && (spec.lie == Lie::bare_abort || spec.lie == Lie::bare_error)) {
          protocol::Message bare;
          bare.header.type = spec.lie == Lie::bare_abort ? MessageType::abort : MessageType::error;
          out(bare);
          break;
        }
        if (me == "fluid") {
          u = velocities_at(n);
          out(protocol::make_velocities(n, m.header.time, m.header.dt, u, "membrane/0"));
          out(protocol::make_step_done(n + 1, m.header.time + m.header.dt));
        } else {
          x = positions_at(n);
          f = forces_at(n);
          out(protocol::make_positions_forces(n, m.header.time, m.header.dt, x, f));
          if (lying && spec.lie == Lie::flood)
            for (int i = 0; i < 10; ++i) out(protocol::make_positions_forces(n, m.header.time, m.header.dt, x, f));
          if (lying && spec.lie == Lie::oversized) {
            big.assign(3 * 100000, 1e-6);
            for (int i = 0; i < 2; ++i) out(protocol::make_positions_forces(n, m.header.time, m.header.dt, big, big));
          }
        }
        break;
      case MessageType::positions_forces: break;  // the fluid computes on STEP
      case MessageType::velocities: out(protocol::make_step_done(n + 1, m.header.time + m.header.dt)); break;
      case MessageType::output: out(protocol::make_output_done(n, {})); break;
      case MessageType::checkpoint: out(protocol::make_checkpoint_done(n, {})); break;
      case MessageType::bye: out(protocol::make_bye("done")); return;
      default: return;  // ABORT, ERROR
    }
  }
}

struct Outcome {
  std::optional<coupler::RunFault> fault;
  std::optional<coupler::LoopSummary> summary;
  std::vector<std::string> fluid, membrane;  // what each participant saw
  std::map<std::string, coupler::QueueLimit> limits;
};

// A run of `steps` steps (OUTPUT and CHECKPOINT every 2) with a fluid and one membrane. `before`
// acts on the network before the participants connect, which they do `after` the coupler starts
// (so that a stranger may hold their routing ids first); the specs say how they misbehave.
Outcome run(const std::string& name, transport::FakeNetwork& net, Spec fluid_spec = {}, Spec membrane_spec = {},
            const std::function<void()>& before = {}, std::chrono::milliseconds after = 0ms) {
  // One directory per process: ctest -j runs these tests as concurrent processes, each computing
  // the undisturbed reference (a shared directory made them rename each other's checkpoints).
  const fs::path dir = fs::temp_directory_path() / ("plexus-strangers-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto hub = net.endpoint(transport::coupler_role);
  if (before) before();
  coupler::LoopSettings s;
  s.session = session;
  s.participants = {{"fluid", "", {}}, {"membrane/0", "", {}}};
  s.steps = steps;
  s.output_every = 2;
  s.checkpoint_every = 2;
  s.run_directory = dir;
  s.connect_timeout = 15000ms;  // generous: a loaded CI machine must not time out a run that is meant to pass
  s.step_timeout = 5000ms;
  s.progress_interval = std::chrono::hours(1);
  Journal journal;
  Outcome o;
  {
    auto participant = [&](const std::string& role, const Spec& spec) {
      std::this_thread::sleep_for(after);
      auto link = net.endpoint(role);
      play(*link, journal, spec);
    };
    std::jthread f([&] { participant("fluid", fluid_spec); });
    std::jthread m([&] { participant("membrane/0", membrane_spec); });
    coupler::StepLoop loop(*hub, s);
    try {
      loop.handshake();
      o.limits = loop.queue_limits();
      o.summary = loop.run();
    } catch (const coupler::RunFault& e) {
      o.fault = e;
      loop.abort_all(e.origin(), e.what());
    }
  }
  o.fluid = journal.of("fluid");
  o.membrane = journal.of("membrane/0");
  fs::remove_all(dir);
  return o;
}

// Raw frames of `m` as `session` and `sequence` stamp it (a stranger that read the session).
std::vector<std::vector<std::byte>> frames_of(protocol::Message m, std::uint64_t with_session, std::uint64_t sequence) {
  m.header.session = with_session;
  m.header.sequence = sequence;
  const protocol::Frames encoded = protocol::encode(m);
  std::vector<std::vector<std::byte>> out;
  for (std::size_t i = 0; i < encoded.count(); ++i) {
    const auto f = encoded.frame(i);
    out.emplace_back(f.begin(), f.end());
  }
  return out;
}

std::vector<std::vector<std::byte>> garbage() { return {{std::byte{'G'}, std::byte{'E'}, std::byte{'T'}, std::byte{0}}}; }

// The ERRORs a stranger's endpoint holds, drained.
std::vector<protocol::ErrorReport> errors_to(transport::Endpoint& stranger) {
  std::vector<protocol::ErrorReport> errors;
  while (auto e = stranger.poll(0ms))
    if (auto* r = std::get_if<transport::Received>(&*e); r && r->message.type() == MessageType::error)
      errors.push_back(protocol::read_error(r->message));
  return errors;
}

const Outcome& undisturbed() {
  static const Outcome o = [] {
    transport::FakeNetwork net(session);
    return run("undisturbed", net);
  }();
  return o;
}

void expect_as_undisturbed(const Outcome& o) {
  ASSERT_FALSE(o.fault) << o.fault->what();
  ASSERT_TRUE(o.summary);
  EXPECT_EQ(o.summary->last_step, steps);
  EXPECT_EQ(o.fluid, undisturbed().fluid);
  EXPECT_EQ(o.membrane, undisturbed().membrane);
}

}  // namespace

TEST(Strangers, UndisturbedRunIsTheReference) {
  const Outcome& o = undisturbed();
  ASSERT_FALSE(o.fault) << o.fault->what();
  EXPECT_GT(o.membrane.size(), 4 * steps);
}

// Before any participant says HELLO: foreign bytes, a HELLO of a role the scene lacks, BYE,
// ABORT and ERROR naming the fluid, CONFIG from a connection with routing id "fluid" that never
// said HELLO (with the right session), CONFIG from the peer refused at HELLO, and disconnects.
// The run is the undisturbed one. Watched failing (this session): with `if (!from_participant(*event))`
// in handshake() replaced by `if (false)` (the old dispatch: the stranger's garbage ends the
// handshake with a RunFault naming 'membrane/7').
TEST(Strangers, BeforeTheHandshakeChangeNothing) {
  transport::FakeNetwork net(session);
  std::unique_ptr<transport::Endpoint> intruder;
  std::vector<protocol::ErrorReport> told;
  const Outcome o = run("handshake", net, {}, {}, [&] {
    intruder = net.endpoint("membrane/7");
    net.inject("membrane/7", transport::coupler_role, garbage());
    intruder->send(transport::coupler_role, protocol::make_hello({"membrane/7", "intruder", {}}));
    intruder->send(transport::coupler_role, protocol::make_config({162, 0, "refused at HELLO, CONFIG anyway"}));
    intruder->send(transport::coupler_role, protocol::make_bye("bye"));
    intruder->send(transport::coupler_role, protocol::make_abort({"fluid", "forged"}));
    // A peer that took the routing id "fluid" on a connection of its own, and left.
    const transport::Connection stolen = net.new_connection();
    net.inject("fluid", transport::coupler_role,
               frames_of(protocol::make_config({0, dt, "not the fluid"}), session, 0), stolen);
    net.inject_lost("fluid", transport::coupler_role, stolen);
    net.inject_lost(std::string("\x00\x6b\x8b\x45\x67", 5), transport::coupler_role, net.new_connection());
  }, 300ms);
  expect_as_undisturbed(o);
  told = errors_to(*intruder);
  ASSERT_GE(told.size(), 2u);
  EXPECT_EQ(told[0].fault, "bad_magic");
  EXPECT_EQ(told[1].message_type, "HELLO");
  EXPECT_NE(told[1].reason.find("no participant 'membrane/7'"), std::string::npos) << told[1].reason;
}

// During the run: a stranger (a connection of its own) sends foreign bytes, HELLO of a role of the
// scene, POSITIONS_FORCES of 100 000 nodes with the run's session, STEP_DONE, ABORT naming the
// membrane, ERROR, BYE, then disconnects. The run is bit-identical to the undisturbed one, the
// stranger got ERRORs (at most 3 in its second), and nothing of it was queued. Watched failing
// (this session): with `if (!from_participant(*event))` in wait_for() replaced by `if (false)`
// (the stranger's garbage ends the run: "intruder at step 2: sent a message the coupler refused").
TEST(Strangers, DuringTheRunChangeNothing) {
  transport::FakeNetwork net(session);
  auto intruder = net.endpoint("intruder");
  std::vector<double> big(3 * 100000, 1.0);
  Spec membrane;
  membrane.before_step = [&](std::uint64_t n) {
    if (n != 2) return;
    net.inject("intruder", transport::coupler_role, garbage());
    intruder->send(transport::coupler_role, protocol::make_hello({"membrane/0", "intruder", {}}));
    net.inject("intruder", transport::coupler_role,
               frames_of(protocol::make_positions_forces(2, 2 * dt, dt, big, big), session, 1));
    net.inject("intruder", transport::coupler_role,
               frames_of(protocol::make_step_done(3, 3 * dt), session, 2));
    net.inject("intruder", transport::coupler_role,
               frames_of(protocol::make_abort({"membrane/0", "forged"}), session, 3));
    net.inject("intruder", transport::coupler_role,
               frames_of(protocol::make_error({"membrane/0", "fluid", "x", "x", "x", "x", "forged"}), session, 4));
    net.inject("intruder", transport::coupler_role, frames_of(protocol::make_bye("forged"), session, 5));
    net.inject_lost("intruder", transport::coupler_role, net.new_connection());
  };
  const Outcome o = run("live", net, {}, membrane);
  expect_as_undisturbed(o);
  const auto told = errors_to(*intruder);
  ASSERT_GE(told.size(), 1u);
  EXPECT_LE(told.size(), 3u) << "ERRORs to a stranger are rate-limited (3 a second)";
  EXPECT_EQ(told[0].fault, "bad_magic");
}

// A flood of foreign frames from one stranger is answered with at most 3 ERRORs a second.
// Watched failing (this session): with told_per_stranger = 1000 in step_loop.cpp (10 ERRORs,
// the limit over all strangers).
TEST(Strangers, RepliesAreRateLimited) {
  transport::FakeNetwork net(session);
  auto intruder = net.endpoint("intruder");
  const Outcome o = run("flood", net, {}, {}, [&] {
    for (int i = 0; i < 60; ++i) net.inject("intruder", transport::coupler_role, garbage());
  });
  expect_as_undisturbed(o);
  const auto told = errors_to(*intruder);
  EXPECT_GE(told.size(), 1u);
  EXPECT_LE(told.size(), 3u);
}

// HELLO whose header says 1.1 and whose map says protocol_major 2 is refused with ERROR
// major_mismatch naming both; the run goes on with the real participants. Watched failing (this
// session): with the protocol_major check in admit() made `if (false)` (the intruder, whose role
// is not planned, gets "unexpected_type" instead).
TEST(Strangers, HelloWhoseMapSaysAnotherMajorIsRefused) {
  transport::FakeNetwork net(session);
  auto intruder = net.endpoint("membrane/3");
  const Outcome o = run("map-major", net, {}, {}, [&] {
    protocol::Message hello = protocol::make_hello({"membrane/3", "intruder", {}});
    hello.map.set_integer("protocol_major", 2);
    intruder->send(transport::coupler_role, hello);
  });
  expect_as_undisturbed(o);
  const auto told = errors_to(*intruder);
  ASSERT_EQ(told.size(), 1u);
  EXPECT_EQ(told[0].fault, "major_mismatch");
  EXPECT_NE(told[0].got.find("protocol_major 2"), std::string::npos) << told[0].got;
  EXPECT_NE(told[0].expected.find("1." + std::to_string(protocol::version_minor)), std::string::npos)
      << told[0].expected;
}

// A participant's ABORT naming another origin ends the run naming the sender; everyone is told
// the sender. Watched failing (this session): with the old `origin.empty() ? received.from :
// origin` (the message's origin key) in wait_for() (the fault names membrane/0).
TEST(Origin, AbortNamesTheSenderNotItsOriginKey) {
  transport::FakeNetwork net(session);
  const Outcome o = run("forged-origin", net, {Lie::abort_as_other, 1, {}}, {});
  ASSERT_TRUE(o.fault);
  EXPECT_EQ(o.fault->origin(), "fluid");
  EXPECT_NE(std::string(o.fault->what()).find("forged: membrane/0 diverged"), std::string::npos) << o.fault->what();
  ASSERT_FALSE(o.membrane.empty());
  EXPECT_EQ(o.membrane.back().substr(0, 9), "<- ABORT ");
  EXPECT_NE(o.membrane.back().find(" fluid"), std::string::npos) << o.membrane.back();
}

// An ABORT or ERROR without keys still ends the run naming the sender, and the other participant
// is told. Watched failing (this session): with protocol::read_abort(m).reason back in wait_for()
// (the DecodeError escapes the loop: no RunFault, nobody told). read_error not applied separately.
TEST(Origin, AbortOrErrorWithoutKeysStillTellsEveryone) {
  for (Lie lie : {Lie::bare_abort, Lie::bare_error}) {
    transport::FakeNetwork net(session);
    std::optional<Outcome> o;
    ASSERT_NO_THROW(o = run(lie == Lie::bare_abort ? "bare-abort" : "bare-error", net, {}, {lie, 2, {}}));
    ASSERT_TRUE(o->fault);
    EXPECT_EQ(o->fault->origin(), "membrane/0");
    EXPECT_NE(std::string(o->fault->what()).find("gives no reason"), std::string::npos) << o->fault->what();
    ASSERT_FALSE(o->fluid.empty());
    EXPECT_EQ(o->fluid.back().substr(0, 9), "<- ABORT ");
    EXPECT_NE(o->fluid.back().find("membrane/0"), std::string::npos) << o->fluid.back();
  }
}

// The early-message limits come from CONFIG's node counts: the membrane announced 2 nodes.
// Ten POSITIONS_FORCES more than the step asks for end the run naming the membrane and the limit,
// and so do two of 100 000 nodes. Watched failing (this session): with the limit test in
// queue_early() made `if (false && ...)` (everything is queued; the run ends later on a sequence
// fault, "sent POSITIONS_FORCES of step 1 where STEP_DONE of step 2 was due", not naming the limit).
TEST(Limits, EarlyMessagesBeyondTheAnnouncedNodesEndTheRun) {
  // The fluid takes 300 ms over step 1: the coupler waits for it while the membrane's extra
  // messages arrive, and holds them.
  Spec slow_fluid;
  slow_fluid.before_step = [](std::uint64_t n) {
    if (n == 1) std::this_thread::sleep_for(300ms);
  };
  for (Lie lie : {Lie::flood, Lie::oversized}) {
    transport::FakeNetwork net(session);
    const Outcome o = run(lie == Lie::flood ? "early-flood" : "early-oversized", net, slow_fluid, {lie, 1, {}});
    ASSERT_TRUE(o.fault);
    EXPECT_EQ(o.fault->origin(), "membrane/0");
    const std::string what = o.fault->what();
    EXPECT_NE(what.find("ahead of the step (from the node counts announced in CONFIG)"), std::string::npos) << what;
  }
  transport::FakeNetwork net(session);
  const Outcome o = run("limits", net);
  ASSERT_TRUE(o.limits.count("membrane/0"));
  EXPECT_EQ(o.limits.at("membrane/0").messages, 6u);
  EXPECT_EQ(o.limits.at("membrane/0").bytes, 2u * 2 * 48 + 6 * 64 * 1024);
  EXPECT_EQ(o.limits.at("fluid").bytes, 2u * 2 * 24 + 6 * 64 * 1024);
}

// A session of 0 would turn the participants' session checks off (docs/protocol.md 5).
// Watched failing (this session): with the check in the StepLoop constructor made `if (false)`.
TEST(Session, ZeroIsRefused) {
  transport::FakeNetwork net(0);
  auto hub = net.endpoint(transport::coupler_role);
  coupler::LoopSettings s;
  s.session = 0;
  EXPECT_THROW(coupler::StepLoop(*hub, s), Error);
}

// [coupling] max_frame (docs/protocol.md 3.5): a size with its unit, 64 KiB to 4 GiB, default 1 GiB.
// Watched failing (this session): with `if (c->has("max_frame"))` in read_coupler_scene made
// `if (false)` (the default stays; and the key is then refused as unknown).
TEST(Limits, MaxFrameIsASizeWithItsUnit) {
  auto frame_limit = [](const std::string& value) {
    const ConfigDocument doc = load_config_string("[time]\nsteps = 1\n[coupling]\nmax_frame = \"" + value + "\"\n");
    ConfigNode root(doc.root, "");
    return coupler::read_coupler_scene(root, ".").max_frame_bytes;
  };
  EXPECT_EQ(frame_limit("256 MiB"), std::size_t{256} << 20);
  EXPECT_EQ(frame_limit("1 GiB"), std::size_t{1} << 30);
  EXPECT_EQ(frame_limit("65536 B"), std::size_t{65536});
  const ConfigDocument none = load_config_string("[time]\nsteps = 1\n");
  ConfigNode root(none.root, "");
  EXPECT_EQ(coupler::read_coupler_scene(root, ".").max_frame_bytes, std::size_t{1} << 30);
  for (const char* bad : {"1 GB", "12", "1 KiB", "8 GiB", "-1 MiB", "1 MiB extra"}) {
    try {
      frame_limit(bad);
      ADD_FAILURE() << "max_frame = \"" << bad << "\" was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("max_frame"), std::string::npos) << e.what();
    }
  }
}

// A planned participant whose HELLO is refused does not end the run at once (it could be a
// stranger holding its routing id), but the connect timeout then quotes the refusal: a map that
// says major 2 (refused by the coupler) or a header of protocol 2.0 (refused by the transport).
// Watched failing (this session): with `if (waiting.count(received.from)) refused_[...] = ...`
// removed from admit() (the map case: the fault says only "did not complete the handshake"), and
// with the `refused_[r->from] = ...` line of handshake() removed (the header case).
TEST(Strangers, TheTimeoutQuotesTheRefusedHelloOfAPlannedRole) {
  for (const bool in_header : {false, true}) {
    transport::FakeNetwork net(session);
    auto hub = net.endpoint(transport::coupler_role);
    auto fluid = net.endpoint("fluid");
    protocol::Message hello = protocol::make_hello({"fluid", "a fluid of protocol 2", {}});
    if (in_header) {
      hello.header.major = 2;
      hello.header.minor = 0;
      net.inject("fluid", transport::coupler_role, frames_of(hello, 0, 0));
    } else {
      hello.map.set_integer("protocol_major", 2);
      fluid->send(transport::coupler_role, hello);
    }
    coupler::LoopSettings s;
    s.session = session;
    s.participants = {{"fluid", "", {}}};
    s.steps = 1;
    s.run_directory = fs::temp_directory_path();
    s.connect_timeout = 400ms;
    coupler::StepLoop loop(*hub, s);
    try {
      loop.handshake();
      ADD_FAILURE() << "the handshake completed";
    } catch (const coupler::RunFault& e) {
      EXPECT_EQ(e.origin(), "fluid");
      const std::string what = e.what();
      EXPECT_NE(what.find("its last HELLO: coupler refused "), std::string::npos) << what;
      EXPECT_NE(what.find("(major_mismatch)"), std::string::npos) << what;
      if (in_header) {
        EXPECT_NE(what.find("protocol 2.0"), std::string::npos) << what;
      }
    }
  }
}
