// The tool plays the fluid participant (a DEALER with routing id "fluid") against a coupler
// program started as
//   PROGRAM --scene <work>/scene.toml --out <work>/run --endpoint ipc://<work>/coupler.sock
// on a fluid-only scene of 3 steps with short timeouts that the tool writes itself.
#include <signal.h>

#include <fstream>

#include "cases.hpp"
#include "frame_cases.hpp"
#include "plexus/protocol/messages.hpp"
#include "wire.hpp"

namespace plexus::conform {
namespace {

using namespace std::chrono_literals;
using protocol::MessageType;
constexpr double dt = 1e-7;          // s, the dt_max the played fluid reports
constexpr std::uint64_t steps = 3;

std::string endpoint_of(const Target& t) { return "ipc://" + (t.work / "coupler.sock").string(); }

// The scene: the coupler reads only [time] and [coupling]; [fluid] makes it expect a fluid.
Program start(const Target& t, const std::string& coupling = "") {
  std::ofstream(t.work / "scene.toml") << "[scene]\nname = \"conformance\"\n"
                                       << "[fluid]\nviscosity = \"1.2 mPa*s\"\n"
                                       << "[time]\nsteps = " << steps << "\n"
                                       << "[coupling]\nstep_timeout = \"5 s\"\nconnect_timeout = \"4 s\"\n"
                                       << "heartbeat = \"1 s\"\n" << coupling;
  return Program({t.program.string(), "--scene", (t.work / "scene.toml").string(), "--out", (t.work / "run").string(),
                  "--endpoint", endpoint_of(t)},
                 t.work / "program.log");
}

protocol::Message hello() { return protocol::make_hello({"fluid", "plexus-conform", {"output", "checkpoint"}}); }
protocol::Message config() { return protocol::make_config({0, dt, "conformance fluid"}); }

// The coupler under test, started, and the played fluid connected to it.
struct Setup {
  Program coupler;
  zmq::context_t ctx;
  RawPeer fluid;
  explicit Setup(const Target& t) : coupler(start(t)), fluid(RawPeer::dealer(ctx, endpoint_of(t), "fluid")) {}
};

// HELLO, WELCOME and CONFIG.
void handshake(RawPeer& f) {
  f.send(hello());
  const protocol::Message w = f.expect(MessageType::welcome, 15s, "after HELLO");
  if (w.header.session == 0) throw Fail("WELCOME carries session 0");
  const protocol::Welcome welcome = protocol::read_welcome(w);
  if (welcome.units != "SI") throw Fail("WELCOME gives units '" + welcome.units + "', not SI");
  if (welcome.config.find("[fluid]") == std::string::npos) throw Fail("WELCOME config lacks the [fluid] section");
  f.send(config());
}

// The handshake, up to the first STEP received.
void to_first_step(RawPeer& f) {
  handshake(f);
  f.expect(MessageType::step, 10s, "after CONFIG");
}

// Answers STEP n with STEP_DONE n+1 until BYE, checking step numbers and times t_n = n dt.
void serve_to_bye(RawPeer& f, std::uint64_t from) {
  for (std::uint64_t n = from; n < steps; ++n) {
    const protocol::Message s = f.expect(MessageType::step, 10s, "for step " + std::to_string(n));
    if (s.header.step != n) throw Fail("STEP carries step " + std::to_string(s.header.step) + ", expected " + std::to_string(n));
    if (s.header.time != static_cast<double>(n) * dt || s.header.dt != dt)
      throw Fail("STEP " + std::to_string(n) + " has t = " + std::to_string(s.header.time) + " s, dt = " +
                 std::to_string(s.header.dt) + " s; expected t = n dt with the fluid's dt_max");
    f.send(protocol::make_step_done(n + 1, static_cast<double>(n + 1) * dt));
  }
  f.expect(MessageType::bye, 10s, "after the last STEP_DONE");
  f.send(protocol::make_bye("done"));
}

// All steps and BYE after the handshake; the coupler must then exit 0 (`what` ended it).
void runs_to_end(RawPeer& f, Program& coupler, const std::string& what) {
  serve_to_bye(f, 0);
  expect_exit(coupler, true, 10s, what);
}

// A mangled message must be answered with ERROR naming its fault, and the coupler must end the
// run non-zero. The wrong session is played on CONFIG, the other frames on the STEP_DONE of the
// first STEP (docs/conformance.md).
Case refused(const Malformed& frame) {
  return [frame](const Target& t) {
    Setup s(t);
    if (frame.fault == "wrong_session") {
      s.fluid.send(hello());
      s.fluid.expect(MessageType::welcome, 15s, "after HELLO");
      send_malformed(s.fluid, config(), frame);
    } else {
      to_first_step(s.fluid);
      send_malformed(s.fluid, protocol::make_step_done(1, dt), frame);
    }
    expect_exit(s.coupler, false, 10s, "a message refused with " + frame.fault);
    expect_output_names(s.coupler, {"fluid"});
    return true;
  };
}

Case peer_lost(int sig) {
  return [sig](const Target& t) {
    Program p = start(t);
    ForkedPeer fluid([&](const std::function<void()>& reached) {
      zmq::context_t ctx;
      RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
      to_first_step(f);
      reached();
      for (;;) (void)f.receive(1000ms);
    });
    if (!fluid.wait_reached(30s)) throw Fail("the played fluid never got its first STEP");
    lose_peer(fluid, sig, p, "the fluid mid-step", {"fluid", "step 0"});
    return true;
  };
}

}  // namespace

std::vector<NamedCase> coupler_cases() {
  std::vector<NamedCase> cases = {
      {"handshake-ok",
       [](const Target& t) {
         Setup s(t);
         handshake(s.fluid);
         runs_to_end(s.fluid, s.coupler, "the end of the run");
         return true;
       }},
      // A fluid that lists streamed steps in HELLO gets them confirmed in WELCOME
      // (docs/protocol.md 4.2.1); without membranes the coupler still drives it with STEP.
      {"streamed-steps",
       [](const Target& t) {
         Setup s(t);
         s.fluid.send(protocol::make_hello(
             {"fluid", "plexus-conform", {"output", "checkpoint", std::string(protocol::streamed_steps)}}));
         const protocol::Message w = s.fluid.expect(MessageType::welcome, 15s, "after HELLO");
         if (!protocol::read_welcome(w).streamed_steps)
           throw Fail("WELCOME does not confirm the streamed steps the HELLO listed (key streamed_steps)");
         s.fluid.send(config());
         runs_to_end(s.fluid, s.coupler, "the end of the run");
         return true;
       }},
      {"version-major-refused",
       [](const Target& t) {
         Setup s(t);
         s.fluid.send(hello(), as_protocol_2_0);
         const protocol::Message e = s.fluid.expect(MessageType::error, 10s, "after a HELLO of protocol 2.0");
         const protocol::ErrorReport r = protocol::read_error(e);
         if (r.fault != "major_mismatch") throw Fail("ERROR names the fault '" + r.fault + "', not major_mismatch");
         if (r.reason.find("2.0") == std::string::npos || r.reason.find("1.") == std::string::npos)
           throw Fail("the refusal does not name both versions: " + r.reason);
         expect_exit(s.coupler, false, 10s, "a refused HELLO");
         return true;
       }},
      {"version-minor-accepted",
       [](const Target& t) {
         Setup s(t);
         s.fluid.send(hello(), as_protocol_1_9);
         s.fluid.expect(MessageType::welcome, 15s, "after a HELLO of protocol 1.9");
         s.fluid.send(config());
         runs_to_end(s.fluid, s.coupler, "the end of the run");
         return true;
       }},
  };
  append(cases, failure_cases(refused, peer_lost, 12345, 9));
  append(cases, {
      {"peer-never-connects",
       [](const Target& t) {
         Program p = start(t);
         expect_exit(p, false, 14s, "4 s without its fluid (connect_timeout = \"4 s\")");
         expect_output_names(p, {"fluid"});
         return true;
       }},
      {"abort-propagation",
       [](const Target& t) {
         Setup s(t);
         to_first_step(s.fluid);
         s.fluid.send(protocol::make_abort({"fluid", "conformance: the fluid diverged"}));
         const protocol::Abort a = protocol::read_abort(s.fluid.expect(MessageType::abort, 10s, "after the fluid's ABORT"));
         if (a.origin != "fluid") throw Fail("the coupler's ABORT names the origin '" + a.origin + "', not fluid");
         expect_exit(s.coupler, false, 10s, "an ABORT from the fluid");
         expect_output_names(s.coupler, {"fluid", "diverged"});
         return true;
       }},
      {"clean-bye",
       [](const Target& t) {
         Setup s(t);
         handshake(s.fluid);
         runs_to_end(s.fluid, s.coupler, "BYE");
         if (!std::filesystem::exists(t.work / "run" / "summary.txt")) throw Fail("no summary.txt after a clean end");
         return true;
       }},
      {"curve-unknown-key-refused",
       [](const Target& t) {
         const transport::CurveKeyPair server = transport::generate_curve_keypair();
         const transport::CurveKeyPair allowed = transport::generate_curve_keypair();
         const transport::CurveKeyPair stranger = transport::generate_curve_keypair();
         transport::write_key_file((t.work / "coupler.key").string(), server.secret_key, "coupler secret key");
         transport::write_key_file((t.work / "coupler.key.pub").string(), server.public_key, "coupler public key");
         transport::write_key_file((t.work / "fluid.pub").string(), allowed.public_key, "fluid public key");
         Program p = start(t, "curve = true\nserver_key = \"coupler.key\"\nallowed_keys = [\"fluid.pub\"]\n");
         zmq::context_t ctx;
         {
           RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid", transport::CurveClient{stranger, server.public_key});
           f.send(hello());
           if (auto in = f.receive(2000ms)) throw Fail("a participant with a key not on the allow-list got an answer");
         }
         RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid", transport::CurveClient{allowed, server.public_key});
         handshake(f);
         runs_to_end(f, p, "the end of the run with the allowed key");
         return true;
       }},
  });
  return cases;
}

}  // namespace plexus::conform
