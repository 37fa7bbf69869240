// The tool plays the coupler (a bound ROUTER) against a participant program started as
//   PROGRAM --connect ipc://<work>/coupler.sock
#include <signal.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>

#include "cases.hpp"
#include "frame_cases.hpp"
#include "plexus/common/config.hpp"
#include "plexus/coupler/scene.hpp"
#include "plexus/protocol/messages.hpp"
#include "plexus/transport/curve.hpp"
#include "wire.hpp"

namespace plexus::conform {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using protocol::MessageType;
constexpr std::uint64_t session = 0xc0ffee0ddba11;

std::string endpoint_of(const Target& t) { return "ipc://" + (t.work / "coupler.sock").string(); }

std::vector<std::string> argv_of(const Target& t, const std::string& endpoint) {
  return {t.program.string(), "--connect", endpoint};
}

// The played coupler, bound, and the participant under test started against it.
struct Setup {
  zmq::context_t ctx;
  RawPeer coupler;
  Program program;
  explicit Setup(const Target& t)
      : coupler(RawPeer::router(ctx, endpoint_of(t), session, t.role)),
        program(argv_of(t, endpoint_of(t)), t.work / "program.log") {}
};

// The participant's part of the scene and its attachments, as plexus-coupler sends them.
struct Welcome {
  std::string config;
  std::vector<char> image;
  std::string image_name;
  protocol::Message message(bool streamed_steps = false) const {
    std::vector<protocol::Field> attachments;
    if (!image_name.empty())
      attachments.push_back(protocol::Field::borrow_bytes(
          image_name, std::as_bytes(std::span<const char>(image.data(), image.size()))));
    return protocol::make_welcome({session, config, "SI", streamed_steps}, attachments);
  }
};

Welcome welcome_for(const Target& t) {
  const ConfigDocument doc = load_config_file(t.scene.string());
  Welcome w;
  w.config = coupler::participant_config(doc.root, t.role == "fluid" ? "fluid" : "membrane");
  if (t.role == "fluid")
    if (auto image = doc.root["geometry"]["image"].value<std::string>()) {
      std::ifstream in(t.scene.parent_path() / *image, std::ios::binary);
      w.image.assign(std::istreambuf_iterator<char>(in), {});
      w.image_name = *image;
    }
  return w;
}

// HELLO in, WELCOME out (mangled if asked).
void hello_welcome(RawPeer& c, const Target& t, const std::function<void(RawFrames&)>& mangle = {}) {
  const protocol::Message hello = c.expect(MessageType::hello, 15s, "after start (HELLO)");
  if (hello.header.session != 0) throw Fail("HELLO carries session " + std::to_string(hello.header.session) + ", not 0");
  if (hello.header.sequence != 0) throw Fail("HELLO carries sequence " + std::to_string(hello.header.sequence));
  const protocol::Hello h = protocol::read_hello(hello);
  if (h.role != t.role) throw Fail("HELLO names the role '" + h.role + "', expected '" + t.role + "'");
  c.send(welcome_for(t).message(), mangle);
}

// The handshake; returns dt [s] for the STEPs (the fluid's dt_max; 0.1 us for a membrane).
double handshake(RawPeer& c, const Target& t) {
  hello_welcome(c, t);
  const protocol::ConfigAccepted cfg = protocol::read_config(c.expect(MessageType::config, 30s, "after WELCOME"));
  if (t.role == "fluid" && !(cfg.dt_max > 0)) throw Fail("the fluid's CONFIG has no dt_max > 0");
  if (t.role != "fluid" && cfg.node_count <= 0) throw Fail("the membrane's CONFIG has no node_count > 0");
  return cfg.dt_max > 0 ? cfg.dt_max : 1e-7;
}

// One step n -> n+1 as the coupler drives it (docs/protocol.md 4.2), with no other participant:
// a membrane gets zero velocities.
void step(RawPeer& c, const Target& t, std::uint64_t n, double dt) {
  const double time = static_cast<double>(n) * dt;
  c.send(protocol::make_step(n, time, dt));
  if (t.role != "fluid") {
    const protocol::Message pf = c.expect(MessageType::positions_forces, 30s, "after STEP " + std::to_string(n));
    if (pf.header.step != n) throw Fail("POSITIONS_FORCES of step " + std::to_string(pf.header.step) + " for STEP " + std::to_string(n));
    const std::vector<double> u(protocol::read_node_data(pf).positions.size(), 0.0);
    c.send(protocol::make_velocities(n, time, dt, u));
  }
  const protocol::Message done = c.expect(MessageType::step_done, 30s, "after STEP " + std::to_string(n));
  if (done.header.step != n + 1)
    throw Fail("STEP_DONE carries step " + std::to_string(done.header.step) + ", expected " + std::to_string(n + 1));
}

// Streamed steps (docs/protocol.md 4.2.1), confirmed in WELCOME when the HELLO lists them: a
// membrane gets STEP 0 only and answers each VELOCITIES(n) with POSITIONS_FORCES(n+1); a fluid
// answers each POSITIONS_FORCES marked then_step (here without nodes) with VELOCITIES(n) and no
// STEP_DONE. False when the HELLO does not list the capability.
bool streamed_steps(RawPeer& c, const Target& t, std::uint64_t steps) {
  const protocol::Hello hello = protocol::read_hello(c.expect(MessageType::hello, 15s, "after start (HELLO)"));
  const bool announced =
      std::ranges::find(hello.capabilities, protocol::streamed_steps) != hello.capabilities.end();
  c.send(welcome_for(t).message(announced));
  const protocol::ConfigAccepted cfg = protocol::read_config(c.expect(MessageType::config, 30s, "after WELCOME"));
  if (!announced) return false;
  const double dt = cfg.dt_max > 0 ? cfg.dt_max : 1e-7;
  auto expect_step = [](const protocol::Message& m, std::uint64_t n, const std::string& after) {
    if (m.header.step != n)
      throw Fail(std::string(protocol::name(m.type())) + " carries step " + std::to_string(m.header.step) + " " +
                 after + ", expected " + std::to_string(n));
  };
  if (t.role == "fluid") {
    const std::vector<double> none;
    for (std::uint64_t n = 0; n < steps; ++n) {
      const double time = static_cast<double>(n) * dt;
      c.send(protocol::forward_node_data(protocol::make_positions_forces(n, time, dt, none, none), "membrane/0", true));
      const protocol::Message u =
          c.expect(MessageType::velocities, 30s, "after POSITIONS_FORCES " + std::to_string(n) + " (then_step)");
      expect_step(u, n, "after POSITIONS_FORCES " + std::to_string(n));
      if (protocol::read_node_data(u).origin != "membrane/0") throw Fail("VELOCITIES do not echo the origin membrane/0");
    }
    return true;
  }
  c.send(protocol::make_step(0, 0, dt));
  protocol::Message pf = c.expect(MessageType::positions_forces, 30s, "after STEP 0");
  expect_step(pf, 0, "after STEP 0");
  for (std::uint64_t n = 0; n < steps; ++n) {
    const std::vector<double> u(protocol::read_node_data(pf).positions.size(), 0.0);
    c.send(protocol::make_velocities(n, static_cast<double>(n) * dt, dt, u, t.role));
    pf = c.expect(MessageType::positions_forces, 30s, "after VELOCITIES " + std::to_string(n) + " (streamed steps)");
    expect_step(pf, n + 1, "after VELOCITIES " + std::to_string(n));
  }
  return true;
}

void bye(RawPeer& c, Program& p) {
  c.send(protocol::make_bye("conformance case over"));
  c.expect(MessageType::bye, 10s, "after the coupler's BYE");
  expect_exit(p, true, 10s, "BYE");
}

// After a refusal the participant still runs; the coupler's ABORT ends it, non-zero, naming it.
void abort_ends_it(RawPeer& c, Program& p) {
  if (p.wait(0ms)) throw Fail("the program exited after the faulty message instead of answering ERROR and waiting");
  // A frame refused before its sequence number was read leaves the receiver expecting that
  // number, so the ABORT may be refused as out_of_order; the receiver then continues after it
  // (docs/protocol.md section 5) and takes the next ABORT.
  c.send(protocol::make_abort({"coupler", "conformance case over"}));
  if (auto in = c.receive(2000ms); in && in->message && in->message->type() == MessageType::error &&
                                   protocol::read_error(*in->message).fault == "out_of_order")
    c.send(protocol::make_abort({"coupler", "conformance case over"}));
  expect_exit(p, false, 10s, "ABORT");
  expect_output_names(p, {"coupler"});
}

// The exchange interval (docs/protocol.md 4.2.2, 1.2): a participant whose HELLO lists the capability
// gets exchange_interval = 3 in WELCOME and must take STEP with dt = 3 x its dt_max (answering
// STEP_DONE at t = 3 dt_max) and refuse a STEP with its plain dt_max (ERROR bad_value); one that does
// not list it must refuse the WELCOME (ERROR bad_value) and exit non-zero.
void exchange_interval(Setup& s, const Target& t) {
  RawPeer& c = s.coupler;
  const protocol::Hello hello = protocol::read_hello(c.expect(MessageType::hello, 15s, "after start (HELLO)"));
  const bool announced =
      std::ranges::find(hello.capabilities, protocol::exchange_interval) != hello.capabilities.end();
  protocol::Message w = welcome_for(t).message();
  w.map.set_integer("exchange_interval", 3);
  c.send(w);
  if (!announced) {
    const protocol::ErrorReport r =
        protocol::read_error(c.expect(MessageType::error, 15s, "after a WELCOME granting an unlisted exchange_interval"));
    if (r.fault != "bad_value") throw Fail("ERROR names the fault '" + r.fault + "', not bad_value");
    if (r.got.find("exchange_interval") == std::string::npos) throw Fail("ERROR does not name exchange_interval: " + r.got);
    expect_exit(s.program, false, 10s, "a refused WELCOME");
    return;
  }
  const protocol::ConfigAccepted cfg = protocol::read_config(c.expect(MessageType::config, 30s, "after WELCOME"));
  const double dt = cfg.dt_max > 0 ? cfg.dt_max : 1e-7;
  step(c, t, 0, 3 * dt);
  c.send(protocol::make_step(1, 3 * dt, dt));
  const protocol::ErrorReport r =
      protocol::read_error(c.expect(MessageType::error, 15s, "after a STEP of dt_max instead of 3 dt_max"));
  if (r.fault != "bad_value") throw Fail("ERROR names the fault '" + r.fault + "', not bad_value");
  abort_ends_it(c, s.program);
}

// A well-formed STEP, mangled, must be answered with ERROR naming its fault.
Case refused(const Malformed& frame) {
  return [frame](const Target& t) {
    Setup s(t);
    const double dt = handshake(s.coupler, t);
    send_malformed(s.coupler, protocol::make_step(0, 0, dt), frame);
    abort_ends_it(s.coupler, s.program);
    return true;
  };
}

// The coupler dies (SIGKILL) or freezes (SIGSTOP) after the first STEP.
Case peer_lost(int sig) {
  return [sig](const Target& t) {
    ForkedPeer coupler([&](const std::function<void()>& reached) {
      zmq::context_t ctx;
      RawPeer c = RawPeer::router(ctx, endpoint_of(t), session, t.role);
      const double dt = handshake(c, t);
      c.send(protocol::make_step(0, 0, dt));
      reached();
      for (;;) (void)c.receive(1000ms);
    });
    Program p(argv_of(t, endpoint_of(t)), t.work / "program.log");
    if (!coupler.wait_reached(45s)) throw Fail("the handshake with the played coupler did not complete");
    lose_peer(coupler, sig, p, "its coupler", {"coupler"});
    return true;
  };
}

// A WELCOME the participant must refuse (docs/protocol.md 4.1, 4.3 "Names", 5): ERROR `fault`
// whose reason names `words`, no CONFIG, and an exit non-zero within 10 s.
void welcome_refused(const Target& t, const Welcome& w, const std::function<void(RawFrames&)>& mangle,
                     const std::string& fault, const std::vector<std::string>& words) {
  Setup s(t);
  s.coupler.expect(MessageType::hello, 15s, "after start (HELLO)");
  s.coupler.send(w.message(), mangle);
  expect_error_naming(s.coupler, fault, words, 10s);
  if (auto in = s.coupler.receive(500ms); in && in->message && in->message->type() == MessageType::config)
    throw Fail("CONFIG followed the ERROR: the WELCOME was accepted");
  expect_exit(s.program, false, 10s, "a WELCOME it refused");
}

// A number the participant must refuse where it enters (docs/protocol.md 6.1): how to send it,
// and the words the ERROR's reason must hold (the field and its index).
struct BadNumber {
  std::string what;
  std::function<void(RawPeer&, const Target&, double dt)> send;
  std::string fault;
  std::vector<std::string> words;
};

// A membrane's STEP 0 answered: its POSITIONS_FORCES, whose node count sizes the VELOCITIES.
std::size_t membrane_nodes(RawPeer& c, double dt) {
  c.send(protocol::make_step(0, 0, dt));
  return protocol::read_node_data(c.expect(MessageType::positions_forces, 30s, "after STEP 0")).positions.size() / 3;
}

// VELOCITIES to a membrane: `nodes` nodes of zero velocity, value v at flat index 4 (node 1, y).
BadNumber bad_velocities(std::string what, double v, double dt_factor = 1, double time = 0, long extra_nodes = 0,
                         std::string fault = "bad_value", std::vector<std::string> words = {"velocities[4]"}) {
  return {what,
          [=](RawPeer& c, const Target&, double dt) {
            const std::size_t n = membrane_nodes(c, dt);
            std::vector<double> u(3 * static_cast<std::size_t>(static_cast<long>(n) + extra_nodes), 0.0);
            if (u.size() > 4) u[4] = v;
            c.send(protocol::make_velocities(0, time, dt * dt_factor, u, "membrane/0"));
          },
          fault, words};
}

// POSITIONS_FORCES to a fluid, forwarded from membrane/0: two nodes inside the domain's corner
// region, forces of 1 pN, value `v` put into `field` at flat index 4.
BadNumber bad_nodes(std::string what, std::string field, double v, double time = 0, long forces_extra = 0,
                    std::string fault = "bad_value", std::vector<std::string> words = {}) {
  if (words.empty()) words = {field + "[4]"};
  return {what,
          [=](RawPeer& c, const Target&, double dt) {
            std::vector<double> x{2e-6, 2e-6, 2e-6, 3e-6, 2e-6, 2e-6};
            std::vector<double> f(static_cast<std::size_t>(6 + 3 * forces_extra), 1e-12);
            if (f.size() > 4) (field == "positions" ? x : f)[4] = v;
            protocol::Message m = protocol::make_positions_forces(0, time, dt, x, x);
            m.fields[1] = protocol::Field::borrow("forces", "N", 3, f);  // maybe of another length
            c.send(protocol::forward_node_data(m, "membrane/0"));
          },
          fault, words};
}

BadNumber bad_step(std::string what, double dt_factor, double dt_offset = 0) {
  return {what, [=](RawPeer& c, const Target&, double dt) { c.send(protocol::make_step(0, 0, dt * dt_factor + dt_offset)); },
          "bad_value", {"dt"}};
}

// Each bad number in a fresh run: ERROR naming it, then the coupler's ABORT ends the program.
Case refused_numbers(std::vector<BadNumber> fluid, std::vector<BadNumber> membrane) {
  return [fluid, membrane](const Target& t) {
    for (const BadNumber& b : t.role == "fluid" ? fluid : membrane) {
      try {
        Setup s(t);
        const double dt = handshake(s.coupler, t);
        b.send(s.coupler, t, dt);
        expect_error_naming(s.coupler, b.fault, b.words, 10s);
        abort_ends_it(s.coupler, s.program);
      } catch (const Fail& f) {
        throw Fail(b.what + ": " + f.what());
      }
    }
    return true;
  };
}

}  // namespace

