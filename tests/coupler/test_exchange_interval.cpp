// Exchanging with the membranes every k fluid steps (docs/protocol.md 4.2.2; issue 10, item 3): the
// fluid holds the membrane forces for k steps while it moves its copy of the nodes, and answers with
// the mean velocity. Checked against k = 1 through the three processes.
#include <gtest/gtest.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <regex>

#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus::test;

namespace {

fs::path write_scene(const fs::path& dir, const std::string& text) {
  fs::create_directories(dir);
  std::ofstream(dir / "scene.toml") << text;
  return dir / "scene.toml";
}

// configs/capsule_shear.toml for `exchanges` exchanges of k steps, outputs every `every` exchanges.
fs::path capsule_every(const fs::path& dir, std::int64_t k, std::int64_t exchanges, std::int64_t every,
                       const std::string& update = "explicit") {
  const fs::path path = capsule_scene(dir, exchanges, every, 0, "");
  toml::table scene = toml::parse_file(path.string());
  scene.insert_or_assign("coupling", toml::table{{"exchange_interval", k}});
  scene["membrane"].as_table()->insert_or_assign("update", update);
  std::ofstream(path) << scene << "\n";
  return path;
}

constexpr int col_volume = 4, col_taylor = 7;

}  // namespace

// Without cells nothing is held: k = 4 is the same 48 lattice steps as k = 1, stepped in fours, and
// the velocity fields at the same lattice steps are bit-identical. Kills: a fluid that runs k - 1
// steps per exchange (fields differ, the inlet flow is still developing; checked).
TEST(ExchangeInterval, FluidAloneIsBitIdentical) {
  std::vector<std::vector<fs::path>> frames;
  for (const int k : {1, 4}) {
    const fs::path dir = fresh_directory("exchange-fluid-" + std::to_string(k));
    std::string text = box_channel_scene("exchange-fluid", "[\"16 um\", \"8 um\", \"8 um\"]", "TRT", "1.0", "100 um/s");
    text += "[time]\nsteps = " + std::to_string(48 / k) + "\n[output]\nevery = " + std::to_string(12 / k) +
            "\nfluid = [\"velocity\"]\n[coupling]\nexchange_interval = " + std::to_string(k) + "\n";
    const fs::path scene = write_scene(dir, text);
    ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", (dir / "run").string()}, dir / "run.log"), 0)
        << read_text(dir / "run.log");
    frames.push_back(fluid_frames(dir / "run"));
  }
  ASSERT_EQ(frames[0].size(), 5u);
  ASSERT_EQ(frames[1].size(), frames[0].size());
  for (std::size_t i = 0; i < frames[0].size(); ++i)
    EXPECT_EQ(read_dataset(frames[0][i], "velocity"), read_dataset(frames[1][i], "velocity")) << "output " << i;
}

// The capsule in shear (Ca = 0.05, explicit Euler, S = 0.0088) over 1200 lattice steps (gamma t = 2.4),
// k = 4 against k = 1 at the same lattice steps. The held forces are stale by up to k - 1 steps: the
// error of D is first order in k - 1, measured 1.5e-4 (k - 1) at its largest (gamma t ~ 0.5-1, D
// rising fastest) for k = 2 to 16 and 3e-5 (k - 1) at steady state; bound 1e-3 at k = 4 (2.2 times
// the estimate). Volume: the fluid moves its copy of the nodes, so the membrane lands where the
// spread forces did and the volume follows k = 1 to 1e-5 (measured 2e-6). Kills: forces spread at
// X_n for all k steps, the nodes moved only at the exchange (the first version: checked, the volume
// check fails; D off by 9.8e-4 here, 2.4e-3 over 2400 steps).
TEST(ExchangeInterval, CapsuleInShearFollowsEveryStepExchange) {
  std::vector<std::vector<std::vector<double>>> series;
  for (const std::int64_t k : {1, 4}) {
    const fs::path dir = fresh_directory("exchange-capsule-" + std::to_string(k));
    const fs::path scene = capsule_every(dir, k, 1200 / k, 120 / k);
    ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", (dir / "run").string()}, dir / "run.log",
                  std::chrono::seconds(200)),
              0)
        << read_text(dir / "run.log");
    if (k > 1) {
      EXPECT_NE(read_text(dir / "run" / "coupler.log").find("every 4 fluid steps"), std::string::npos);
    }
    series.push_back(read_csv_rows(dir / "run" / "cell_0.csv"));
  }
  const auto& one = series[0];
  const auto& four = series[1];
  ASSERT_EQ(one.size(), 11u);
  ASSERT_EQ(four.size(), one.size());
  double worst = 0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_DOUBLE_EQ(four[i][0], one[i][0]) << "output times";
    worst = std::max(worst, std::abs(four[i][col_taylor] - one[i][col_taylor]));
    EXPECT_NEAR(four[i][col_volume] / one[i][col_volume], 1.0, 1e-5) << "volume at output " << i;
  }
  std::printf("k = 4 against k = 1: largest |D difference| %.2e (D at the end %.4f)\n", worst, one.back()[col_taylor]);
  EXPECT_LT(worst, 1e-3);
  EXPECT_GT(worst, 0.0) << "k = 4 equals k = 1 to the bit: the forces were not held";
}

