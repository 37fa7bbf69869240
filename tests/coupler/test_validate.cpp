// The coupler's entry checks (coupler/validate.hpp, docs/protocol.md 6.1) in its step loop, against
// a fake fluid and a fake membrane on the in-process transport: a non-finite, mis-sized or
// out-of-range number ends the run with a RunFault naming its *sender*, the step, the field and the
// index, the sender gets ERROR bad_value (or field_mismatch), and nothing bad is forwarded. Also the
// checkpoint's manifest written by the loop, and a CHECKPOINT_DONE naming a path outside.
//
// Mutations watched failing (each applied, test_validate rebuilt and run, reverted):
//   - the hook entry_.node_data(membranes_[i], ...) in StepLoop::step dropped -> MembraneNonFinite*, *NodeCount*
//   - the hook entry_.node_data("fluid", u, ...) dropped                    -> FluidNonFiniteVelocityIsBlamedOnTheFluid
//   - the hook entry_.config(...) in StepLoop::handshake dropped            -> AbsurdConfig* (dt_max = inf passes,
//     5e-324 passes the old dt_ > 0 check; node_count -1 passes)
//   - the length comparison in EntryChecks::node_data dropped               -> MembraneSendingOneNodeAfterAnnouncingTwo
//   - entry_.checkpoint_files bypassed (protocol::read_files used directly) -> CheckpointDoneNamingAPathOutsideIsRefused
//   - io::write_checkpoint_manifest dropped from StepLoop::checkpoint         -> TheCheckpointHasAManifestWithEveryFile
//   - the is_regular_file check of EntryChecks::checkpoint_files dropped      -> CheckpointDoneNamingAFileNotWrittenIsRefused
//   - refuse_oversized_nodes dropped from StepLoop::handshake                 -> NodeArraysBeyondMaxFrameAreRefusedAtConfig
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <thread>

#include "plexus/coupler/step_loop.hpp"
#include "plexus/io/checksum.hpp"
#include "plexus/io/manifest.hpp"
#include "plexus/transport/fake.hpp"

namespace fs = std::filesystem;
using namespace plexus;
using protocol::MessageType;

