// coupler::StepLoop against a fake fluid and a fake membrane on the in-process transport:
// the exact message sequence of DESIGN.md "Processes and the step" (docs/protocol.md 4.2), for
// participants with and without streamed steps (4.2.1) and mixed,
// step numbers and times t_n = n dt, the OUTPUT/CHECKPOINT points, the data forwarded
// unchanged with its origin, and the RunFault of a participant that breaks the sequence.
#include <gtest/gtest.h>

#include <functional>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "plexus/coupler/step_loop.hpp"
#include "plexus/transport/fake.hpp"

namespace fs = std::filesystem;
using namespace plexus;
using protocol::MessageType;

namespace {

constexpr double dt = 1e-7;  // s, the fake fluid's dt_max
constexpr std::uint64_t session = 0x5e55;

// One message seen by a fake participant: received (in) or sent (out).
struct Event {
  std::string who;
  bool in;
  MessageType type;
  std::uint64_t step;
  double time;
  std::string origin;
};

// What every fake did, in one global order (a mutex serialises the threads).
class Journal {
 public:
  void add(Event e) {
    std::lock_guard lock(mutex_);
    events_.push_back(std::move(e));
  }
  std::vector<Event> events() {
    std::lock_guard lock(mutex_);
    return events_;
  }

 private:
  std::mutex mutex_;
  std::vector<Event> events_;
};

// How a fake misbehaves at `fault_step`.
enum class Fault { none, wrong_type, wrong_step, silent };

struct FakeSpec {
  Fault fault = Fault::none;
  std::uint64_t fault_step = 1;
  bool streamed = false;  // announces streamed steps (docs/protocol.md 4.2.1)
};

// Node data of the fake membrane: two nodes, values that identify step n.
std::vector<double> positions_at(std::uint64_t n) { return {1e-6 * n, 2e-6, 3e-6, 4e-6, 5e-6, 6e-6}; }
std::vector<double> forces_at(std::uint64_t n) { return {1e-12 * n, -1e-12, 0, 0, 1e-12, 2e-12}; }
std::vector<double> velocities_at(std::uint64_t n) { return {1e-5 * n, 0, -1e-5, 2e-5, 0, 1e-5}; }

// Plays one participant: HELLO, CONFIG, then answers requests until BYE or ABORT. Every wait
// is bounded (10 s in all), so a broken loop fails the test instead of hanging it.
void play(transport::Endpoint& link, Journal& journal, FakeSpec spec, std::atomic<bool>& data_ok) {
  const std::string& me = link.role();
  auto out = [&](const protocol::Message& m) {
    journal.add({me, false, m.type(), m.header.step, m.header.time, m.map.text("origin").value_or("")});
    link.send(transport::coupler_role, m);
  };
  std::vector<std::string> capabilities{"output", "checkpoint"};
  if (spec.streamed) capabilities.emplace_back(protocol::streamed_steps);
  out(protocol::make_hello({me, "fake 1", capabilities}));
  bool streamed = false;  // confirmed by the WELCOME
  std::vector<double> x, f, u;
  // The membrane's POSITIONS_FORCES(n) (on STEP n, or streamed on VELOCITIES n-1), faults included.
  auto send_nodes = [&](std::uint64_t n, double time, double step_dt) {
    const bool faulty = spec.fault != Fault::none && n == spec.fault_step;
    if (faulty && spec.fault == Fault::silent) return;
    if (faulty && spec.fault == Fault::wrong_type) return out(protocol::make_step_done(n + 1, time + step_dt));
    const std::uint64_t sent = faulty && spec.fault == Fault::wrong_step ? n + 4 : n;
    x = positions_at(sent);
    f = forces_at(n);
    out(protocol::make_positions_forces(sent, time, step_dt, x, f));
  };
  auto send_velocities = [&](const protocol::Message& m, bool then_step) {
    const std::uint64_t n = m.header.step;
    if (spec.fault == Fault::silent && n == spec.fault_step) return;
    u = velocities_at(n);
    out(protocol::make_velocities(n, m.header.time, m.header.dt, u, "membrane/0"));
    if (!then_step) out(protocol::make_step_done(n + 1, m.header.time + m.header.dt));
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    auto event = link.poll(std::chrono::milliseconds(50));
    if (!event) continue;
    auto* r = std::get_if<transport::Received>(&*event);
    if (!r) return;
    const protocol::Message& m = r->message;
    const std::uint64_t n = m.header.step;
    journal.add({me, true, m.type(), n, m.header.time, m.map.text("origin").value_or("")});
    switch (m.type()) {
      case MessageType::welcome:
        streamed = protocol::read_welcome(m).streamed_steps;
        out(protocol::make_config({me == "fluid" ? 0 : 2, me == "fluid" ? dt : 0, me + " ready"}));
        break;
      case MessageType::step:
        if (me == "fluid") send_velocities(m, false);
        else send_nodes(n, m.header.time, m.header.dt);
        break;
      case MessageType::positions_forces: {
        const auto d = protocol::read_node_data(m);
        if (!std::ranges::equal(d.positions, positions_at(n)) || !std::ranges::equal(d.forces, forces_at(n)))
          data_ok = false;
        if (d.then_step != streamed) data_ok = false;  // then_step only towards a streamed fluid
        if (d.then_step) send_velocities(m, true);
        break;
      }
      case MessageType::velocities: {
        const auto d = protocol::read_node_data(m);
        if (!std::ranges::equal(d.velocities, velocities_at(n))) data_ok = false;
        if (streamed) send_nodes(n + 1, m.header.time + m.header.dt, m.header.dt);
        else out(protocol::make_step_done(n + 1, m.header.time + m.header.dt));
        break;
      }
      case MessageType::output: out(protocol::make_output_done(n, {})); break;
      case MessageType::checkpoint: out(protocol::make_checkpoint_done(n, {})); break;
      case MessageType::bye: out(protocol::make_bye("done")); return;
      default: return;  // ABORT
    }
    link.wait_released(std::chrono::milliseconds(1000));
  }
}

struct LoopRun {
  std::vector<Event> events;
  std::optional<coupler::LoopSummary> summary;
  std::optional<coupler::RunFault> fault;
  bool data_ok = true;
};

LoopRun run_loop(const fs::path& dir, FakeSpec fluid_spec, FakeSpec membrane_spec,
                 const std::function<void(coupler::LoopSettings&)>& adjust = {}) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  transport::FakeNetwork net(session);
  auto hub = net.endpoint(transport::coupler_role);
  auto fluid = net.endpoint("fluid");
  auto membrane = net.endpoint("membrane/0");
  coupler::LoopSettings s;
  s.session = session;
  s.participants = {{"fluid", "", {}}, {"membrane/0", "", {}}};
  s.steps = 4;
  s.output_every = 2;
  s.checkpoint_every = 2;
  s.run_directory = dir;
  s.connect_timeout = std::chrono::milliseconds(5000);
  s.step_timeout = std::chrono::milliseconds(500);
  s.progress_interval = std::chrono::hours(1);
  if (adjust) adjust(s);
  Journal journal;
  std::atomic<bool> data_ok = true;
  LoopRun result;
  {
    std::jthread f([&] { play(*fluid, journal, fluid_spec, data_ok); });
    std::jthread m([&] { play(*membrane, journal, membrane_spec, data_ok); });
    coupler::StepLoop loop(*hub, s);
    try {
      loop.handshake();
      result.summary = loop.run();
    } catch (const coupler::RunFault& e) {
      result.fault = e;
      loop.abort_all(e.origin(), e.what());
    }
  }
  result.events = journal.events();
  result.data_ok = data_ok;
  return result;
}

