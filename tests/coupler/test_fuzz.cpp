// The fuzzer of issue 12 (docs/conformance.md, "Fuzzing"): generated malformed and forged messages
// (fuzz_messages.hpp) against the three programs, idle and while they run.
//
//  - plexus-fluid and plexus-membrane in their handshake (the test plays the coupler and answers
//    HELLO with a fuzzed first message) and between and within steps (a fuzzed message, then a
//    real step as a probe). Every case must end in an ERROR naming the fault the codec predicts
//    for a message it cannot take, or in the probe's answer, or in an exit non-zero that names
//    its cause (0 only after a BYE); never in a signal or a silence of 20 s.
//  - plexus-coupler waiting for its participants, with strangers (fuzzed messages over
//    connections of random routing ids, HELLO floods, disconnects mid-message, raw bytes): it must
//    still answer a stranger's next message, then run its scene exactly as without them, exit 0,
//    and keep its log free of control characters.
//  - A live `plexus run` of a small coupled scene with the same strangers: rc 0 and results bit
//    for bit those of an undisturbed run.
//
// Seeds are fixed (PLEXUS_FUZZ_SEED overrides, PLEXUS_FUZZ_CASES scales the counts); a failure
// names the seed, the case index, its family and its mutation.
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <iostream>
#include <thread>

#include "fuzz_messages.hpp"
#include "fuzz_support.hpp"
#include "plexus/common/config.hpp"
#include "plexus/coupler/scene.hpp"
#include "plexus/protocol/messages.hpp"
#include "test_coupled_support.hpp"
#include "wire.hpp"

namespace fs = std::filesystem;
using namespace plexus;
using namespace std::chrono_literals;
using protocol::MessageType;
using fuzz::Case;
using fuzz::Family;
using fuzz::Frames;

namespace {

constexpr std::uint64_t session = 0x5eedf00dcafe;  // the played coupler's
constexpr double membrane_dt = 1e-7;               // s, the played coupler's dt for a membrane alone

fuzz::Settings settings() { return fuzz::settings_from_environment(20261217); }

std::string seed_text(std::uint64_t seed) { return "PLEXUS_FUZZ_SEED=" + std::to_string(seed); }

// The played coupler of the participant tests: a bound ROUTER (handover: a restarted participant
// takes its routing id over at once) and the program under test, restarted when a case ends it.
class PlayedCoupler {
 public:
  PlayedCoupler(std::string role, fs::path program, std::string config, fs::path dir)
      : role_(std::move(role)), program_path_(std::move(program)), config_(std::move(config)), dir_(std::move(dir)),
        router_(ctx_, zmq::socket_type::router) {
    router_.set(zmq::sockopt::router_handover, true);
    router_.set(zmq::sockopt::linger, 0);
    endpoint_ = "ipc://" + (dir_ / "coupler.sock").string();
    router_.bind(endpoint_);
    fs::create_directories(dir_ / "run");
    fs::create_directories(dir_ / "checkpoint");
  }

  // A fresh program; its HELLO received.
  void start() {
    program_.reset();
    mirror_ = fuzz::ChannelMirror(0);
    program_ = std::make_unique<conform::Program>(
        std::vector<std::string>{program_path_.string(), "--connect", endpoint_, "--connect-timeout", "20"},
        dir_ / ("program-" + std::to_string(starts_++) + ".log"));
    const auto hello = wait_message([](const protocol::Message& m) { return m.type() == MessageType::hello; }, 20s);
    if (!hello) throw std::runtime_error("no HELLO from " + role_ + " within 20 s: " + tail());
  }

  protocol::Message welcome() const {
    protocol::Message w = protocol::make_welcome({session, config_, "SI", false});
    w.map.set_text("run_directory", (dir_ / "run").string());
    return w;
  }

  // WELCOME sent, CONFIG received.
  void join() {
    send_message(welcome());
    const auto config = wait_message([](const protocol::Message& m) { return m.type() == MessageType::config; }, 30s);
    if (!config) throw std::runtime_error("no CONFIG from " + role_ + " after WELCOME: " + tail());
    const protocol::ConfigAccepted c = protocol::read_config(*config);
    nodes_ = static_cast<std::size_t>(std::max<std::int64_t>(0, c.node_count));
    dt_ = c.dt_max > 0 ? c.dt_max : membrane_dt;
  }

  // Sends frames as they are; the mirror of the program's channel says how it takes them.
  std::optional<protocol::DecodeError> send(const Frames& frames) {
    auto refusal = mirror_.take(frames);
    fuzz::send_frames(router_, frames, &role_);
    return refusal;
  }
  // A well-formed message with the session the program adopted and the sequence it expects.
  void send_message(protocol::Message m) {
    const std::uint64_t adopted = mirror_.session() != 0 ? mirror_.session() : session;
    send(fuzz::stamped(std::move(m), adopted, mirror_.next_sequence()));
  }
  std::uint64_t next_sequence() const { return mirror_.next_sequence(); }