namespace {

constexpr double dt = 1e-7;
constexpr std::uint64_t session = 0xfeed;
constexpr std::uint64_t bad_step = 1;  // the step whose data a fake spoils
const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();

// How a fake spoils what it sends at bad_step, and what it announces in CONFIG.
struct Spoil {
  std::function<void(std::vector<double>& values, double& time)> data;  // positions+forces or velocities
  std::function<void(protocol::ConfigAccepted&)> config;
  std::string checkpoint_file;  // CHECKPOINT_DONE lists it (the fake writes it when it is plain)
};

// What a fake saw: the ERROR faults it got and the steps of the node data it received.
struct Seen {
  std::mutex mutex;
  std::vector<std::string> faults;
  std::vector<std::uint64_t> data_steps;
  std::vector<double> first_values;
};

void play(transport::Endpoint& link, const Spoil& spoil, Seen& seen) {
  const std::string me = link.role();
  const bool fluid = me == "fluid";
  link.send(transport::coupler_role, protocol::make_hello({me, "fake 1", {"checkpoint", "output"}}));
  std::vector<double> x, f, u;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    auto event = link.poll(std::chrono::milliseconds(50));
    if (!event) continue;
    auto* r = std::get_if<transport::Received>(&*event);
    if (!r) return;
    const protocol::Message& m = r->message;
    const std::uint64_t n = m.header.step;
    double time = m.header.time;
    switch (m.type()) {
      case MessageType::welcome: {
        protocol::ConfigAccepted c{fluid ? 0 : 2, fluid ? dt : 0, me + " ready"};
        if (spoil.config) spoil.config(c);
        link.send(transport::coupler_role, protocol::make_config(c));
        break;
      }
      case MessageType::step:
        if (fluid) {
          link.send(transport::coupler_role, protocol::make_step_done(n + 1, time + dt));
          break;
        }
        x = {1e-6, 2e-6, 3e-6, 4e-6, 5e-6, 6e-6};
        f = {1e-12, 0, 0, 0, 1e-12, 0};
        if (n == bad_step && spoil.data) {
          std::vector<double> both = x;
          both.insert(both.end(), f.begin(), f.end());
          spoil.data(both, time);
          const std::size_t half = both.size() / 2;
          x.assign(both.begin(), both.begin() + static_cast<long>(half));
          f.assign(both.begin() + static_cast<long>(half), both.end());
        }
        link.send(transport::coupler_role, protocol::make_positions_forces(n, time, m.header.dt, x, f));
        break;
      case MessageType::positions_forces: {  // the fluid: velocities per origin
        const auto d = protocol::read_node_data(m);
        {
          std::lock_guard lock(seen.mutex);
          seen.data_steps.push_back(n);
          if (!d.forces.empty()) seen.first_values.push_back(d.forces[0]);
        }
        u.assign(d.positions.size(), 1e-5);
        if (n == bad_step && spoil.data) spoil.data(u, time);
        link.send(transport::coupler_role, protocol::make_velocities(n, time, m.header.dt, u, d.origin));
        break;
      }
      case MessageType::velocities: {
        const auto d = protocol::read_node_data(m);
        {
          std::lock_guard lock(seen.mutex);
          seen.data_steps.push_back(n);
          seen.first_values.push_back(d.velocities.empty() ? 0 : d.velocities[0]);
        }
        link.send(transport::coupler_role, protocol::make_step_done(n + 1, time + m.header.dt));
        break;
      }
      case MessageType::output: link.send(transport::coupler_role, protocol::make_output_done(n, {})); break;
      case MessageType::checkpoint: {
        std::vector<std::string> files;
        if (!spoil.checkpoint_file.empty()) {
          if (spoil.checkpoint_file.find('/') == std::string::npos && spoil.checkpoint_file.rfind("missing_", 0) != 0)
            std::ofstream(fs::path(protocol::read_directory(m)) / spoil.checkpoint_file) << me << " state\n";
          files.push_back(spoil.checkpoint_file);
        }
        link.send(transport::coupler_role, protocol::make_checkpoint_done(n, files));
        break;
      }
      case MessageType::error: {
        std::lock_guard lock(seen.mutex);
        seen.faults.push_back(protocol::read_error(m).fault);
        break;
      }
      case MessageType::bye: link.send(transport::coupler_role, protocol::make_bye("done")); return;
      default: return;  // ABORT
    }
    link.wait_released(std::chrono::milliseconds(1000));
  }
}

Spoil data(std::function<void(std::vector<double>&, double&)> f) {
  Spoil s;
  s.data = std::move(f);
  return s;
}
Spoil config(std::function<void(protocol::ConfigAccepted&)> f) {
  Spoil s;
  s.config = std::move(f);
  return s;
}
Spoil checkpoint_file(std::string name) {
  Spoil s;
  s.checkpoint_file = std::move(name);
  return s;
}

struct Outcome {
  std::optional<coupler::RunFault> fault;
  std::string other_error;
  Seen fluid, membrane;
};

void run(Outcome& o, const fs::path& dir, const Spoil& fluid_spoil, const Spoil& membrane_spoil,
         std::int64_t checkpoint_every = 0, std::size_t max_frame_bytes = std::size_t{1} << 30) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  transport::FakeNetwork net(session);
  auto hub = net.endpoint(transport::coupler_role);
  auto fluid = net.endpoint("fluid");
  auto membrane = net.endpoint("membrane/0");
  coupler::LoopSettings s;
  s.session = session;
  s.participants = {{"fluid", "", {}}, {"membrane/0", "", {}}};
  s.steps = 3;
  s.checkpoint_every = checkpoint_every;
  s.run_directory = dir;
  s.scene_sha256 = std::string(64, 'c');
  s.max_frame_bytes = max_frame_bytes;
  s.connect_timeout = std::chrono::milliseconds(5000);
  s.step_timeout = std::chrono::milliseconds(5000);
  std::thread tf([&] { play(*fluid, fluid_spoil, o.fluid); });
  std::thread tm([&] { play(*membrane, membrane_spoil, o.membrane); });
  coupler::StepLoop loop(*hub, s);
  try {
    loop.handshake();
    loop.run();
  } catch (const coupler::RunFault& f) {
    o.fault = f;
    loop.abort_all(f.origin(), f.what());
  } catch (const std::exception& e) {  // not a RunFault: nobody named
    o.other_error = e.what();
    loop.abort_all("coupler", e.what());
  }
  tf.join();
  tm.join();
}

