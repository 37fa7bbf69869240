// The coupled capsule scene (configs/capsule_shear.toml) through the three processes:
// `plexus run` on this machine, and a run stopped after a checkpoint and restarted.
#include <gtest/gtest.h>
#include <signal.h>

#include <cmath>
#include <thread>

#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus::test;
using namespace std::chrono_literals;

namespace {

// The numbers of configs/capsule_shear.toml.
constexpr double viscosity = 1.2e-3;   // Pa s
constexpr double wall_speed = 0.17;    // m/s, walls at z = 0 and z = H move at -+ wall_speed
constexpr double height = 24e-6;       // m
constexpr double radius = 4.5e-6;      // m
constexpr double ks = 1.53e-3;         // N/m
constexpr double dx = 1e-6;            // m
constexpr double dt = 0.5 / 3 * dx * dx / (viscosity / 1025);  // s, tau = 1
constexpr double shear_rate = 2 * wall_speed / height;          // 1/s
constexpr double capillary = viscosity * shear_rate * radius / ks;  // Ca = mu gamma r / ks (§1)

// Columns of cell_<id>.csv (io::cell_metrics_columns).
constexpr std::size_t col_time = 0, col_volume = 4, col_taylor = 7;

std::string snapshot(const char* kind, std::int64_t step) {
  char name[64];
  std::snprintf(name, sizeof name, "%s_%08lld.h5", kind, static_cast<long long>(step));
  return name;
}

TEST(CapsuleShear, DeformsAsSmallDeformationTheoryAndStaysInTheFluid) {
  ASSERT_NEAR(capillary, 0.05, 1e-3) << "the scene is meant to run at Ca = 0.05";
  const fs::path dir = fresh_directory("capsule-shear");
  constexpr std::int64_t steps = 600, every = 100;
  const fs::path scene = capsule_scene(dir, steps, every, 0);
  const fs::path out = dir / "run";
  ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", out.string()}, dir / "plexus.log"), 0)
      << read_text(dir / "plexus.log");
  EXPECT_FALSE(fs::exists(out / "coupler.sock")) << "the coupler's ipc socket file outlived the run";

  const auto rows = read_csv_rows(out / "cell_0.csv");
  ASSERT_EQ(rows.size(), std::size_t(steps / every + 1));
  // Volume: the IBM velocity is divergence-free only to the lattice's accuracy; 1 % over the run.
  const double v0 = rows.front()[col_volume];
  EXPECT_NEAR(v0, 4.0 / 3.0 * M_PI * std::pow(radius, 3), 0.02 * v0) << "icosphere of 642 nodes";
  for (const auto& r : rows) EXPECT_NEAR(r[col_volume] / v0, 1.0, 0.01) << "at t = " << r[col_time];

  // Taylor deformation at gamma t = 1.2: the capsule has passed the start-up (D ~ gamma t / 2
  // would be 0.6) and sits near its steady value; small-deformation theory gives
  // D = 25/4 Ca = 0.31 (validation-data.md §2). Accepted: within a factor 2.
  const double gamma_t = shear_rate * rows.back()[col_time];
  ASSERT_NEAR(gamma_t, shear_rate * steps * dt, 1e-9);
  const double d_theory = 25.0 / 4.0 * capillary;
  const double d = rows.back()[col_taylor];
  EXPECT_GT(d, 0.5 * d_theory) << "gamma t = " << gamma_t;
  EXPECT_LT(d, 2.0 * d_theory) << "gamma t = " << gamma_t;
  // D grows monotonically through the start-up.
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_GT(rows[i][col_taylor], rows[i - 1][col_taylor] - 1e-3);

  // Every node of every snapshot strictly between the walls, at least 2 lattice cells away.
  for (std::int64_t step = 0; step <= steps; step += every) {
    const auto x = read_dataset(out / snapshot("cells", step), "/cell_0/positions");
    ASSERT_EQ(x.size(), 642u * 3);
    for (std::size_t i = 2; i < x.size(); i += 3) {
      EXPECT_GT(x[i], 2 * dx) << "node " << i / 3 << " at step " << step;
      EXPECT_LT(x[i], height - 2 * dx) << "node " << i / 3 << " at step " << step;
    }
  }
}

// A run stopped after its checkpoint at N/2 and restarted with `plexus run --restart` ends
// with the same bits as the uninterrupted run, and its series read as if never interrupted.
TEST(CapsuleShear, RestartFromCheckpointIsBitIdentical) {
  const fs::path dir = fresh_directory("capsule-restart");
  constexpr std::int64_t steps = 200, every = 50, checkpoint = 100;
  const fs::path scene = capsule_scene(dir, steps, every, checkpoint);
  const fs::path whole = dir / "whole", resumed = dir / "resumed";
  ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", whole.string()}, dir / "whole.log"), 0)
      << read_text(dir / "whole.log");

  {
    Child first({program("plexus").string(), "run", scene.string(), "--out", resumed.string()}, dir / "first.log");
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (!fs::exists(resumed / "checkpoints" / "latest") && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(5ms);
    ASSERT_TRUE(fs::exists(resumed / "checkpoints" / "latest")) << read_text(dir / "first.log");
    first.signal(SIGTERM);  // the launcher stops the three processes
    first.wait(30s);
  }
  EXPECT_EQ(read_text(resumed / "checkpoints" / "latest"), "step_0000000100\n");
  for (const char* part : {"fluid.h5", "membrane_0.h5", "coupler.h5"})
    EXPECT_TRUE(fs::exists(resumed / "checkpoints" / "step_0000000100" / part)) << part;
  ASSERT_EQ(run({program("plexus").string(), "run", "--restart", resumed.string()}, dir / "restart.log"), 0)
      << read_text(dir / "restart.log");

  const auto x_whole = read_dataset(whole / snapshot("cells", steps), "/cell_0/positions");
  const auto x_resumed = read_dataset(resumed / snapshot("cells", steps), "/cell_0/positions");
  ASSERT_EQ(x_whole.size(), x_resumed.size());
  for (std::size_t i = 0; i < x_whole.size(); ++i) ASSERT_EQ(x_whole[i], x_resumed[i]) << "node coordinate " << i;
  const auto u_whole = read_dataset(whole / snapshot("fluid", steps), "/velocity");
  const auto u_resumed = read_dataset(resumed / snapshot("fluid", steps), "/velocity");
  ASSERT_EQ(u_whole.size(), u_resumed.size());
  for (std::size_t i = 0; i < u_whole.size(); ++i) ASSERT_EQ(u_whole[i], u_resumed[i]) << "velocity component " << i;
  // The CSV series holds each output time once, with the same 17-digit values.
  EXPECT_EQ(read_text(whole / "cell_0.csv"), read_text(resumed / "cell_0.csv"));
  // The snapshot indices reference each output step as often as those of the uninterrupted run.
  const auto count = [](const std::string& text, const std::string& word) {
    std::size_t n = 0;
    for (auto at = text.find(word); at != std::string::npos; at = text.find(word, at + 1)) ++n;
    return n;
  };
  for (const char* kind : {"cells", "fluid"}) {
    const std::string index = std::string(kind) + ".xdmf";
    const std::string a = read_text(whole / index), b = read_text(resumed / index);
    for (std::int64_t step = 0; step <= steps; step += every) {
      const std::string file = snapshot(kind, step);
      EXPECT_GT(count(a, file), 0u) << index << " misses " << file;
      EXPECT_EQ(count(a, file), count(b, file)) << index << " of the restarted run, " << file;
    }
  }
}

}  // namespace