// plexus check: "auto" picks the largest k <= 64 with S_k = k (k+1)/2 S <= 1/2; an explicit scene
// whose exchange interval puts S_k at or above 2 is refused, naming the exchange interval.
// Kills: S_k taken as k S (auto picks k = 56, S_56 = 14 by the test's formula; checked).
TEST(ExchangeInterval, CheckChoosesAndBoundsTheInterval) {
  const fs::path dir = fresh_directory("exchange-check");
  const fs::path scene = capsule_scene(dir, 100, 0, 0, "");
  toml::table t = toml::parse_file(scene.string());
  t.insert_or_assign("coupling", toml::table{{"exchange_interval", "auto"}});
  std::ofstream(dir / "auto.toml") << t << "\n";
  ASSERT_EQ(run({program("plexus").string(), "check", (dir / "auto.toml").string()}, dir / "auto.log"), 0)
      << read_text(dir / "auto.log");
  const std::string log = read_text(dir / "auto.log");
  std::smatch s, e;
  ASSERT_TRUE(std::regex_search(log, s, std::regex("explicit step number S = (\\S+) "))) << log;
  ASSERT_TRUE(std::regex_search(log, e, std::regex("exchange every (\\d+) fluid steps \\(auto\\)"))) << log;
  const double S = std::stod(s[1]);
  const double k = std::stod(e[1]);
  EXPECT_LE(k * (k + 1) / 2 * S, 0.5);
  EXPECT_GT((k + 1) * (k + 2) / 2 * S, 0.5);
  EXPECT_GT(k, 1.0);

  t.insert_or_assign("coupling", toml::table{{"exchange_interval", 30}});  // S_30 = 465 S = 4.1
  std::ofstream(dir / "thirty.toml") << t << "\n";
  EXPECT_NE(run({program("plexus").string(), "check", (dir / "thirty.toml").string()}, dir / "thirty.log"), 0);
  const std::string refused = read_text(dir / "thirty.log");
  EXPECT_NE(refused.find("step number is S_30 = "), std::string::npos) << refused;
  EXPECT_NE(refused.find("lower [coupling] exchange_interval"), std::string::npos) << refused;
}

// A restart of a k = 4 run from its checkpoint at exchange 25 (lattice step 100; the AA pattern's
// parity and the fluid's lattice step count come back from fluid.h5) reproduces the uninterrupted
// run's cells and fluid at exchange 50 to the bit. Kills: a fluid that restores its step count as
// the coupling step (the parity of the streaming pattern flips: fields differ).
TEST(ExchangeInterval, RestartIsBitIdentical) {
  const fs::path dir = fresh_directory("exchange-restart");
  const fs::path scene = capsule_every(dir, 4, 50, 25);
  {
    toml::table t = toml::parse_file(scene.string());
    t.insert_or_assign("checkpoint", toml::table{{"every", 25}});
    std::ofstream(scene) << t << "\n";
  }
  const fs::path whole = dir / "whole", resumed = dir / "resumed";
  ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", whole.string()}, dir / "whole.log"), 0)
      << read_text(dir / "whole.log");
  ASSERT_EQ(read_text(whole / "checkpoints" / "latest"), "step_0000000025\n");
  copy_run(whole, resumed, {"cells_00000050.h5", "fluid_00000050.h5"});
  ASSERT_EQ(run({program("plexus").string(), "run", "--restart", resumed.string()}, dir / "restart.log"), 0)
      << read_text(dir / "restart.log");
  for (const auto& [file, name] : {std::pair{"cells_00000050.h5", "/cell_0/positions"},
                                   std::pair{"fluid_00000050.h5", "/velocity"}})
    EXPECT_EQ(read_dataset(whole / file, name), read_dataset(resumed / file, name)) << file;
  EXPECT_EQ(read_text(whole / "cell_0.csv"), read_text(resumed / "cell_0.csv"));
}