fs::path scratch(const std::string& name) { return fs::path(PLEXUS_BINARY_DIR) / "test-validate" / name; }

// The run ended by a fault of `origin` at `step` whose message holds every one of `words`, and the
// sender was answered with ERROR `fault`.
void expect_blamed(const Outcome& o, const Seen& sender, const std::string& origin, std::uint64_t step,
                   const std::vector<std::string>& words, const std::string& fault = "bad_value") {
  ASSERT_TRUE(o.fault.has_value()) << "the run was not stopped by a RunFault; " << o.other_error;
  EXPECT_EQ(o.fault->origin(), origin) << o.fault->what();
  EXPECT_EQ(o.fault->step(), step) << o.fault->what();
  for (const auto& w : words) EXPECT_NE(std::string(o.fault->what()).find(w), std::string::npos) << w << ": " << o.fault->what();
  EXPECT_NE(std::find(sender.faults.begin(), sender.faults.end(), fault), sender.faults.end())
      << origin << " got no ERROR " << fault;
}

TEST(EntryChecks, MembraneNonFiniteForceIsBlamedOnTheMembraneAndNotForwarded) {
  Outcome o;
  run(o, scratch("nan-force"), {}, data([](std::vector<double>& v, double&) { v[6 + 4] = nan; }));
  expect_blamed(o, o.membrane, "membrane/0", bad_step, {"forces[4] (node 1, y) = nan", "POSITIONS_FORCES"});
  for (const std::uint64_t n : o.fluid.data_steps) EXPECT_LT(n, bad_step) << "the bad step reached the fluid";
}

TEST(EntryChecks, MembraneNonFinitePositionOrTimeIsBlamedOnTheMembrane) {
  Outcome a;
  run(a, scratch("inf-position"), {}, data([](std::vector<double>& v, double&) { v[2] = inf; }));
  expect_blamed(a, a.membrane, "membrane/0", bad_step, {"positions[2] (node 0, z) = inf"});
  Outcome b;
  run(b, scratch("nan-time"), {}, data([](std::vector<double>&, double& t) { t = nan; }));
  expect_blamed(b, b.membrane, "membrane/0", bad_step, {"time = nan"});
  Outcome c;  // a time far from t_n = n dt
  run(c, scratch("far-time"), {}, data([](std::vector<double>&, double& t) { t += 10 * dt; }));
  expect_blamed(c, c.membrane, "membrane/0", bad_step, {"time ="});
}

TEST(EntryChecks, MembraneSendingOneNodeAfterAnnouncingTwoIsRefused) {
  Outcome o;
  run(o, scratch("short"), {}, data([](std::vector<double>& v, double&) {
        v = {v[0], v[1], v[2], v[6], v[7], v[8]};  // one node of positions and forces
      }));
  expect_blamed(o, o.membrane, "membrane/0", bad_step, {"1 nodes", "2 nodes"}, "field_mismatch");
}

TEST(EntryChecks, FluidNonFiniteVelocityIsBlamedOnTheFluid) {
  Outcome o;
  run(o, scratch("nan-velocity"), data([](std::vector<double>& v, double&) { v[3] = nan; }), {});
  expect_blamed(o, o.fluid, "fluid", bad_step, {"velocities[3] (node 1, x) = nan", "VELOCITIES"});
  for (const std::uint64_t n : o.membrane.data_steps) EXPECT_LT(n, bad_step) << "the bad velocities reached the membrane";
}

