// Strangers against real programs (issue 12; docs/protocol.md 4.1.1, 8.1): a run of plexus-coupler
// and plexus-fluid started by `plexus run`, with a stranger that connects to its endpoint during
// the run and sends foreign bytes, HELLO, CONFIG, ABORT and BYE naming the fluid, then leaves,
// writes the same fields, bit for bit, as the undisturbed run and ends with status 0. The run
// directory is created 0700 and its logs 0600 (or as --run-dir-mode says).
// Each test names the mutation it was watched failing under.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstring>
#include <fstream>
#include <thread>

#include <zmq.hpp>

#include "plexus/protocol/codec.hpp"
#include "plexus/protocol/messages.hpp"
#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus;
using namespace plexus::test;
using namespace std::chrono_literals;

namespace {

constexpr int steps = 4000, every = 1000;

// Plane Poiseuille flow, fluid only, long enough (a few seconds) for a stranger to act mid-run.
fs::path channel_scene(const fs::path& dir) {
  const fs::path scene = dir / "channel.toml";
  std::ofstream(scene) << box_channel_scene("guard-channel", R"(["16 um", "4 um", "10 um"])", "TRT", "1.0", "60 um/s")
                       << "[time]\nsteps = " << steps << "\n[output]\nevery = " << every
                       << "\nfluid = [\"velocity\"]\n";
  return scene;
}

std::string snapshot(int step) {
  char name[64];
  std::snprintf(name, sizeof name, "fluid_%08d.h5", step);
  return name;
}

unsigned mode_of(const fs::path& p) {
  struct stat st{};
  return stat(p.c_str(), &st) == 0 ? (st.st_mode & 0777) : 01000u;
}

// A stranger on the run's ipc endpoint: foreign bytes, then messages naming the fluid, with the
// session the coupler printed in its log, then it leaves.
void stranger_visits(const std::string& endpoint, std::uint64_t session) {
  zmq::context_t ctx;
  for (const std::string id : {"intruder", "fluid"}) {  // "fluid" is held by the real one: ZeroMQ ignores it
    zmq::socket_t s(ctx, zmq::socket_type::dealer);
    s.set(zmq::sockopt::routing_id, id);
    s.set(zmq::sockopt::linger, 0);
    s.connect(endpoint);
    std::this_thread::sleep_for(100ms);
    (void)s.send(zmq::str_buffer("GET / HTTP/1.0\r\n\r\n"), zmq::send_flags::dontwait);
    std::uint64_t sequence = 0;
    for (protocol::Message m : {protocol::make_hello({"fluid", "intruder", {}}),
                                protocol::make_config({0, 1e-9, "forged"}),
                                protocol::make_abort({"fluid", "forged: the fluid diverged"}),
                                protocol::make_bye("forged")}) {
      m.header.session = m.type() == protocol::MessageType::hello ? 0 : session;
      m.header.sequence = sequence++;
      const protocol::Frames f = protocol::encode(m);
      for (std::size_t i = 0; i < f.count(); ++i)
        (void)s.send(zmq::buffer(f.frame(i).data(), f.frame(i).size()),
                     (i + 1 < f.count() ? zmq::send_flags::sndmore : zmq::send_flags::none) | zmq::send_flags::dontwait);
    }
    std::this_thread::sleep_for(200ms);
  }
}

std::uint64_t session_in(const std::string& log) {
  const auto at = log.find("(session ");
  return at == std::string::npos ? 0 : std::stoull(log.substr(at + 9));
}

}  // namespace

// Watched failing (this session): with `if (!from_participant(*event))` in StepLoop::wait_for made
// `if (false)` (the launcher exits 1: "run aborted: intruder at step N").
TEST(Guard, StrangerDuringALiveRunLeavesItBitIdentical) {
  const fs::path dir = fresh_directory("guard-stranger");
  const fs::path scene = channel_scene(dir);
  const fs::path quiet = dir / "quiet", visited = dir / "visited";
  ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", quiet.string()}, dir / "quiet.log", 60s), 0)
      << read_text(dir / "quiet.log");
  Child launcher({program("plexus").string(), "run", scene.string(), "--out", visited.string()}, dir / "visited.log");
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (!fs::exists(visited / snapshot(every)) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(5ms);
  ASSERT_TRUE(fs::exists(visited / snapshot(every))) << read_text(dir / "visited.log");
  const bool mid_run = !fs::exists(visited / snapshot(steps));
  stranger_visits("ipc://" + (visited / "coupler.sock").string(), session_in(read_text(visited / "coupler.log")));
  const int status = launcher.wait(60s);
  const std::string output = read_text(dir / "visited.log");
  ASSERT_EQ(status, 0) << output;
  EXPECT_TRUE(mid_run) << "the run ended before the stranger came: lengthen it";
  EXPECT_NE(read_text(visited / "coupler.log").find("not a participant of this run"), std::string::npos)
      << read_text(visited / "coupler.log");
  for (int n = 0; n <= steps; n += every) {
    const auto a = read_dataset(quiet / snapshot(n), "/velocity");
    const auto b = read_dataset(visited / snapshot(n), "/velocity");
    ASSERT_EQ(a.size(), b.size()) << snapshot(n);
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double))) << snapshot(n) << " differs";
  }
}

// Watched failing (this session): with the launcher's mkdir(out, dir_mode) replaced by
// fs::create_directories(out) (mode 0755 under umask 022).
TEST(Guard, RunDirectoryIsPrivateAndLogsAreTheOwners) {
  const fs::path dir = fresh_directory("guard-modes");
  const fs::path scene = dir / "short.toml";
  std::ofstream(scene) << box_channel_scene("guard-short", R"(["8 um", "4 um", "8 um"])", "TRT", "1.0", "60 um/s")
                       << "[time]\nsteps = 5\n";
  ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", (dir / "a").string()}, dir / "a.log", 60s), 0)
      << read_text(dir / "a.log");
  EXPECT_EQ(mode_of(dir / "a"), 0700u);
  for (const char* log : {"coupler.log", "fluid.log"}) EXPECT_EQ(mode_of(dir / "a" / log), 0600u) << log;
  ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", (dir / "b").string(), "--run-dir-mode",
                 "0750"},
                dir / "b.log", 60s),
            0)
      << read_text(dir / "b.log");
  EXPECT_EQ(mode_of(dir / "b"), 0750u);
  EXPECT_NE(run({program("plexus").string(), "run", scene.string(), "--out", (dir / "c").string(), "--run-dir-mode",
                 "rwx"},
                dir / "c.log", 60s),
            0);
  EXPECT_NE(read_text(dir / "c.log").find("--run-dir-mode"), std::string::npos) << read_text(dir / "c.log");
}