  enum class End { done, exited, silent };
  // The program's messages until one satisfies `done`, its ERRORs kept in `errors`.
  End collect(const std::function<bool(const protocol::Message&)>& done, std::vector<protocol::ErrorReport>& errors,
              std::chrono::milliseconds timeout = 20s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (auto got = fuzz::receive(router_, true, 20ms); got && got->message) {
        if (got->message->type() == MessageType::error) {
          try {
            errors.push_back(protocol::read_error(*got->message));
          } catch (const std::exception&) {
            errors.push_back({"", "", "(an ERROR without its keys)", "", "", "", ""});
          }
        }
        if (done(*got->message)) return End::done;
        continue;
      }
      if (program_->wait(0ms)) {
        while (auto got = fuzz::receive(router_, true, 0ms))
          if (got->message && got->message->type() == MessageType::error) errors.push_back(protocol::read_error(*got->message));
        return End::exited;
      }
      if (std::chrono::steady_clock::now() > deadline) return End::silent;
    }
  }
  std::optional<protocol::Message> wait_message(const std::function<bool(const protocol::Message&)>& done,
                                                std::chrono::milliseconds timeout) {
    std::optional<protocol::Message> found;
    std::vector<protocol::ErrorReport> ignored;
    collect([&](const protocol::Message& m) {
      if (done(m)) found = m;
      return found.has_value();
    }, ignored, timeout);
    return found;
  }

  // Step k begun: STEP sent and, for a membrane, its POSITIONS_FORCES of step k received.
  End begin_step(std::uint64_t k, std::vector<protocol::ErrorReport>& errors) {
    send_message(protocol::make_step(k, static_cast<double>(k) * dt_, dt_));
    if (role_ == "fluid")
      return collect([k](const protocol::Message& m) { return m.type() == MessageType::step_done && m.header.step == k + 1; },
                     errors);
    return collect([k](const protocol::Message& m) { return m.type() == MessageType::positions_forces && m.header.step == k; },
                   errors);
  }
  // A membrane's step k ended: zero VELOCITIES sent, its STEP_DONE of step k + 1 received.
  End end_step(std::uint64_t k, std::vector<protocol::ErrorReport>& errors) {
    const std::vector<double> u(3 * nodes_, 0.0);
    send_message(protocol::make_velocities(k, static_cast<double>(k) * dt_, dt_, u, role_));
    return collect([k](const protocol::Message& m) { return m.type() == MessageType::step_done && m.header.step == k + 1; },
                   errors);
  }
  // One whole step as the probe after a case: the program is alive and still in step.
  End probe(std::vector<protocol::ErrorReport>& errors) {
    const std::uint64_t k = ++step_;
    const End e = begin_step(k, errors);
    if (e != End::done || role_ == "fluid") return e;
    return end_step(k, errors);
  }
  std::uint64_t next_step() { return ++step_; }

  std::optional<int> status() { return program_->wait(0ms); }
  std::optional<int> wait_exit(std::chrono::milliseconds t) { return program_->wait(t); }
  std::string output() const { return program_->output(); }
  std::string tail() const {
    const std::string out = output();
    return out.size() > 600 ? out.substr(out.size() - 600) : out;
  }
  std::size_t nodes() const { return nodes_; }
  double dt() const { return dt_; }
  const fs::path& dir() const { return dir_; }
  const std::string& role() const { return role_; }
  int starts() const { return starts_; }

 private:
  std::string role_;
  fs::path program_path_;
  std::string config_;
  fs::path dir_;
  zmq::context_t ctx_;
  zmq::socket_t router_;
  std::string endpoint_;
  std::unique_ptr<conform::Program> program_;
  fuzz::ChannelMirror mirror_;
  std::size_t nodes_ = 0;
  double dt_ = membrane_dt;
  std::uint64_t step_ = 0;
  int starts_ = 0;
};

// How the cases of one test ended.
struct Tally {
  std::map<std::string, int> by_family;
  int refused = 0, taken = 0, exited = 0;
  std::map<std::string, int> causes;  // the last line a program wrote before it exited, by count
  void print(const std::string& what, std::uint64_t seed) const {
    std::cout << what << " (" << seed_text(seed) << "): " << refused << " answered with the predicted ERROR, " << taken
              << " taken or refused on their numbers, " << exited << " ended the program with a named cause; families:";
    for (const auto& [f, n] : by_family) std::cout << " " << f << " " << n;
    std::cout << std::endl;
    for (const auto& [cause, n] : causes) std::cout << "  " << n << " x " << cause << std::endl;
  }
};