TEST(EntryChecks, AbsurdConfigIsRefusedAtTheHandshake) {
  for (const double bad : {inf, nan, 5e-324, -1e-7, 0.0}) {
    Outcome o;
    run(o, scratch("dt-max"), config([bad](protocol::ConfigAccepted& c) { c.dt_max = bad; }), {});
    expect_blamed(o, o.fluid, "fluid", 0, {"dt_max"});
  }
  for (const std::int64_t bad : {std::int64_t{-1}, std::int64_t{0}}) {
    Outcome o;
    run(o, scratch("node-count"), {}, config([bad](protocol::ConfigAccepted& c) { c.node_count = bad; }));
    expect_blamed(o, o.membrane, "membrane/0", 0, {"node_count"});
  }
}

// A membrane whose node arrays would exceed ZMQ_MAXMSGSIZE is refused at CONFIG naming the limit
// (docs/protocol.md 3.5), instead of a "peer lost" at its first POSITIONS_FORCES. Fails with the
// call of refuse_oversized_nodes in StepLoop::handshake dropped (the run then completes).
TEST(EntryChecks, NodeArraysBeyondMaxFrameAreRefusedAtConfig) {
  Outcome o;
  // 3000 nodes: 72000-byte arrays, beyond 64 KiB.
  run(o, scratch("max-frame"), {}, config([](protocol::ConfigAccepted& c) { c.node_count = 3000; }), 0, 65536);
  expect_blamed(o, o.membrane, "membrane/0", 0, {"max_frame = 64 KiB", "3000 nodes"}, "oversized");
  EXPECT_NE(o.fault->fix().find("[coupling] max_frame"), std::string::npos) << o.fault->fix();
  Outcome fits;  // 2 nodes fit
  run(fits, scratch("max-frame-fits"), {}, {}, 0, 65536);
  EXPECT_FALSE(fits.fault.has_value()) << fits.fault->what();
}

TEST(EntryChecks, TheCheckpointHasAManifestWithEveryFile) {
  Outcome o;
  const fs::path dir = scratch("manifest");
  run(o, dir, checkpoint_file("fluid.h5"), checkpoint_file("membrane_0.h5"), 2);
  ASSERT_FALSE(o.fault) << o.fault->what();
  const fs::path cp = dir / "checkpoints" / "step_0000000002";
  const io::CheckpointManifest m = io::read_checkpoint_manifest(cp);
  EXPECT_EQ(m.step, 2);
  EXPECT_EQ(m.dt, dt);
  EXPECT_EQ(m.scene_sha256, std::string(64, 'c'));
  ASSERT_EQ(m.files.size(), 3u);
  EXPECT_EQ(m.files[0].file, "coupler.h5");
  EXPECT_EQ(m.files[1].role, "fluid");
  EXPECT_EQ(m.files[1].sha256, io::sha256_file(cp / "fluid.h5"));
  EXPECT_EQ(m.files[2].role, "membrane/0");
  EXPECT_EQ(m.files[2].file, "membrane_0.h5");
}

TEST(EntryChecks, CheckpointDoneNamingAFileNotWrittenIsRefused) {
  Outcome o;
  run(o, scratch("missing"), checkpoint_file("missing_fluid.h5"), {}, 2);
  expect_blamed(o, o.fluid, "fluid", 2, {"missing_fluid.h5', no such file"});
}

TEST(EntryChecks, CheckpointDoneNamingAPathOutsideIsRefused) {
  Outcome o;
  run(o, scratch("outside"), checkpoint_file("../../escape.h5"), {}, 2);
  expect_blamed(o, o.fluid, "fluid", 2, {"../../escape.h5", "CHECKPOINT_DONE"});
  EXPECT_FALSE(fs::exists(scratch("outside") / "checkpoints" / "latest")) << "an incomplete checkpoint counts";
}

}  // namespace
