// The tool plays the fluid participant (a DEALER with routing id "fluid") against a coupler
// program started as
//   PROGRAM --scene <work>/scene.toml --out <work>/run --endpoint ipc://<work>/coupler.sock
// on a fluid-only scene of 3 steps with short timeouts that the tool writes itself.
#include <signal.h>

#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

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
// max_frame: the coupler refuses frames above 1 MiB (docs/protocol.md 3.5); a coupler that
// does not know the key applies a limit of its own.
// `extra`: more sections after [coupling] (e.g. [checkpoint]).
void write_scene(const Target& t, const std::string& coupling, const std::string& extra = "") {
  std::ofstream(t.work / "scene.toml") << "[scene]\nname = \"conformance\"\n"
                                       << "[fluid]\nviscosity = \"1.2 mPa*s\"\n"
                                       << "[time]\nsteps = " << steps << "\n"
                                       << "[coupling]\nstep_timeout = \"5 s\"\nconnect_timeout = \"4 s\"\n"
                                       << "heartbeat = \"1 s\"\nmax_frame = \"1 MiB\"\n" << coupling << extra;
}

Program start(const Target& t, const std::string& coupling = "") {
  write_scene(t, coupling);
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
  explicit Setup(const Target& t, const std::string& coupling = "")
      : coupler(start(t, coupling)), fluid(RawPeer::dealer(ctx, endpoint_of(t), "fluid")) {}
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

// Answers STEP n with STEP_DONE n+1 until BYE, checking step numbers and times t_n = n dt
// (dt the coupling step: the fluid's dt_max times the exchange interval).
void serve_to_bye(RawPeer& f, std::uint64_t from, double step_dt = dt) {
  for (std::uint64_t n = from; n < steps; ++n) {
    const protocol::Message s = f.expect(MessageType::step, 10s, "for step " + std::to_string(n));
    if (s.header.step != n) throw Fail("STEP carries step " + std::to_string(s.header.step) + ", expected " + std::to_string(n));
    if (s.header.time != static_cast<double>(n) * step_dt || s.header.dt != step_dt)
      throw Fail("STEP " + std::to_string(n) + " has t = " + std::to_string(s.header.time) + " s, dt = " +
                 std::to_string(s.header.dt) + " s; expected t = n dt with dt = " + std::to_string(step_dt) +
                 " s (the fluid's dt_max times the exchange interval)");
    f.send(protocol::make_step_done(n + 1, static_cast<double>(n + 1) * step_dt));
  }
  f.expect(MessageType::bye, 10s, "after the last STEP_DONE");
  f.send(protocol::make_bye("done"));
}

// Answers STEP with STEP_DONE and CHECKPOINT with a file of its own (`fluid.bin`, bytes that are not
// HDF5: the coupler checksums what CHECKPOINT_DONE lists, docs/protocol.md 4.3) until BYE.
void serve_with_checkpoints(RawPeer& f) {
  for (;;) {
    const auto in = f.receive(10s);
    if (!in || !in->message)
      throw Fail(in ? "a message the tool refused (" + in->refusal + ") where STEP, CHECKPOINT or BYE was due"
                    : "no STEP, CHECKPOINT or BYE within 10 s");
    const protocol::Message& m = *in->message;
    if (m.type() == MessageType::step) {
      f.send(protocol::make_step_done(m.header.step + 1, static_cast<double>(m.header.step + 1) * dt));
    } else if (m.type() == MessageType::checkpoint) {
      const std::filesystem::path dir = protocol::read_directory(m);
      std::ofstream(dir / "fluid.bin") << "conformance fluid state at step " << m.header.step << "\n";
      f.send(protocol::make_checkpoint_done(m.header.step, {"fluid.bin"}));
    } else if (m.type() == MessageType::bye) {
      f.send(protocol::make_bye("done"));
      return;
    } else {
      throw Fail(std::string("got ") + std::string(protocol::name(m.type())) + " where STEP, CHECKPOINT or BYE was due");
    }
  }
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


// What the played fluid received, one line per message without the session (random per run):
// type, step and the bits of t and dt, and the map's text values. Two runs of the scene that
// were not disturbed give the same lines.
std::string transcript_line(const protocol::Message& m) {
  std::ostringstream line;
  line << protocol::name(m.type()) << " step " << m.header.step << " t " << std::hexfloat << m.header.time << " dt "
       << m.header.dt;
  for (const auto& [key, value] : m.map.entries())
    if (key != "run_directory" && key != "directory")
      if (auto* text = std::get_if<std::string>(&value)) line << " " << key << "=" << *text;
  return line.str();
}

// The played fluid's whole run, from HELLO to the coupler's exit; `during(n, session, pid)` acts
// before the fluid answers STEP n (a stranger's turn, who may know the session; pid: the coupler's,
// to read its memory). It must be quick: the coupler's step_timeout is 5 s. Returns what the fluid
// received.
using During = std::function<void(std::uint64_t step, std::uint64_t session, pid_t coupler)>;
std::vector<std::string> play_run(const Target& t, const During& during = {}) {
  Setup s(t);
  std::vector<std::string> got;
  s.fluid.send(hello());
  got.push_back(transcript_line(s.fluid.expect(MessageType::welcome, 15s, "after HELLO")));
  s.fluid.send(config());
  for (std::uint64_t n = 0; n < steps; ++n) {
    const protocol::Message step = s.fluid.expect(MessageType::step, 10s, "for step " + std::to_string(n));
    got.push_back(transcript_line(step));
    if (during) during(n, s.fluid.session(), s.coupler.pid());
    s.fluid.send(protocol::make_step_done(n + 1, static_cast<double>(n + 1) * dt));
  }
  got.push_back(transcript_line(s.fluid.expect(MessageType::bye, 10s, "after the last STEP_DONE")));
  s.fluid.send(protocol::make_bye("done"));
  expect_exit(s.coupler, true, 10s, "the end of a run with a stranger");
  if (!std::filesystem::exists(t.work / "run" / "summary.txt")) throw Fail("no summary.txt after the run");
  return got;
}

// The run of `play_run(t, during)` must be the undisturbed one, message for message.
void expect_undisturbed(const Target& t, const During& during, const std::string& stranger) {
  Target quiet = t;
  quiet.work = t.work / "undisturbed";
  std::filesystem::create_directories(quiet.work);
  const auto reference = play_run(quiet);
  const auto disturbed = play_run(t, during);
  if (disturbed != reference) {
    std::string diff;
    for (std::size_t i = 0; i < std::max(reference.size(), disturbed.size()); ++i) {
      const std::string a = i < reference.size() ? reference[i] : "(none)";
      const std::string b = i < disturbed.size() ? disturbed[i] : "(none)";
      if (a != b) diff += "; message " + std::to_string(i) + ": undisturbed '" + a + "', with " + stranger + " '" + b + "'";
    }
    throw Fail("the run with " + stranger + " differs from the undisturbed one" + diff);
  }
}

// A socket of a stranger: a DEALER (routing id `id`) that never blocks and never waits for
// anything; what it sends over a dropped connection is lost, as a stranger's should be.
struct Stranger {
  zmq::socket_t socket;
  Stranger(zmq::context_t& ctx, const Target& t, const std::string& id) : socket(ctx, zmq::socket_type::dealer) {
    socket.set(zmq::sockopt::routing_id, id);
    socket.set(zmq::sockopt::linger, 0);
    socket.set(zmq::sockopt::sndhwm, 100000);
    socket.set(zmq::sockopt::reconnect_ivl, -1);  // once dropped, it stays away
    socket.connect(endpoint_of(t));
    std::this_thread::sleep_for(100ms);  // connected before it sends
  }
  // `m` with this session and sequence, as a stranger who read them in a log would send it.
  void send(const protocol::Message& m, std::uint64_t session = 0, std::uint64_t sequence = 0) {
    protocol::Message stamped = m;
    stamped.header.session = session;
    stamped.header.sequence = sequence;
    const protocol::Frames f = protocol::encode(stamped);
    std::vector<std::span<const std::byte>> frames;
    for (std::size_t i = 0; i < f.count(); ++i) frames.push_back(f.frame(i));
    send_raw(frames);
  }
  void send_raw(const std::vector<std::span<const std::byte>>& frames) {
    for (std::size_t i = 0; i < frames.size(); ++i)
      (void)socket.send(zmq::buffer(frames[i].data(), frames[i].size()),
                        (i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none) |
                            zmq::send_flags::dontwait);
  }
  // The ERRORs it was answered with so far.
  std::size_t errors() {
    std::size_t n = 0;
    zmq::message_t part;
    while (socket.recv(part, zmq::recv_flags::dontwait))
      if (!part.more()) ++n;
    return n;
  }
};

// The coupler's peak resident memory (VmHWM), in bytes; 0 where /proc does not tell.
std::size_t peak_memory(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  std::size_t kb = 0;
  while (in >> key)
    if (key == "VmHWM:" && in >> kb) return kb * 1024;
  return 0;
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
      // exchange_interval = 4 in the scene (docs/protocol.md 4.2.2): a fluid listing the capability is
      // granted it in WELCOME and stepped by 4 dt_max; one that does not list it gets no key and dt_max.
      {"exchange-interval",
       [](const Target& t) {
         for (const bool listed : {true, false}) {
           Setup s(t, "exchange_interval = 4\n");
           std::vector<std::string> caps{"output", "checkpoint"};
           if (listed) caps.emplace_back(protocol::exchange_interval);
           s.fluid.send(protocol::make_hello({"fluid", "plexus-conform", caps}));
           const protocol::Message w = s.fluid.expect(MessageType::welcome, 15s, "after HELLO");
           const std::int64_t k = protocol::read_welcome(w).exchange_interval;
           if (k != (listed ? 4 : 1))
             throw Fail("WELCOME grants exchange_interval = " + std::to_string(k) + " to a fluid that " +
                        (listed ? "lists the capability (scene: 4)" : "does not list it (must be absent, 1)"));
           s.fluid.send(config());
           serve_to_bye(s.fluid, 0, listed ? 4 * dt : dt);
           expect_exit(s.coupler, true, 10s, "the end of the run");
           std::filesystem::remove_all(t.work / "run");
         }
         return true;
       }},
      // A run with a checkpoint at every step; then one byte of the participant's file in the latest
      // checkpoint changed, and the coupler restarted with --restart: it must refuse before it
      // welcomes anyone, exit non-zero and name the file (docs/protocol.md 4.4: the manifest's
      // SHA-256 of every file). The intact checkpoint is restarted from first: its WELCOME carries
      // the checkpoint directory as `restart`.
      {"tampered-checkpoint",
       [](const Target& t) {
         write_scene(t, "", "[checkpoint]\nevery = 1\n");
         {
           Program coupler({t.program.string(), "--scene", (t.work / "scene.toml").string(), "--out",
                            (t.work / "run").string(), "--endpoint", endpoint_of(t)},
                           t.work / "program.log");
           zmq::context_t ctx;
           RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
           handshake(f);
           serve_with_checkpoints(f);
           expect_exit(coupler, true, 10s, "the end of a run with checkpoints");
         }
         std::string latest;
         std::ifstream(t.work / "run" / "checkpoints" / "latest") >> latest;
         if (latest.empty()) throw Fail("the coupler wrote no checkpoints/latest after a run with [checkpoint] every = 1");
         const std::filesystem::path file = t.work / "run" / "checkpoints" / latest / "fluid.bin";
         if (!std::filesystem::exists(file)) throw Fail("the latest checkpoint " + latest + " lacks the fluid's fluid.bin");
         auto restart = [&](const std::string& log) {
           return std::make_unique<Program>(
               std::vector<std::string>{t.program.string(), "--scene", (t.work / "scene.toml").string(), "--out",
                                        (t.work / "run").string(), "--endpoint", endpoint_of(t), "--restart"},
               t.work / log);
         };
         {
           auto coupler = restart("intact.log");
           zmq::context_t ctx;
           RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
           f.send(hello());
           const protocol::Message w = f.expect(MessageType::welcome, 15s, "after HELLO to a coupler restarted intact");
           if (w.map.text("restart").value_or("").find(latest) == std::string::npos)
             throw Fail("the WELCOME of a restart does not name the checkpoint " + latest + " as `restart`");
         }
         {
           std::fstream io(file, std::ios::in | std::ios::out | std::ios::binary);
           io.seekp(0);
           io.put('C');  // "conformance ..." -> "Conformance ..."
         }
         auto coupler = restart("tampered.log");
         zmq::context_t ctx;
         RawPeer f = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
         f.send(hello());
         if (auto in = f.receive(3000ms); in && in->message && in->message->type() == MessageType::welcome)
           throw Fail("the coupler welcomed a participant to a restart from a checkpoint whose fluid.bin was changed");
         expect_exit(*coupler, false, 10s, "a restart from a tampered checkpoint");
         expect_output_names(*coupler, {"fluid.bin"});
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
      // A participant of protocol 1.1 (every header and the HELLO's map say 1.1, no capability of
      // 1.2) runs a whole scene against a 1.2 coupler (docs/protocol.md 7). Fails against a coupler
      // that refuses a minor other than its own (e.g. codec.cpp's decode_header comparing h.minor
      // with version_minor) or that drives it with streamed steps it did not ask for.
      {"minor-1.1-peer",
       [](const Target& t) {
         Setup s(t);
         protocol::Message h = protocol::make_hello({"fluid", "plexus-conform 1.1", {"output", "checkpoint"}});
         h.map.set_integer("protocol_minor", 1);
         s.fluid.send(h, as_protocol_1_1);
         const protocol::Message w = s.fluid.expect(MessageType::welcome, 15s, "after a HELLO of protocol 1.1");
         if (protocol::read_welcome(w).streamed_steps)
           throw Fail("WELCOME confirms streamed steps that the 1.1 HELLO did not list");
         s.fluid.send(config(), as_protocol_1_1);
         for (std::uint64_t n = 0; n < steps; ++n) {
           const protocol::Message st = s.fluid.expect(MessageType::step, 10s, "for step " + std::to_string(n));
           if (st.header.step != n) throw Fail("STEP carries step " + std::to_string(st.header.step));
           s.fluid.send(protocol::make_step_done(n + 1, static_cast<double>(n + 1) * dt), as_protocol_1_1);
         }
         s.fluid.expect(MessageType::bye, 10s, "after the last STEP_DONE");
         s.fluid.send(protocol::make_bye("done"), as_protocol_1_1);
         expect_exit(s.coupler, true, 10s, "the end of a run with a 1.1 fluid");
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
  // docs/protocol.md 4.1.1: strangers. None of these may end, slow down or change the run.
  append(cases, {
      // Watched failing (this session) against plexus-coupler with `if (!from_participant(*event))`
      // in StepLoop::wait_for made `if (false)`: "got ABORT where STEP was due ... intruder at step 1".
      {"stranger-during-live-run",
       [](const Target& t) {
         zmq::context_t ctx;
         std::unique_ptr<Stranger> s1, s2;
         expect_undisturbed(
             t,
             [&](std::uint64_t n, std::uint64_t session, pid_t) {
               if (n != 1) return;
               // It knows the session (it read a log) and speaks with routing ids of its own and
               // one of the scene's roles it does not hold.
               s1 = std::make_unique<Stranger>(ctx, t, "intruder");
               s2 = std::make_unique<Stranger>(ctx, t, std::string("\x01\xff\x7f" "bin", 6));
               const std::byte junk[] = {std::byte{'G'}, std::byte{'E'}, std::byte{'T'}, std::byte{0}};
               s1->send_raw({std::span<const std::byte>(junk)});
               s1->send(protocol::make_hello({"membrane/0", "intruder", {}}));
               s1->send(protocol::make_hello({"fluid", "intruder", {}}), 0, 1);
               s1->send(config(), session, 2);
               s1->send(protocol::make_step_done(n + 1, static_cast<double>(n + 1) * dt), session, 3);
               s2->send(protocol::make_abort({"fluid", "forged: the fluid diverged"}), session, 0);
               s2->send(protocol::make_error({"fluid", "coupler", "bad_map", "STEP", "x", "y", "forged"}), session, 1);
               s2->send(protocol::make_bye("forged"), session, 2);
               std::this_thread::sleep_for(300ms);
               s1.reset();  // and they leave
               s2.reset();
               std::this_thread::sleep_for(300ms);
             },
             "a stranger during the run");
         return true;
       }},
      // Watched failing (this session) with the ABORT's origin key as the fault's origin in wait_for.
      {"forged-abort-origin",
       [](const Target& t) {
         Setup s(t);
         to_first_step(s.fluid);
         s.fluid.send(protocol::make_abort({"membrane/0", "conformance: forged origin"}));
         const protocol::Abort a = protocol::read_abort(s.fluid.expect(MessageType::abort, 10s, "after the fluid's ABORT"));
         if (a.origin != "fluid")
           throw Fail("the coupler's ABORT names '" + a.origin + "', the origin key of the message, not its sender fluid");
         expect_exit(s.coupler, false, 10s, "an ABORT from the fluid naming another origin");
         expect_output_names(s.coupler, {"fluid", "forged origin"});
         if (s.coupler.output().find("membrane/0 at step") != std::string::npos)
           throw Fail("the coupler blames membrane/0, named only in the ABORT's origin key");
         return true;
       }},
      // Watched failing (this session) with protocol::read_abort(m).reason back in wait_for (the
      // coupler's ABORT then names 'coupler').
      {"abort-missing-keys",
       [](const Target& t) {
         Setup s(t);
         to_first_step(s.fluid);
         protocol::Message bare;
         bare.header.type = MessageType::abort;  // no origin, no reason
         s.fluid.send(bare);
         const protocol::Abort a = protocol::read_abort(s.fluid.expect(MessageType::abort, 10s, "after an ABORT without keys"));
         if (a.origin != "fluid") throw Fail("the coupler's ABORT names '" + a.origin + "', not the sender fluid");
         expect_exit(s.coupler, false, 10s, "an ABORT without keys");
         expect_output_names(s.coupler, {"fluid"});
         return true;
       }},
      // Watched failing (this session) with `if (!from_participant(*event))` in StepLoop::handshake
      // made `if (false)` ("the coupler exited (1)").
      {"config-without-welcome",
       [](const Target& t) {
         Program coupler = start(t);  // the played fluid connects only after the strangers left
         for (int i = 0; i < 200 && !std::filesystem::exists(t.work / "coupler.sock"); ++i)
           std::this_thread::sleep_for(50ms);  // bound: a stranger does not reconnect
         zmq::context_t ctx;
         {
           // A connection with routing id "fluid" that never said HELLO, with a guessed session,
           // and one refused at HELLO that sends CONFIG anyway.
           Stranger early(ctx, t, "fluid");
           early.send(config(), 12345, 0);
           Stranger refused(ctx, t, "membrane/5");
           refused.send(protocol::make_hello({"membrane/5", "intruder", {}}));
           refused.send(config(), 12345, 1);
           std::this_thread::sleep_for(500ms);
           if (auto status = coupler.wait(0ms)) throw Fail("the coupler exited (" + std::to_string(*status) + ")");
           if (early.errors() == 0) throw Fail("CONFIG before WELCOME got no ERROR");
         }
         std::this_thread::sleep_for(300ms);  // the stranger "fluid" has left: the id is free
         RawPeer fluid = RawPeer::dealer(ctx, endpoint_of(t), "fluid");
         handshake(fluid);
         runs_to_end(fluid, coupler, "the end of the run after strangers sent CONFIG");
         return true;
       }},
      // Watched failing (this session) without ZMQ_MAXMSGSIZE on the router (peak 76 MiB).
      {"oversized-peer",
       [](const Target& t) {
         zmq::context_t ctx;
         std::size_t peak = 0;
         // A STEP_DONE header, then a frame of 64 MiB (64 times the scene's max_frame), made
         // before the run so that sending it takes no time.
         const protocol::Frames h = protocol::encode(protocol::make_step_done(2, 2 * dt));
         zmq::message_t header(h.header.data(), h.header.size()), body(std::size_t{64} << 20);
         std::memset(body.data(), 0x5a, body.size());
         expect_undisturbed(
             t,
             [&](std::uint64_t n, std::uint64_t, pid_t coupler) {
               if (n != 1) return;
               Stranger big(ctx, t, "intruder");
               (void)big.socket.send(header, zmq::send_flags::sndmore | zmq::send_flags::dontwait);
               (void)big.socket.send(body, zmq::send_flags::dontwait);
               std::this_thread::sleep_for(700ms);
               peak = peak_memory(coupler);
             },
             "a stranger sending 64 MiB frames");
         if (peak > (48u << 20))
           throw Fail("the coupler's peak memory rose to " + std::to_string(peak >> 20) +
                      " MiB under 64 MiB frames from a stranger (max_frame = \"1 MiB\")");
         return true;
       }},
      // Watched failing (this session) with a stranger's messages queued in early_ in wait_for (peak
      // 198 MiB).
      {"flooding-peer",
       [](const Target& t) {
         zmq::context_t ctx;
         std::size_t answered = 0, peak = 0;
         std::vector<double> nodes(3 * 20000, 1e-6);  // 2 x 480 kB a message, under max_frame
         expect_undisturbed(
             t,
             [&](std::uint64_t n, std::uint64_t session, pid_t coupler) {
               if (n != 1) return;
               Stranger flood(ctx, t, "membrane/0");
               // 200 valid POSITIONS_FORCES (190 MB) with the run's session, as read from a log.
               for (std::uint64_t i = 0; i < 200; ++i)
                 flood.send(protocol::make_positions_forces(n, static_cast<double>(n) * dt, dt, nodes, nodes), session, i);
               std::this_thread::sleep_for(1000ms);
               answered = flood.errors();
               peak = peak_memory(coupler);
             },
             "a stranger flooding it with POSITIONS_FORCES");
         if (peak > (48u << 20))
           throw Fail("the coupler's peak memory rose to " + std::to_string(peak >> 20) +
                      " MiB under 190 MB of POSITIONS_FORCES from a stranger: it held them");
         if (answered > 10) throw Fail("the coupler answered a flooding stranger " + std::to_string(answered) +
                                       " times in 1 s: its ERRORs are not rate-limited");
         return true;
       }},
  });
  return cases;
}

}  // namespace plexus::conform