std::string describe(std::size_t i, const Case& c, std::uint64_t seed) {
  return "case " + std::to_string(i) + " (" + seed_text(seed) + "): " + std::string(fuzz::name(c.family)) + " of " +
         c.base + ", " + c.what;
}

bool decodes_as(const Frames& frames, MessageType type) {
  try {
    std::vector<std::span<const std::byte>> spans(frames.begin(), frames.end());
    return protocol::decode(spans).type() == type;
  } catch (const std::exception&) {
    return false;
  }
}

// An exit after a case from the program's own coupler: non-zero and naming a cause (0 only when
// the case was a BYE, which it answers and exits).
// The last line a program wrote that is not the fix of the line before: the cause of its exit.
std::string cause_line(std::string out) {
  for (;;) {
    while (!out.empty() && out.back() == '\n') out.pop_back();
    const std::size_t nl = out.rfind('\n');
    std::string last = out.substr(nl == std::string::npos ? 0 : nl + 1);
    if (!last.starts_with("  fix:") || nl == std::string::npos) return last;
    out.resize(nl);
  }
}

void judge_exit(PlayedCoupler& pc, const Case& c, const std::string& about, Tally& tally) {
  const int status = *pc.status();
  ++tally.causes["exit " + std::to_string(status) + ": " + cause_line(pc.output()).substr(0, 160)];
  EXPECT_LT(status, 128) << about << ": " << pc.role() << " died of signal " << status - 128 << ": " << pc.tail();
  if (status == 0) {
    EXPECT_TRUE(decodes_as(c.frames, MessageType::bye)) << about << ": " << pc.role() << " exited 0: " << pc.tail();
    return;
  }
  const std::string out = pc.output();
  EXPECT_TRUE(out.find("error") != std::string::npos || out.find("aborted") != std::string::npos ||
              out.find("refused") != std::string::npos)
      << about << ": " << pc.role() << " exited " << status << " without naming a cause: " << pc.tail();
}

// Families that leave frame 1 of OUTPUT and CHECKPOINT intact: a participant writes where their
// `directory` points, and a flipped bit there would write outside the scratch directory.
constexpr Family header_families[] = {Family::unknown_type, Family::session_sequence, Family::version,
                                      Family::bad_number, Family::frame_count};

// The messages cases are made from while the program runs: the golden examples but OUTPUT and
// CHECKPOINT (which point to relative directories), and the messages of this run.
std::vector<protocol::Message> running_bases(const PlayedCoupler& pc, std::uint64_t k) {
  std::vector<protocol::Message> bases;
  for (auto& m : fuzz::golden_bases(session))
    if (m.type() != MessageType::output && m.type() != MessageType::checkpoint) bases.push_back(std::move(m));
  const double t = static_cast<double>(k) * pc.dt();
  bases.push_back(protocol::make_step(k, t, pc.dt()));
  static std::vector<double> nodes;
  if (pc.role() == "fluid") {
    nodes = {2e-6, 3e-6, 4e-6, 5e-6, 4e-6, 3e-6};
    static const std::vector<double> forces = {1e-13, 0, -1e-13, 0, 2e-13, 0};
    bases.push_back(protocol::forward_node_data(protocol::make_positions_forces(k, t, pc.dt(), nodes, forces),
                                                "membrane/0", k % 2 == 0));
    for (auto& f : bases.back().fields) f = protocol::Field::copy(f.descriptor(), f.bytes());
  } else {
    nodes.assign(3 * pc.nodes(), 1e-4);
    bases.push_back(protocol::make_velocities(k, t, pc.dt(), nodes, pc.role()));
    for (auto& f : bases.back().fields) f = protocol::Field::copy(f.descriptor(), f.bytes());
  }
  bases.push_back(protocol::make_output(k, t, (pc.dir() / "run").string()));
  bases.push_back(protocol::make_checkpoint(k, t, (pc.dir() / "checkpoint").string()));
  for (auto& b : bases) {
    b.header.session = session;
    b.header.sequence = pc.next_sequence();
  }
  return bases;
}