std::vector<std::string> sequence_of(const std::vector<Event>& events, const std::string& who) {
  std::vector<std::string> seq;
  for (const auto& e : events)
    if (e.who == who)
      seq.push_back(std::string(e.in ? "<- " : "-> ") + std::string(protocol::name(e.type)) + " " +
                    std::to_string(e.step) + (e.origin.empty() ? "" : " " + e.origin));
  return seq;
}

std::size_t index_of(const std::vector<Event>& events, const std::string& who, bool in, MessageType type,
                     std::uint64_t step) {
  for (std::size_t i = 0; i < events.size(); ++i)
    if (events[i].who == who && events[i].in == in && events[i].type == type && events[i].step == step) return i;
  ADD_FAILURE() << who << (in ? " received no " : " sent no ") << protocol::name(type) << " " << step;
  return events.size();
}

fs::path scratch(const std::string& name) { return fs::temp_directory_path() / ("plexus-step-loop-" + name); }

// The order of the data at step n, streamed or not: X_n, F_n reach the fluid after the membrane
// sent them, and u reaches the membrane after the fluid sent it.
void expect_data_after_its_sender(const std::vector<Event>& e, std::uint64_t n) {
  EXPECT_LT(index_of(e, "membrane/0", false, MessageType::positions_forces, n),
            index_of(e, "fluid", true, MessageType::positions_forces, n));
  EXPECT_LT(index_of(e, "fluid", false, MessageType::velocities, n),
            index_of(e, "membrane/0", true, MessageType::velocities, n));
}

}  // namespace

