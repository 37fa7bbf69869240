// CURVE between the real programs: plexus-coupler with coupling.curve = true and an allow-list
// holding the fluid's public key; a second fluid-role process with a key not on the list is
// refused (the CURVE handshake fails, it exits naming the allow-list), the allowed fluid runs the
// scene to a clean end.
#include <gtest/gtest.h>

#include <fstream>

#include "plexus/transport/curve.hpp"
#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus;
using namespace plexus::test;
using namespace std::chrono_literals;

namespace {

void write_key_pair(const fs::path& secret, const transport::CurveKeyPair& keys) {
  transport::write_key_file(secret.string(), keys.secret_key, "secret key");
  transport::write_key_file(secret.string() + ".pub", keys.public_key, "public key");
}

// Plane Poiseuille flow (configs/channel_poiseuille.toml, shortened), fluid only, CURVE on with
// the fluid's public key allowed. The [coupling] section comes last, so keys can be appended.
std::string curve_channel_scene() {
  return box_channel_scene("curve-channel", R"(["16 um", "4 um", "10 um"])", "TRT", "1.0", "60 um/s") + R"([time]
steps = 20
[coupling]
connect_timeout = "30 s"
curve = true
server_key = "coupler.key"
allowed_keys = ["fluid.key.pub"]
)";
}

TEST(CurveCoupledRun, AllowedFluidRunsUnknownKeyIsRefused) {
  const fs::path dir = fresh_directory("curve-coupled");
  write_key_pair(dir / "coupler.key", transport::generate_curve_keypair());
  write_key_pair(dir / "fluid.key", transport::generate_curve_keypair());
  write_key_pair(dir / "stranger.key", transport::generate_curve_keypair());
  std::ofstream(dir / "scene.toml") << curve_channel_scene();
  const std::string endpoint = "ipc://" + (dir / "coupler.sock").string();
  Child coupler({program("plexus-coupler").string(), "--scene", (dir / "scene.toml").string(), "--out",
                 (dir / "run").string(), "--endpoint", endpoint},
                dir / "coupler.log");
  auto fluid = [&](const std::string& key) {
    return std::vector<std::string>{program("plexus-fluid").string(), "--connect", endpoint, "--curve-key",
                                    (dir / key).string(), "--server-key", (dir / "coupler.key.pub").string(),
                                    "--connect-timeout", "3"};
  };
  const int stranger = run(fluid("stranger.key"), dir / "stranger.log", 20s);
  const std::string stranger_log = read_text(dir / "stranger.log");
  EXPECT_NE(stranger, -1) << stranger_log;
  EXPECT_NE(stranger, 0) << stranger_log;
  EXPECT_NE(stranger_log.find("authentication refused"), std::string::npos) << stranger_log;
  EXPECT_NE(stranger_log.find("allowed_keys"), std::string::npos) << "the fix names the allow-list\n" << stranger_log;

  ASSERT_EQ(run(fluid("fluid.key"), dir / "fluid.log", 30s), 0) << read_text(dir / "fluid.log");
  EXPECT_EQ(coupler.wait(20s), 0) << read_text(dir / "coupler.log");
  const std::string coupler_log = read_text(dir / "coupler.log");
  // The coupler logs the refused key (its ZAP handler). Watched failing (this session): with the
  // `if (!allowed)` block of ZmqRouter::answer_zap removed (no such line in coupler.log).
  const std::string stranger_key = transport::read_key_file((dir / "stranger.key.pub").string());
  EXPECT_NE(coupler_log.find("refused a connection"), std::string::npos) << coupler_log;
  EXPECT_NE(coupler_log.find("authentication refused: CURVE public key " + stranger_key), std::string::npos)
      << coupler_log;
  const auto joined = coupler_log.find("fluid joined");
  ASSERT_NE(joined, std::string::npos) << coupler_log;
  EXPECT_EQ(coupler_log.find("fluid joined", joined + 1), std::string::npos) << "only the allowed fluid joins\n"
                                                                             << coupler_log;
  EXPECT_TRUE(fs::exists(dir / "run" / "summary.txt"));
}

// `plexus run` with CURVE on starts the participants with their keys from [coupling]
// (fluid_key) and the coupler's public key; without fluid_key it refuses to start anything.
TEST(CurveCoupledRun, LauncherGivesTheParticipantsTheirKeys) {
  const fs::path dir = fresh_directory("curve-launcher");
  write_key_pair(dir / "coupler.key", transport::generate_curve_keypair());
  write_key_pair(dir / "fluid.key", transport::generate_curve_keypair());
  const std::string scene = curve_channel_scene();
  std::ofstream(dir / "without_key.toml") << scene;
  std::ofstream(dir / "with_key.toml") << scene << "fluid_key = \"fluid.key\"\n";
  const fs::path plexus = program("plexus");
  EXPECT_NE(run({plexus.string(), "run", (dir / "without_key.toml").string(), "--out", (dir / "a").string()},
                dir / "a.log", 30s),
            0);
  const std::string refused = read_text(dir / "a.log");
  EXPECT_NE(refused.find("coupling.fluid_key"), std::string::npos) << refused;
  EXPECT_FALSE(fs::exists(dir / "a" / "coupler.log")) << "nothing was started";
  ASSERT_EQ(run({plexus.string(), "run", (dir / "with_key.toml").string(), "--out", (dir / "b").string()},
                dir / "b.log", 30s),
            0)
      << read_text(dir / "b.log");
  EXPECT_NE(read_text(dir / "b" / "coupler.log").find("fluid joined"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "b" / "summary.txt"));
}

}  // namespace