// `cases` fuzzed messages to a participant that has joined: between steps (fluid, and every
// other membrane case) or between a membrane's POSITIONS_FORCES and its VELOCITIES, each
// followed by a real step, the probe.
void fuzz_running(PlayedCoupler& pc, fuzz::Generator& gen, std::size_t cases, std::uint64_t seed, Tally& tally) {
  for (std::size_t i = 0; i < cases; ++i) {
    std::vector<protocol::ErrorReport> errors;
    const bool mid_step = pc.role() != "fluid" && i % 2 == 1;
    std::uint64_t k = 0;
    if (mid_step) {
      k = pc.next_step();
      ASSERT_EQ(pc.begin_step(k, errors), PlayedCoupler::End::done) << "before case " << i << ": " << pc.tail();
      errors.clear();
    }
    const auto bases = running_bases(pc, k);
    // First the run's STEP and node data (POSITIONS_FORCES, VELOCITIES) cut at every frame
    // boundary and every header field boundary, then random cases.
    const auto step_cuts = gen.boundary_truncations(bases[bases.size() - 4]);
    const auto node_cuts = gen.boundary_truncations(bases[bases.size() - 3]);
    std::optional<Case> chosen;
    if (i < step_cuts.size()) {
      chosen = step_cuts[i];
    } else if (i < step_cuts.size() + node_cuts.size()) {
      chosen = node_cuts[i - step_cuts.size()];
    } else {
      const protocol::Message& base = bases[gen.below(bases.size())];
      const bool writes = base.type() == MessageType::output || base.type() == MessageType::checkpoint;
      const Family family = writes ? header_families[gen.below(std::size(header_families))]
                                   : static_cast<Family>(i % fuzz::family_count);
      chosen = gen.mutate(base, family);
    }
    const Case& c = *chosen;
    const std::string about = describe(i, c, seed);
    const auto refusal = pc.send(c.frames);
    const auto end = mid_step ? pc.end_step(k, errors) : pc.probe(errors);
    ++tally.by_family[std::string(fuzz::name(c.family))];
    if (end == PlayedCoupler::End::silent) {
      ADD_FAILURE() << about << ": " << pc.role() << " neither answered nor exited within 20 s: " << pc.tail();
      pc.start();
      pc.join();
      continue;
    }
    if (end == PlayedCoupler::End::exited) {
      ++tally.exited;
      judge_exit(pc, c, about, tally);
      // docs/protocol.md 6: a message it cannot read is answered with ERROR, and the receiver waits
      // for the coupler's ABORT; only a message it could read (an ABORT, a BYE, an OUTPUT it cannot
      // write) may end it, or the state earlier cases left (forces of 1e300 N, finite, make the fluid
      // unstable at its next stability check, which the probe step may reach).
      if (refusal && cause_line(pc.output()).find(refusal->what()) != std::string::npos)
        ADD_FAILURE() << about << ": " << pc.role() << " exited after a message its codec refuses ("
                      << refusal->what() << ") instead of answering ERROR and going on: " << pc.tail();
      pc.start();
      pc.join();
      continue;
    }
    if (refusal) {
      ++tally.refused;
      const std::string fault(protocol::name(refusal->fault()));
      const bool named = std::any_of(errors.begin(), errors.end(), [&](const auto& e) { return e.fault == fault; });
      EXPECT_TRUE(named) << about << ": no ERROR " << fault << " (" << refusal->what() << ") from " << pc.role() << "; "
                         << errors.size() << " other ERRORs" << (errors.empty() ? "" : ", the first: " + errors[0].reason);
    } else {
      ++tally.taken;
    }
  }
}

// `cases` programs started, each answered HELLO with a fuzzed first message (mostly its WELCOME):
// it refuses and exits non-zero naming the cause, or it takes it and answers CONFIG (then BYE).
void fuzz_handshake(PlayedCoupler& pc, fuzz::Generator& gen, std::size_t cases, std::uint64_t seed, Tally& tally) {
  for (std::size_t i = 0; i < cases; ++i) {
    pc.start();
    std::vector<protocol::Message> bases = fuzz::golden_bases(session);
    std::erase_if(bases, [](const auto& m) { return m.type() == MessageType::output || m.type() == MessageType::checkpoint; });
    for (int w = 0; w < 4; ++w) bases.push_back(pc.welcome());  // WELCOME most of the time
    for (auto& b : bases) b.header.sequence = 0;
    const protocol::Message& base = bases[gen.below(bases.size())];
    Family family = static_cast<Family>(i % fuzz::family_count);
    // A flipped bit in the config text could ask for a domain of any size: flip the header only.
    Case c = gen.mutate(base, family);
    while (base.type() == MessageType::welcome && family == Family::bit_flip && c.what.rfind("frame 0", 0) != 0)
      c = gen.mutate(base, family);
    const std::string about = describe(i, c, seed) + " (as its first message)";
    ++tally.by_family[std::string(fuzz::name(c.family))];
    pc.send(c.frames);
    std::vector<protocol::ErrorReport> errors;
    const auto end = pc.collect([](const protocol::Message& m) { return m.type() == MessageType::config; }, errors);
    if (end == PlayedCoupler::End::silent) {
      ADD_FAILURE() << about << ": " << pc.role() << " neither answered nor exited within 20 s: " << pc.tail();
    } else if (end == PlayedCoupler::End::exited) {
      ++tally.exited;
      judge_exit(pc, c, about, tally);
    } else {
      ++tally.taken;  // a WELCOME it may take (another minor, flags, an unknown key): an orderly end
      pc.send_message(protocol::make_bye("fuzz case over"));
      const auto status = pc.wait_exit(10s);
      EXPECT_TRUE(status && *status == 0) << about << ": taken, then BYE: " << pc.tail();
    }
  }
}