// Which participants announce streamed steps: neither (protocol 1.0 participants), both, or one.
struct Streaming {
  const char* name;
  bool fluid, membrane;
};

class StepLoopSequence : public ::testing::TestWithParam<Streaming> {};

// Four steps, OUTPUT every 2 steps (and at step 0), CHECKPOINT every 2 steps before the end.
TEST_P(StepLoopSequence, ExactMessageSequenceOfEachParticipant) {
  const Streaming& p = GetParam();
  const LoopRun r = run_loop(scratch(std::string("sequence_") + p.name), {.streamed = p.fluid}, {.streamed = p.membrane});
  ASSERT_FALSE(r.fault) << r.fault->what();
  std::vector<std::string> membrane{"-> HELLO 0", "<- WELCOME 0", "-> CONFIG 0", "<- OUTPUT 0", "-> OUTPUT_DONE 0"};
  std::vector<std::string> fluid = membrane;
  for (std::uint64_t n = 0; n < 4; ++n) {
    const std::string s = std::to_string(n), s1 = std::to_string(n + 1);
    if (!p.membrane) {
      membrane.insert(membrane.end(), {"<- STEP " + s, "-> POSITIONS_FORCES " + s, "<- VELOCITIES " + s + " membrane/0",
                                       "-> STEP_DONE " + s1});
    } else {  // STEP only for the first step; POSITIONS_FORCES(n+1) ends step n
      if (n == 0) membrane.insert(membrane.end(), {"<- STEP 0", "-> POSITIONS_FORCES 0"});
      membrane.insert(membrane.end(), {"<- VELOCITIES " + s + " membrane/0", "-> POSITIONS_FORCES " + s1});
    }
    if (!p.fluid)
      fluid.insert(fluid.end(), {"<- POSITIONS_FORCES " + s + " membrane/0", "<- STEP " + s,
                                 "-> VELOCITIES " + s + " membrane/0", "-> STEP_DONE " + s1});
    else
      fluid.insert(fluid.end(), {"<- POSITIONS_FORCES " + s + " membrane/0", "-> VELOCITIES " + s + " membrane/0"});
    for (auto* seq : {&membrane, &fluid}) {
      if (n + 1 == 2 || n + 1 == 4) seq->insert(seq->end(), {"<- OUTPUT " + s1, "-> OUTPUT_DONE " + s1});
      if (n + 1 == 2) seq->insert(seq->end(), {"<- CHECKPOINT " + s1, "-> CHECKPOINT_DONE " + s1});
    }
  }
  for (auto* seq : {&membrane, &fluid}) seq->insert(seq->end(), {"<- BYE 0", "-> BYE 0"});
  EXPECT_EQ(sequence_of(r.events, "membrane/0"), membrane);
  EXPECT_EQ(sequence_of(r.events, "fluid"), fluid);
  EXPECT_TRUE(r.data_ok) << "node data was not forwarded unchanged (or then_step was misplaced)";
  ASSERT_TRUE(r.summary);
  EXPECT_EQ(r.summary->first_step, 0u);
  EXPECT_EQ(r.summary->last_step, 4u);
  EXPECT_EQ(r.summary->dt, dt);
  EXPECT_EQ(r.summary->output_steps, (std::vector<std::uint64_t>{0, 2, 4}));
  EXPECT_EQ(r.summary->checkpoint_steps, (std::vector<std::uint64_t>{2}));
  const fs::path dir = scratch(std::string("sequence_") + p.name);
  EXPECT_TRUE(fs::exists(dir / "checkpoints" / "step_0000000002" / "coupler.h5"));
  std::ifstream latest(dir / "checkpoints" / "latest");
  std::string name;
  latest >> name;
  EXPECT_EQ(name, "step_0000000002");
}

