// The tool plays the fluid participant (a DEALER with routing id "fluid") against a coupler
// program started as
//   PROGRAM --scene <work>/scene.toml --out <work>/run --endpoint ipc://<work>/coupler.sock
// on a fluid-only scene of 3 steps with short timeouts that the tool writes itself.
#include <signal.h>

#include <fstream>

#include "cases.hpp"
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

// HELLO, WELCOME, CONFIG and the first STEP.
void handshake(RawPeer& f) {
  f.send(hello());
  const protocol::Message w = f.expect(MessageType::welcome, 15s, "after HELLO");
  if (w.header.session == 0) throw Fail("WELCOME carries session 0");
  const protocol::Welcome welcome = protocol::read_welcome(w);
  if (welcome.units != "SI") throw Fail("WELCOME gives units '" + welcome.units + "', not SI");
  if (welcome.config.find("[fluid]") == std::string::npos) throw Fail("WELCOME config lacks the [fluid] section");
  f.send(protocol::make_config({0, dt, "conformance fluid"}));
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

// After the first STEP, a mangled message must be answered with ERROR naming `fault`, and the
// coupler must end the run non-zero.
Case refused(std::string fault, std::function<void(RawFrames&)> mangle, bool before_config = false) {
  return [fault, mangle, before_config](const Target& t) {
    Program p = start(t);
    zmq::context_t ctx;
    RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
    if (before_config) {
      f.send(hello());
      f.expect(MessageType::welcome, 15s, "after HELLO");
      f.send(protocol::make_config({0, dt, "conformance fluid"}), mangle);
    } else {
      handshake(f);
      f.expect(MessageType::step, 10s, "after CONFIG");
      f.send(protocol::make_step_done(1, dt), mangle);
    }
    expect_error_fault(f, fault, 10s);
    expect_exit(p, false, 10s, "a message refused with " + fault);
    expect_output_names(p, {"fluid"});
    return true;
  };
}

Case peer_lost(int sig) {
  return [sig](const Target& t) {
    Program p = start(t);
    ForkedPeer fluid([&](const std::function<void()>& reached) {
      zmq::context_t ctx;
      RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
      handshake(f);
      f.expect(MessageType::step, 10s, "after CONFIG");
      reached();
      for (;;) (void)f.receive(1000ms);
    });
    if (!fluid.wait_reached(30s)) throw Fail("the played fluid never got its first STEP");
    fluid.signal(sig);
    expect_exit(p, false, 10s, std::string(sig == SIGKILL ? "kill -9" : "SIGSTOP") + " of the fluid mid-step");
    expect_output_names(p, {"fluid", "step 0"});
    return true;
  };
}

}  // namespace

std::vector<NamedCase> coupler_cases() {
  return {
      {"handshake-ok",
       [](const Target& t) {
         Program p = start(t);
         zmq::context_t ctx;
         RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
         handshake(f);
         serve_to_bye(f, 0);
         expect_exit(p, true, 10s, "the end of the run");
         return true;
       }},
      // A fluid that lists streamed steps in HELLO gets them confirmed in WELCOME
      // (docs/protocol.md 4.2.1); without membranes the coupler still drives it with STEP.
      {"streamed-steps",
       [](const Target& t) {
         Program p = start(t);
         zmq::context_t ctx;
         RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
         f.send(protocol::make_hello({"fluid", "plexus-conform", {"output", "checkpoint", std::string(protocol::streamed_steps)}}));
         const protocol::Message w = f.expect(MessageType::welcome, 15s, "after HELLO");
         if (!protocol::read_welcome(w).streamed_steps)
           throw Fail("WELCOME does not confirm the streamed steps the HELLO listed (key streamed_steps)");
         f.send(protocol::make_config({0, dt, "conformance fluid"}));
         serve_to_bye(f, 0);
         expect_exit(p, true, 10s, "the end of the run");
         return true;
       }},
      {"version-major-refused",
       [](const Target& t) {
         Program p = start(t);
         zmq::context_t ctx;
         RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
         f.send(hello(), [](RawFrames& fr) {
           put_u16(fr, major_at, 2);
           put_u16(fr, minor_at, 0);
         });
         const protocol::Message e = f.expect(MessageType::error, 10s, "after a HELLO of protocol 2.0");
         const protocol::ErrorReport r = protocol::read_error(e);
         if (r.fault != "major_mismatch") throw Fail("ERROR names the fault '" + r.fault + "', not major_mismatch");
         if (r.reason.find("2.0") == std::string::npos || r.reason.find("1.") == std::string::npos)
           throw Fail("the refusal does not name both versions: " + r.reason);
         expect_exit(p, false, 10s, "a refused HELLO");
         return true;
       }},
      {"version-minor-accepted",
       [](const Target& t) {
         Program p = start(t);
         zmq::context_t ctx;
         RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
         f.send(hello(), [](RawFrames& fr) { put_u16(fr, minor_at, 9); });
         f.expect(MessageType::welcome, 15s, "after a HELLO of protocol 1.9");
         f.send(protocol::make_config({0, dt, "conformance fluid"}));
         serve_to_bye(f, 0);
         expect_exit(p, true, 10s, "the end of the run");
         return true;
       }},
      {"wrong-session", refused("wrong_session", [](RawFrames& fr) { put_u64(fr, session_at, 12345); }, true)},
      {"unknown-type", refused("unknown_type", [](RawFrames& fr) { put_u16(fr, type_at, 99); })},
      {"truncated-frame", refused("truncated", [](RawFrames& fr) { fr[0].resize(40); })},
      {"oversized-frame", refused("oversized", [](RawFrames& fr) { fr[0].resize(64); })},
      {"out-of-order-sequence", refused("out_of_order", [](RawFrames& fr) { put_u64(fr, sequence_at, 9); })},
      {"peer-killed", peer_lost(SIGKILL)},
      {"peer-frozen", peer_lost(SIGSTOP)},
      {"peer-never-connects",
       [](const Target& t) {
         Program p = start(t);
         expect_exit(p, false, 14s, "4 s without its fluid (connect_timeout = \"4 s\")");
         expect_output_names(p, {"fluid"});
         return true;
       }},
      {"abort-propagation",
       [](const Target& t) {
         Program p = start(t);
         zmq::context_t ctx;
         RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
         handshake(f);
         f.expect(MessageType::step, 10s, "after CONFIG");
         f.send(protocol::make_abort({"fluid", "conformance: the fluid diverged"}));
         const protocol::Abort a = protocol::read_abort(f.expect(MessageType::abort, 10s, "after the fluid's ABORT"));
         if (a.origin != "fluid") throw Fail("the coupler's ABORT names the origin '" + a.origin + "', not fluid");
         expect_exit(p, false, 10s, "an ABORT from the fluid");
         expect_output_names(p, {"fluid", "diverged"});
         return true;
       }},
      {"clean-bye",
       [](const Target& t) {
         Program p = start(t);
         zmq::context_t ctx;
         RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
         handshake(f);
         serve_to_bye(f, 0);
         expect_exit(p, true, 10s, "BYE");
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
         serve_to_bye(f, 0);
         expect_exit(p, true, 10s, "the end of the run with the allowed key");
         return true;
       }},
  };
}

}  // namespace plexus::conform