std::string fluid_config() {
  const std::string scene = test::box_channel_scene("fuzz-fluid", "[\"8 um\", \"8 um\", \"8 um\"]", "BGK", "1.0") +
                            "[output]\nfluid = [\"velocity\"]\n[time]\nsteps = 100000\n";
  const ConfigDocument doc = load_config_string(scene);
  return coupler::participant_config(doc.root, "fluid");
}

std::string membrane_config() {
  const ConfigDocument doc =
      load_config_file((fs::path(PLEXUS_SOURCE_DIR) / "tests" / "coupler" / "scenes" / "conform_membrane.toml").string());
  return coupler::participant_config(doc.root, "membrane") + "\n[output]\ncells = true\n";
}

void fuzz_participant(const std::string& role, const std::string& program, const std::string& config, bool handshake,
                      std::size_t cases, std::uint64_t salt) {
  const fuzz::Settings s = settings();
  const std::uint64_t seed = s.seed + salt;
  fuzz::Generator gen(seed);
  const fs::path dir = test::fresh_directory("fuzz-" + program + (handshake ? "-handshake" : "-steps"));
  PlayedCoupler pc(role, test::program(program), config, dir);
  Tally tally;
  const auto t0 = std::chrono::steady_clock::now();
  if (handshake) {
    fuzz_handshake(pc, gen, fuzz::scaled(cases, s), seed, tally);
  } else {
    pc.start();
    pc.join();
    fuzz_running(pc, gen, fuzz::scaled(cases, s), seed, tally);
    pc.send_message(protocol::make_bye("fuzz over"));
    const auto status = pc.wait_exit(10s);
    EXPECT_TRUE(status && *status == 0) << "after the last case, BYE: " << pc.tail();
  }
  tally.print(program + (handshake ? " in its handshake" : " during steps") + ", " +
                  std::to_string(fuzz::scaled(cases, s)) + " cases, " + std::to_string(pc.starts()) + " starts, " +
                  std::to_string(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()) + " s",
              seed);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace

// Watched failing (this session): with `continue;` after the ERROR in Participant::next()
// (coupler/participant/src/participant.cpp) replaced by `throw rejected->error;`, the first refused
// case ends plexus-fluid ("case 0 ...: fluid exited after a message its codec refuses (message
// refused (bad_magic) ...) instead of answering ERROR and going on").
TEST(Fuzz, FluidDuringSteps) { fuzz_participant("fluid", "plexus-fluid", fluid_config(), false, 200, 1); }
TEST(Fuzz, MembraneDuringSteps) {
  fuzz_participant("membrane/0", "plexus-membrane", membrane_config(), false, 200, 2);
}
TEST(Fuzz, FluidInItsHandshake) { fuzz_participant("fluid", "plexus-fluid", fluid_config(), true, 40, 3); }
TEST(Fuzz, MembraneInItsHandshake) {
  fuzz_participant("membrane/0", "plexus-membrane", membrane_config(), true, 40, 4);
}

namespace {

// The coupler scene of the idle test: a fluid only (played by the test), 3 steps; the coupler
// waits up to 120 s for it.
fs::path idle_scene(const fs::path& dir) {
  fs::create_directories(dir);
  std::ofstream(dir / "scene.toml") << "[scene]\nname = \"fuzz-idle\"\n[fluid]\nviscosity = \"1.2 mPa*s\"\n"
                                    << "[time]\nsteps = 3\n"
                                    << "[coupling]\nstep_timeout = \"10 s\"\nconnect_timeout = \"120 s\"\n"
                                    << "heartbeat = \"1 s\"\nmax_frame = \"1 MiB\"\n";
  return dir / "scene.toml";
}

// What the played fluid received, without session and directories (as plexus-conform's
// stranger cases compare runs).
std::string transcript_line(const protocol::Message& m) {
  std::ostringstream line;
  line << protocol::name(m.type()) << " step " << m.header.step << " t " << std::hexfloat << m.header.time << " dt "
       << m.header.dt;
  for (const auto& [key, value] : m.map.entries())
    if (key != "run_directory" && key != "directory")
      if (auto* text = std::get_if<std::string>(&value)) line << " " << key << "=" << *text;
  return line.str();
}

// The played fluid's run against the coupler at `endpoint`, from HELLO to BYE.
std::vector<std::string> play_fluid(const std::string& endpoint) {
  zmq::context_t ctx;
  conform::RawPeer f = conform::RawPeer::dealer(ctx, endpoint, "fluid");
  std::vector<std::string> got;
  f.send(protocol::make_hello({"fluid", "plexus fuzz test", {"output", "checkpoint"}}));
  got.push_back(transcript_line(f.expect(MessageType::welcome, 15s, "after HELLO")));
  f.send(protocol::make_config({0, 1e-7, "played fluid"}));
  for (std::uint64_t n = 0; n < 3; ++n) {
    got.push_back(transcript_line(f.expect(MessageType::step, 15s, "for step " + std::to_string(n))));
    f.send(protocol::make_step_done(n + 1, static_cast<double>(n + 1) * 1e-7));
  }
  got.push_back(transcript_line(f.expect(MessageType::bye, 15s, "after the last STEP_DONE")));
  f.send(protocol::make_bye("done"));
  return got;
}

// How many of the coupler's log lines concern strangers: the strangers reached it.
std::size_t stranger_lines(const fs::path& log) {
  const std::string text = test::read_text(log);
  std::size_t n = 0;
  for (auto at = text.find("not a participant of this run"); at != std::string::npos;
       at = text.find("not a participant of this run", at + 1))
    ++n;
  return n;
}

std::vector<std::string> coupler_alone(const fs::path& dir, conform::Program& coupler) {
  const std::string endpoint = "ipc://" + (dir / "coupler.sock").string();
  EXPECT_TRUE(fuzz::wait_for_text(dir / "coupler.log", "listening on", 20s));
  auto got = play_fluid(endpoint);
  const auto status = coupler.wait(15s);
  EXPECT_TRUE(status && *status == 0) << coupler.output();
  return got;
}

conform::Program start_coupler(const fs::path& dir) {
  return conform::Program({test::program("plexus-coupler").string(), "--scene", idle_scene(dir).string(), "--out",
                           (dir / "run").string(), "--endpoint", "ipc://" + (dir / "coupler.sock").string()},
                          dir / "coupler.log");
}

}  // namespace

// Watched failing (this session): before the map-entry limit of the codec (protocol::Limits
// max_map_entries), the map_flood cases of 100 000 distinct keys (decoding them was quadratic) held
// the coupler for over 100 s: "the coupler did not answer a stranger within 10 s after the fuzz
// cases". The log check (fuzz::log_faults) guards the printable refusals of test_fuzz_regressions;
// under the coupler's rate limit few random cases reach its log, so it rarely meets one.
TEST(Fuzz, IdleCouplerTakesStrangers) {
  const fuzz::Settings s = settings();
  const std::uint64_t seed = s.seed + 5;
  const fs::path dir = test::fresh_directory("fuzz-idle");
  std::vector<std::string> reference;
  {
    conform::Program alone = start_coupler(dir / "alone");
    reference = coupler_alone(dir / "alone", alone);
  }
  const fs::path run = dir / "strangers";
  conform::Program coupler = start_coupler(run);
  ASSERT_TRUE(fuzz::wait_for_text(run / "coupler.log", "listening on", 20s)) << coupler.output();
  const auto run_session = fuzz::session_in_log(run / "coupler.log");
  ASSERT_TRUE(run_session);
  fuzz::Generator gen(seed);
  gen.flood_entries = 100000;  // 700 kB maps, under the scene's max_frame of 1 MiB
  const auto t0 = std::chrono::steady_clock::now();
  const std::string endpoint = "ipc://" + (run / "coupler.sock").string();
  const fuzz::Injected injected =
      fuzz::inject_strangers(endpoint, (run / "coupler.sock").string(), *run_session, gen, fuzz::scaled(300, s));
  std::cout << "idle coupler (" << seed_text(seed) << "): " << injected.summary() << std::endl;
  ASSERT_FALSE(coupler.wait(0ms)) << "the coupler exited under strangers: " << coupler.output();
  // Still listening: a new stranger's foreign bytes are answered.
  ASSERT_TRUE(fuzz::answers_a_stranger(endpoint, 10s))
      << "the coupler did not answer a stranger within 10 s after the fuzz cases: " << coupler.output().substr(0, 2000);
  const auto disturbed = coupler_alone(run, coupler);
  EXPECT_EQ(disturbed, reference) << "the run after the strangers differs from the one without them";
  EXPECT_EQ(fuzz::log_faults(run / "coupler.log"), "");
  EXPECT_GT(stranger_lines(run / "coupler.log"), 0u) << "no stranger reached the coupler";
  std::cout << "idle coupler: " << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s with the run" << std::endl;
  if (!HasFailure()) fs::remove_all(dir);
}

// Watched failing (this session): with `if (!from_participant(*event))` in StepLoop::wait_for
// (coupler/src/step_loop.cpp) made `if (false)`, the first stranger ends the run: "coupler: run
// aborted: intruder at step 2660: sent a message the coupler refused: message refused (bad_magic)".
TEST(Fuzz, LiveRunIsUndisturbed) {
  const fuzz::Settings s = settings();
  const std::uint64_t seed = s.seed + 6;
  const fs::path dir = test::fresh_directory("fuzz-live");
  // 6 s at 2000 steps/s on an idle machine; the strangers need 1-2 s, a new stranger is answered
  // within 1.5 s after them. At 6000 steps the run once ended first under a loaded CI.
  constexpr int steps = 12000;
  const fs::path scene = fuzz::small_coupled_scene(dir, steps, 1000, 2500);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(test::run({test::program("plexus").string(), "run", scene.string(), "--out", (dir / "alone").string()},
                      dir / "alone.log", 120s),
            0)
      << test::read_text(dir / "alone.log");
  const double alone_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const fs::path run = dir / "strangers";
  test::Child plexus({test::program("plexus").string(), "run", scene.string(), "--out", run.string()}, dir / "strangers.log");
  // The strangers come once both participants have joined and the steps have begun.
  ASSERT_TRUE(fuzz::wait_for_text(run / "coupler.log", "membrane/0 joined", 60s)) << test::read_text(dir / "strangers.log");
  ASSERT_TRUE(fuzz::wait_for_text(run / "coupler.log", "fluid joined", 60s)) << test::read_text(dir / "strangers.log");
  const auto run_session = fuzz::session_in_log(run / "coupler.log");
  ASSERT_TRUE(run_session);
  fuzz::Generator gen(seed);
  gen.flood_entries = 100000;
  const std::string socket = coupler::local_endpoint(fs::canonical(run));
  const auto t_inject = std::chrono::steady_clock::now();
  const fuzz::Injected injected = fuzz::inject_strangers(socket, socket.substr(6), *run_session, gen, fuzz::scaled(300, s));
  const auto t_probe = std::chrono::steady_clock::now();
  const bool answered = fuzz::answers_a_stranger(socket, 10s);
  const auto t_answer = std::chrono::steady_clock::now();
  // Read after the probe: the probe's answer counts only from a run still under way.
  const bool still_running = !fuzz::wait_for_text(run / "coupler.log", "coupler: done:", 0ms);
  std::cout << "live run (" << seed_text(seed) << "): " << injected.summary() << "; injected in "
            << std::chrono::duration<double>(t_probe - t_inject).count() << " s, a new stranger answered "
            << std::chrono::duration<double>(t_answer - t_probe).count() << " s later" << std::endl;
  EXPECT_TRUE(still_running) << "the run ended before the strangers were done and a new one was answered: raise `steps` ("
                             << steps << ") so that the test disturbs a live run";
  EXPECT_TRUE(answered) << "the coupler stopped answering strangers during the run";
  const int rc = plexus.wait(180s);
  ASSERT_EQ(rc, 0) << test::read_text(dir / "strangers.log");
  std::size_t compared = 0;
  const auto diffs = fuzz::compare_runs(dir / "alone", run, true, &compared);
  EXPECT_TRUE(diffs.empty()) << diffs.size() << " differences, the first: " << diffs.front();
  EXPECT_GT(compared, 5u);
  EXPECT_EQ(fuzz::log_faults(run / "coupler.log"), "");
  EXPECT_GT(stranger_lines(run / "coupler.log"), 0u) << "no stranger reached the coupler";
  std::cout << "live run: " << stranger_lines(run / "coupler.log") << " log lines on strangers, " << compared << " result files bit-identical; undisturbed run " << alone_s << " s, in all "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s" << std::endl;
  if (!HasFailure()) fs::remove_all(dir);
}

// plexus-coupler against its own fluid (welcomed, played by the test), one coupler a case: a
// fuzzed CONFIG, or a fuzzed message after the first STEP (made from the golden examples, the
// participant's STEP_DONE and CONFIG, stamped with the session and sequence the coupler expects).
// The coupler takes it (and still runs 1 s later) or ends the run: exit non-zero, by itself, within
// 10 s, its ABORT and its log naming the sender `fluid`, never itself ("coupler (an internal error)")
// nor the golden ABORT's and ERROR's origin key (membrane/0), sent as they are in cases 1 and 2.
// Watched failing (this session): with the ABORT's origin key as the RunFault's origin in
// StepLoop::wait_for, case 1 "does not name the fluid".
TEST(Fuzz, CouplerFromItsFluid) {
  const fuzz::Settings s = settings();
  const std::uint64_t seed = s.seed + 8;
  fuzz::Generator gen(seed);
  const fs::path dir = test::fresh_directory("fuzz-own-fluid");
  const std::size_t cases = fuzz::scaled(48, s);
  int taken = 0, ended = 0;
  for (std::size_t i = 0; i < cases; ++i) {
    const fs::path work = dir / std::to_string(i);
    conform::Program coupler = start_coupler(work);
    ASSERT_TRUE(fuzz::wait_for_text(work / "coupler.log", "listening on", 20s)) << coupler.output();
    zmq::context_t ctx;
    conform::RawPeer fluid = conform::RawPeer::dealer(ctx, "ipc://" + (work / "coupler.sock").string(), "fluid");
    fluid.send(protocol::make_hello({"fluid", "plexus fuzz test", {"output", "checkpoint"}}));
    fluid.expect(MessageType::welcome, 15s, "after HELLO");
    const bool in_config = i % 3 == 0;
    std::vector<protocol::Message> bases;
    if (in_config) {
      bases = {protocol::make_config({0, 1e-7, "played fluid"})};
    } else {
      fluid.send(protocol::make_config({0, 1e-7, "played fluid"}));
      fluid.expect(MessageType::step, 15s, "after CONFIG");
      bases = fuzz::golden_bases(0);
      bases.push_back(protocol::make_step_done(1, 1e-7));
      bases.push_back(protocol::make_step_done(1, 1e-7));
    }
    // Cases 1 and 2: the golden ABORT and ERROR as they are, whose origin key names membrane/0.
    const bool forged = i == 1 || i == 2;
    auto golden = [](MessageType type) {
      for (auto& m : fuzz::golden_bases(0))
        if (m.type() == type) return m;
      throw std::runtime_error("no golden example of that type");
    };
    const protocol::Message base = forged ? golden(i == 1 ? MessageType::abort : MessageType::error)
                                          : bases[gen.below(bases.size())];
    const Case c = forged ? Case{Family::random_map, std::string(protocol::name(base.type())), "as it is", fuzz::frames_of(base)}
                          : gen.mutate(base, static_cast<Family>(i % fuzz::family_count));
    const std::string about = (forged ? "case " + std::to_string(i) + ": the golden " + c.base + " (origin membrane/0)"
                                      : describe(i, c, seed)) +
                              (in_config ? " (as its CONFIG)" : " (after STEP 0)");
    fluid.send(base, [&](conform::RawFrames& f) {  // stamped as the coupler expects, then replaced by the case
      Frames mutated = c.frames;
      if (mutated.size() > 0 && mutated[0].size() == 56 && c.family != Family::session_sequence)
        for (std::size_t b = 16; b < 32; ++b) mutated[0][b] = f[0][b];  // the session and sequence stamped
      f = mutated;
    });
    const auto status = coupler.wait(1000ms);
    if (!status) {
      ++taken;  // taken (it waits for the fluid's next message); the test ends it
      std::cout << "  taken: " << about << std::endl;
      continue;
    }
    ++ended;
    const auto final_status = coupler.wait(10s);
    ASSERT_TRUE(final_status) << about;
    EXPECT_GT(*final_status, 0) << about << ": the coupler exited 0: " << coupler.output();
    EXPECT_LT(*final_status, 128) << about << ": the coupler died of a signal: " << coupler.output();
    const std::string out = coupler.output();
    EXPECT_NE(out.find("run aborted: fluid"), std::string::npos) << about << ": the coupler does not name the fluid: " << out;
    EXPECT_EQ(out.find("internal error"), std::string::npos) << about << ": the coupler blames itself: " << out;
    std::optional<protocol::Message> abort;
    for (int k = 0; k < 10 && !abort; ++k)
      if (auto in = fluid.receive(100ms); in && in->message && in->message->type() == MessageType::abort) abort = in->message;
    if (abort) {
      EXPECT_EQ(protocol::read_abort(*abort).origin, "fluid") << about;
    }
  }
  std::cout << "coupler from its fluid (" << seed_text(seed) << "): " << cases << " cases, " << ended
            << " ended the run naming the fluid, " << taken << " taken" << std::endl;
  if (!HasFailure()) fs::remove_all(dir);
}