INSTANTIATE_TEST_SUITE_P(Participants, StepLoopSequence,
                         ::testing::Values(Streaming{"classic", false, false}, Streaming{"streamed", true, true},
                                           Streaming{"streamed_fluid", true, false},
                                           Streaming{"streamed_membrane", false, true}),
                         [](const auto& test) { return std::string(test.param.name); });

// [output] times: OUTPUT at the step nearest to each listed time (1.4 dt -> 1, 2.6 dt -> 3), with
// none at the end when no interval is given. Kills: dropping `|| listed.count(n)` from the output
// test in StepLoop::run (only step 0 is output; checked), and std::llround -> floor (steps 0, 1, 2;
// checked).
TEST(StepLoop, OutputAtListedTimesTakesTheNearestStep) {
  const LoopRun r = run_loop(scratch("times"), {}, {}, [](coupler::LoopSettings& s) {
    s.output_every = 0;
    s.checkpoint_every = 0;
    s.output_times = {0.0, 1.4 * dt, 2.6 * dt};
  });
  ASSERT_FALSE(r.fault) << r.fault->what();
  ASSERT_TRUE(r.summary);
  EXPECT_EQ(r.summary->output_steps, (std::vector<std::uint64_t>{0, 1, 3}));
}

// A listed time after the end of a run given in steps is refused before the first step, naming
// it. Kills: dropping the `k > last` check (the time is silently never output; checked).
TEST(StepLoop, OutputTimeAfterTheEndIsRefused) {
  const LoopRun r = run_loop(scratch("times_late"), {}, {}, [](coupler::LoopSettings& s) {
    s.output_times = {0.0, 9.0 * dt};
  });
  ASSERT_TRUE(r.fault);
  EXPECT_NE(std::string(r.fault->what()).find("[output] times"), std::string::npos) << r.fault->what();
  EXPECT_NE(r.fault->fix().find("duration"), std::string::npos);
}

// With streamed steps the order across processes holds without STEP: X_n, F_n reach the fluid
// after the membrane sent them, u after the fluid computed it, and the membrane sends X_{n+1} only
// after it received u(X_n).
TEST(StepLoop, StreamedStepsKeepTheCausalOrder) {
  const LoopRun r = run_loop(scratch("causal_streamed"), {.streamed = true}, {.streamed = true});
  ASSERT_FALSE(r.fault) << r.fault->what();
  const auto& e = r.events;
  for (std::uint64_t n = 0; n < 4; ++n) {
    expect_data_after_its_sender(e, n);
    EXPECT_LT(index_of(e, "fluid", true, MessageType::positions_forces, n),
              index_of(e, "fluid", false, MessageType::velocities, n));
    EXPECT_LT(index_of(e, "membrane/0", true, MessageType::velocities, n),
              index_of(e, "membrane/0", false, MessageType::positions_forces, n + 1));
  }
}

