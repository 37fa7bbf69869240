// The explicit membrane update's limit on the seed's own cell (docs/validation.md, "Stability map";
// issue 10, item 4, the reduced map of the default tests): plexus check refuses explicit Euler at an
// explicit step number S >= 2 (membrane/mobility.hpp), and there it does blow up; just below, it is
// accepted and runs, and agrees with the implicit update at the same step.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus::test;

namespace {

// The probe channel with the seed's cell and moduli (162 nodes) on its axis (test_coupled_support.hpp,
// SeedChannel), 0.5 ms. S = 2.37 at tau = 2 and 1.78 at tau = 1.8 (S grows as dt^2 ~ (tau - 1/2)^2).
std::string scene_text(double tau, const std::string& update) {
  SeedChannel c;
  c.name = "explicit-limit";
  c.tau = tau;
  c.update = update;
  return seed_channel_scene(c);
}

fs::path write_scene(const fs::path& dir, const std::string& text) {
  fs::create_directories(dir);
  std::ofstream(dir / "scene.toml") << text;
  return dir / "scene.toml";
}

constexpr int col_x = 1, col_volume = 4, col_cross_section = 6;

}  // namespace

// tau = 2, S = 2.37: refused, naming the step number and the fix; started anyway (the three programs
// by hand, as plexus run would not), the fluid stops at its Mach limit within some hundred steps
// (measured: step 100 of 1171). Kills: the refusal threshold raised to 3 (accepted; checked).
TEST(ExplicitLimit, SeedCellAboveTheLimitIsRefusedAndBlowsUp) {
  const fs::path dir = fresh_directory("explicit-limit-refused");
  const fs::path scene = write_scene(dir, scene_text(2.0, "explicit"));
  EXPECT_NE(run({program("plexus").string(), "check", scene.string()}, dir / "check.log"), 0);
  const std::string log = read_text(dir / "check.log");
  EXPECT_NE(log.find("explicit membrane update is unstable: its step number is S = 2.3"), std::string::npos) << log;
  EXPECT_NE(log.find("update = \"implicit\""), std::string::npos) << log;

  const std::string endpoint = "ipc://" + (dir / "coupler.sock").string();
  Child coupler({program("plexus-coupler").string(), "--scene", scene.string(), "--out", (dir / "run").string(),
                 "--endpoint", endpoint},
                dir / "coupler.log");
  Child fluid({program("plexus-fluid").string(), "--connect", endpoint}, dir / "fluid.log");
  Child membrane({program("plexus-membrane").string(), "--connect", endpoint}, dir / "membrane.log");
  EXPECT_NE(coupler.wait(std::chrono::seconds(120)), 0) << "explicit Euler at S = 2.37 ran through";
  fluid.wait(std::chrono::seconds(20));
  membrane.wait(std::chrono::seconds(20));
  const std::string fluid_log = read_text(dir / "fluid.log");
  EXPECT_NE(fluid_log.find("fluid unstable"), std::string::npos) << fluid_log;
}

// tau = 1.8, S = 1.78: accepted with a warning (S >= 1: the fastest mode oscillates as it decays),
// runs 0.5 ms (1171 steps) and agrees with the implicit update at the same tau: at the same step the
// two schemes differ by the implicit correction M (F(X+) - F(X)) dt, small for a cell this close to
// equilibrium (item 2 of issue 10 measured equality to every printed digit at tau 0.51). Tolerances:
// centroid travel 1 %, cross-section and volume 1e-4 of their value (their changes over 0.5 ms are
// 3e-5 and 1e-4). Kills: the refusal threshold lowered to 1.5 (refused; checked).
TEST(ExplicitLimit, SeedCellBelowTheLimitRunsAndAgreesWithImplicit) {
  std::vector<std::vector<std::vector<double>>> series;
  for (const std::string update : {"explicit", "implicit"}) {
    const fs::path dir = fresh_directory("explicit-limit-" + update);
    const fs::path scene = write_scene(dir, scene_text(1.8, update));
    ASSERT_EQ(run({program("plexus").string(), "check", scene.string()}, dir / "check.log"), 0)
        << read_text(dir / "check.log");
    if (update == "explicit") {
      const std::string log = read_text(dir / "check.log");
      EXPECT_NE(log.find("warning: the explicit step number S = 1.7"), std::string::npos) << log;
    }
    ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", (dir / "run").string()},
                  dir / "run.log", std::chrono::seconds(180)),
              0)
        << read_text(dir / "run.log");
    series.push_back(read_csv_rows(dir / "run" / "cell_0.csv"));
  }
  const auto& ex = series[0];
  const auto& im = series[1];
  ASSERT_EQ(ex.size(), im.size());
  ASSERT_EQ(ex.size(), 6u);
  const double travel = im.back()[col_x] - im.front()[col_x];
  EXPECT_GT(travel, 0.015e-6) << "the cell must move with the flow (about 50 um/s x 0.5 ms)";
  for (std::size_t k = 0; k < ex.size(); ++k) {
    EXPECT_NEAR(ex[k][col_x] - ex.front()[col_x], im[k][col_x] - im.front()[col_x], 0.01 * travel) << "row " << k;
    EXPECT_NEAR(ex[k][col_cross_section] / im[k][col_cross_section], 1.0, 1e-4) << "row " << k;
    EXPECT_NEAR(ex[k][col_volume] / im[k][col_volume], 1.0, 1e-4) << "row " << k;
    EXPECT_NEAR(ex[k][col_volume] / ex.front()[col_volume], 1.0, 1e-3) << "volume, row " << k;
  }
}