std::vector<NamedCase> participant_cases() {
  std::vector<NamedCase> cases = {
      {"handshake-ok",
       [](const Target& t) {
         Setup s(t);
         handshake(s.coupler, t);
         bye(s.coupler, s.program);
         return true;
       }},
      {"version-major-refused",
       [](const Target& t) {
         Setup s(t);
         hello_welcome(s.coupler, t, as_protocol_2_0);
         expect_exit(s.program, false, 10s, "a WELCOME of protocol 2.0");
         expect_output_names(s.program, {"2.0"});
         return true;
       }},
      {"version-minor-accepted",
       [](const Target& t) {
         Setup s(t);
         hello_welcome(s.coupler, t, as_protocol_1_9);
         s.coupler.expect(MessageType::config, 30s, "after a WELCOME of protocol 1.9");
         bye(s.coupler, s.program);
         return true;
       }},
      {"streamed-steps",
       [](const Target& t) {
         Setup s(t);
         const bool applies = streamed_steps(s.coupler, t, 3);
         bye(s.coupler, s.program);
         return applies;
       }},
      {"exchange-interval",
       [](const Target& t) {
         Setup s(t);
         exchange_interval(s, t);
         return true;
       }},
  };
  append(cases, failure_cases(refused, peer_lost, session + 1, 7));
  append(cases, {
      {"peer-never-connects",
       [](const Target& t) {
         auto argv = argv_of(t, endpoint_of(t));
         argv.insert(argv.end(), {"--connect-timeout", "3"});
         Program p(argv, t.work / "program.log");
         expect_exit(p, false, 13s, "3 s without a coupler (--connect-timeout 3)");
         expect_output_names(p, {"coupler"});
         return true;
       }},
      {"abort-propagation",
       [](const Target& t) {
         Setup s(t);
         const double dt = handshake(s.coupler, t);
         step(s.coupler, t, 0, dt);
         const std::string origin = t.role == "fluid" ? "membrane/0" : "fluid";
         s.coupler.send(protocol::make_abort({origin, "conformance: the other participant diverged"}));
         expect_exit(s.program, false, 10s, "an ABORT from " + origin);
         expect_output_names(s.program, {origin});
         return true;
       }},
      {"clean-bye",
       [](const Target& t) {
         Setup s(t);
         const double dt = handshake(s.coupler, t);
         for (std::uint64_t n = 0; n < 3; ++n) step(s.coupler, t, n, dt);
         bye(s.coupler, s.program);
         return true;
       }},
      // The program gets its key pair with --curve-key FILE (public key in FILE.pub) and the
      // coupler's public key with --server-key. Given the key of another coupler, it must not
      // get through the CURVE handshake (no HELLO arrives) and exit naming the coupler; given
      // the right one, it runs to a clean end over the encrypted connection.
      {"curve-unknown-key-refused",
       [](const Target& t) {
         const transport::CurveKeyPair coupler = transport::generate_curve_keypair();
         const transport::CurveKeyPair other = transport::generate_curve_keypair();
         const transport::CurveKeyPair own = transport::generate_curve_keypair();
         const fs::path key = t.work / "participant.key";
         transport::write_key_file(key.string(), own.secret_key, "participant secret key");
         transport::write_key_file(key.string() + ".pub", own.public_key, "participant public key");
         transport::write_key_file((t.work / "coupler.key.pub").string(), coupler.public_key, "coupler public key");
         transport::write_key_file((t.work / "other.key.pub").string(), other.public_key, "another coupler's key");
         zmq::context_t ctx;
         RawPeer c = RawPeer::router(ctx, endpoint_of(t), session, t.role, coupler);
         auto argv = argv_of(t, endpoint_of(t));
         argv.insert(argv.end(), {"--curve-key", key.string(), "--connect-timeout", "3"});
         {
           auto wrong = argv;
           wrong.insert(wrong.end(), {"--server-key", (t.work / "other.key.pub").string()});
           Program p(wrong, t.work / "program.log");
           if (auto in = c.receive(2000ms))
             throw Fail("a HELLO came through although the program was given another coupler's public key");
           expect_exit(p, false, 13s, "a coupler whose public key is not the one given (--connect-timeout 3)");
           expect_output_names(p, {"coupler"});
         }
         argv.insert(argv.end(), {"--server-key", (t.work / "coupler.key.pub").string()});
         Program p(argv, t.work / "program.log");
         handshake(c, t);
         bye(c, p);
         return true;
       }},
  });
  // Issue 12: names and numbers are checked where they enter (docs/protocol.md 4.1, 4.3, 5, 6.1).
  // Mutations of plexus's participants watched failing (applied, rebuilt, run, reverted):
  //   traversal-names   the attachment-name check of Participant::check_welcome dropped (the program
  //                     then exits on io::inside's error without an ERROR)
  //   unknown-section   the section check of check_welcome dropped (CONFIG follows); the parse-error
  //                     catch dropped (exit without ERROR)
  //   session-zero      the session-0 check of check_welcome dropped (CONFIG follows)
  //   non-finite-data   fluid: the forces finiteness check, the position range check ("a membrane node
  //                     left the fluid" ABORT instead), the STEP dt check each dropped; membrane: the
  //                     velocity check, the |u| dt <= dx bound, the dt check each dropped (STEP_DONE follows)
  //   long-node-array   the membrane's length check dropped (STEP_DONE follows)
  //   short-node-array  the fluid's DecodeError catch in spread() dropped (ABORT, not ERROR, as before)
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  append(cases, {
      {"traversal-names",
       [](const Target& t) {
         const std::string escape = "plexus-conform-escape-" + std::to_string(::getpid()) + ".png";
         const fs::path absolute = t.work / "absolute.png";
         for (const std::string& name : {"../" + escape, "../../" + escape, absolute.string(), std::string("a//b.png")}) {
           Welcome w = welcome_for(t);
           w.image_name = name;
           w.image = {'P', 'N', 'G'};
           try {
             welcome_refused(t, w, {}, "bad_value", {"attachment"});
           } catch (const Fail& f) {
             throw Fail("attachment '" + name + "': " + f.what());
           }
           for (const fs::path& p : {fs::temp_directory_path() / escape, absolute})
             if (fs::exists(p)) throw Fail("the attachment '" + name + "' was written to " + p.string());
         }
         return true;
       }},
      // A reference mesh (docs/protocol.md 4.1.2) that is malformed, or that is not the cell its
      // config describes, is refused naming the attachment. Only for a membrane that adopts the
      // meshes (a 1.1 reader ignores them and fails this case); SKIP for the fluid. Watched failing
      // with plexus-membrane's adopt_reference_meshes call dropped (CONFIG follows).
      {"bad-reference-mesh",
       [](const Target& t) {
         if (t.role == "fluid") return false;
         const std::string header =
             "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
             "element face 4\nproperty list uchar int vertex_indices\nend_header\n";
         const std::string tetra = header + "0 0 0\n1e-06 0 0\n0 1e-06 0\n0 0 1e-06\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
         for (const auto& [what, text] : std::vector<std::pair<std::string, std::string>>{
                  {"truncated", header + "0 0 0\n1e-06 0"}, {"another cell (a tetrahedron)", tetra}}) {
           Welcome w = welcome_for(t);
           w.image_name = "reference_meshes/cell_0.ply";
           w.image.assign(text.begin(), text.end());
           try {
             welcome_refused(t, w, {}, "bad_value", {"reference_meshes/cell_0.ply"});
           } catch (const Fail& f) {
             throw Fail(what + " mesh: " + f.what());
           }
         }
         return true;
       }},
      {"unknown-section",
       [](const Target& t) {
         Welcome w = welcome_for(t);
         w.config += "\n[fluid2]\nviscosity = \"1 mPa*s\"\n";
         welcome_refused(t, w, {}, "bad_config", {"[fluid2]"});
         w.config = "this is [not TOML";  // no solver can read it: refused the same way
         welcome_refused(t, w, {}, "bad_config", {"WELCOME config"});
         return true;
       }},
      // The refusal carries session 0 (the participant adopted no session), which the played
      // coupler's channel refuses in turn: either way it must be an ERROR wrong_session.
      {"session-zero",
       [](const Target& t) {
         Setup s(t);
         s.coupler.expect(MessageType::hello, 15s, "after start (HELLO)");
         s.coupler.send(welcome_for(t).message(), [](RawFrames& f) { put_u64(f, session_at, 0); });
         const auto in = s.coupler.receive(10s);
         if (!in) throw Fail("no answer within 10 s to a WELCOME of session 0");
         const bool error_wrong_session =
             in->message ? in->message->type() == MessageType::error &&
                               protocol::read_error(*in->message).fault == "wrong_session"
                         : in->refusal.find("ERROR") != std::string::npos && in->refusal.find("got session 0") != std::string::npos;
         if (!error_wrong_session)
           throw Fail("a WELCOME of session 0 was answered with " +
                      (in->message ? std::string(protocol::name(in->message->type())) : in->refusal) +
                      ", not ERROR wrong_session");
         expect_exit(s.program, false, 10s, "a WELCOME of session 0");
         expect_output_names(s.program, {"session 0"});
         return true;
       }},
      {"non-finite-data",
       refused_numbers({bad_nodes("NaN force", "forces", nan), bad_nodes("infinite position", "positions", inf),
                        bad_nodes("position 1e300 m", "positions", 1e300),
                        bad_nodes("NaN time", "forces", 1e-12, nan, 0, "bad_value", {"time"}),
                        bad_step("NaN dt", nan), bad_step("negative dt", -1), bad_step("zero dt", 0),
                        bad_step("denormal dt", 0, 5e-324)},
                       {bad_velocities("NaN velocity", nan), bad_velocities("infinite velocity", inf),
                        bad_velocities("velocity 1e300 m/s", 1e300),
                        bad_velocities("NaN dt", 0, nan, 0, 0, "bad_value", {"dt"}),
                        bad_velocities("negative dt", 0, -1, 0, 0, "bad_value", {"dt"}),
                        bad_velocities("zero dt", 0, 0, 0, 0, "bad_value", {"dt"}),
                        bad_velocities("NaN time", 0, 1, nan, 0, "bad_value", {"time"})})},
      {"short-node-array",
       refused_numbers({bad_nodes("one force fewer than positions", "forces", 1e-12, 0, -1, "field_mismatch", {"forces"})},
                       {bad_velocities("one velocity fewer than nodes", 0, 1, 0, -1, "field_mismatch", {"velocities"})})},
      {"long-node-array",
       refused_numbers({bad_nodes("one force more than positions", "forces", 1e-12, 0, 1, "field_mismatch", {"forces"})},
                       {bad_velocities("one velocity more than nodes", 0, 1, 0, 1, "field_mismatch", {"velocities"})})},
  });
  return cases;
}

}  // namespace plexus::conform