// The order across processes: X_n, F_n reach the fluid only after the membrane sent them;
// u reaches the membrane only after the fluid computed it; step n+1 starts after both STEP_DONEs.
TEST(StepLoop, CausalOrderAndTimesAcrossParticipants) {
  const LoopRun r = run_loop(scratch("causal"), {}, {});
  ASSERT_FALSE(r.fault) << r.fault->what();
  const auto& e = r.events;
  for (std::uint64_t n = 0; n < 4; ++n) {
    expect_data_after_its_sender(e, n);
    EXPECT_LT(index_of(e, "fluid", true, MessageType::positions_forces, n),
              index_of(e, "fluid", true, MessageType::step, n));
    if (n + 1 < 4) {
      for (const char* who : {"fluid", "membrane/0"})
        EXPECT_LT(index_of(e, who, false, MessageType::step_done, n + 1),
                  index_of(e, "membrane/0", true, MessageType::step, n + 1));
    }
  }
  for (const auto& ev : e) {
    if (!ev.in || ev.type == MessageType::welcome || ev.type == MessageType::bye) continue;
    EXPECT_EQ(ev.time, static_cast<double>(ev.step) * dt) << ev.who << " " << protocol::name(ev.type) << " " << ev.step;
  }
}

struct FaultCase {
  const char* name;
  FakeSpec fluid, membrane;
  const char* origin;
  const char* cause;  // a phrase of the RunFault's message
  std::uint64_t step = 1;  // the step the fault is reported at
};

class StepLoopFault : public ::testing::TestWithParam<FaultCase> {};

TEST_P(StepLoopFault, EndsTheRunNamingTheParticipantAndTheStep) {
  const FaultCase& c = GetParam();
  const LoopRun r = run_loop(scratch(c.name), c.fluid, c.membrane);
  ASSERT_TRUE(r.fault) << "the run ended without a fault";
  EXPECT_EQ(r.fault->origin(), c.origin);
  EXPECT_EQ(r.fault->step(), c.step);
  const std::string what = r.fault->what();
  EXPECT_NE(what.find(std::string(c.origin) + " at step " + std::to_string(c.step)), std::string::npos) << what;
  EXPECT_NE(what.find(c.cause), std::string::npos) << what;
  EXPECT_FALSE(r.summary);
  // Every fake was told: the last thing each received is the coupler's ABORT naming the origin.
  for (const char* who : {"fluid", "membrane/0"}) {
    const auto seq = sequence_of(r.events, who);
    ASSERT_FALSE(seq.empty());
    EXPECT_EQ(seq.back(), "<- ABORT 0 " + std::string(c.origin)) << who;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Faults, StepLoopFault,
    ::testing::Values(
        FaultCase{"membrane_wrong_type", {}, {Fault::wrong_type, 1}, "membrane/0",
                  "sent STEP_DONE of step 2 where POSITIONS_FORCES of step 1 was due"},
        FaultCase{"membrane_wrong_step", {}, {Fault::wrong_step, 1}, "membrane/0",
                  "sent POSITIONS_FORCES of step 5 where POSITIONS_FORCES of step 1 was due"},
        FaultCase{"membrane_silent", {}, {Fault::silent, 1}, "membrane/0", "no POSITIONS_FORCES within"},
        FaultCase{"fluid_silent", {Fault::silent, 1}, {}, "fluid", "no VELOCITIES within"},
        // With streamed steps the membrane's POSITIONS_FORCES(1) ends step 0: its faults are
        // seen at step 0, where it answers VELOCITIES 0.
        FaultCase{"streamed_membrane_wrong_type", {.streamed = true}, {Fault::wrong_type, 1, true}, "membrane/0",
                  "sent STEP_DONE of step 2 where POSITIONS_FORCES of step 1 was due", 0},
        FaultCase{"streamed_membrane_silent", {.streamed = true}, {Fault::silent, 1, true}, "membrane/0",
                  "no POSITIONS_FORCES within", 0},
        FaultCase{"streamed_fluid_silent", {Fault::silent, 1, true}, {.streamed = true}, "fluid",
                  "no VELOCITIES within"}),
    [](const auto& test) { return std::string(test.param.name); });
