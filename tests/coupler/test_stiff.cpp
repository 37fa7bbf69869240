// A capsule a hundred times stiffer in area than in shear, through the three processes
// (docs/validation.md, "Stiff membranes"): the implicit update with the fluid's step mobility
// (membrane/mobility.hpp) reproduces the explicit run at a time step 12.5 times smaller. Where
// plexus check refuses the explicit update, and that it blows up there: test_explicit_limit.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus::test;

namespace {

// Skalak ks = 0.312 mN/m, ka = 31.2 mN/m (C = 100), r = 4.5 um, 642 nodes, 24^3 box between walls
// moving at -+34.7 mm/s (gamma = 2892 1/s, Ca = mu gamma r / ks = 0.05), D3Q19 TRT.
std::string scene_text(const std::string& update, double tau, double ks_factor) {
  char text[2048];
  std::snprintf(text, sizeof text, R"toml([scene]
name = "stiff-capsule"
[domain]
dx = "1 um"
size = ["24 um", "24 um", "24 um"]
[geometry]
shape = "box"
[boundaries]
x = "periodic"
y = "periodic"
z = "moving-walls"
wall_velocity = "34.7 mm/s"
[fluid]
lattice = "D3Q19"
collision = "TRT"
density = "1025 kg/m^3"
viscosity = "1.2 mPa*s"
tau = %.17g
[membrane]
law = "skalak"
parameters = "custom"
ks = "%.17g mN/m"
ka = "31.2 mN/m"
update = "%s"
[[cells]]
shape = "sphere"
radius = "4.5 um"
subdivisions = 3
center = ["12 um", "12 um", "12 um"]
[time]
duration = "0.2 ms"
[output]
interval = "0.02 ms"
)toml",
                tau, 0.312 * ks_factor, update.c_str());
  return text;
}

fs::path write_scene(const fs::path& dir, const std::string& text) {
  fs::create_directories(dir);
  std::ofstream(dir / "scene.toml") << text;
  return dir / "scene.toml";
}

// D at t = 0, 0.02, ..., 0.2 ms of the explicit update at tau = 0.52 (dt = 5.69e-9 s, 35 122 steps,
// area margin 6.8 dt; plexus run of this scene with update = "explicit", tau = 0.52, at commit
// c0cbd41; docs/validation.md, "Stiff membranes").
constexpr double explicit_d[] = {0.0000, 0.0094, 0.0354, 0.0621, 0.0838, 0.0988,
                                 0.1079, 0.1129, 0.1157, 0.1173, 0.1184};
constexpr int col_time = 0, col_volume = 4, col_area = 5, col_taylor = 7;

}  // namespace

// The implicit update at tau = 0.75 against the explicit D(t) at tau = 0.52. The two differ by the
// lattice's compressibility under the capsule's Laplace pressure (about 70 Pa inside against
// rho cs^2 = 17 kPa at tau = 1), an O(dt^2) effect: measured D error at 0.2 ms +0.25 %, +1.6 %,
// +6.0 % at tau 0.6, 0.75, 1 (quadratic in tau - 1/2), and the implicit update reproduces the
// explicit run to 4 digits at the same dt (validation.md). Tolerance: 2.5 % + 0.001, 1.6 x the
// estimate at tau = 0.75. Kills: ks x 1.5 (D falls by about a quarter; checked). Explicit Euler at
// tau = 0.75 (step number 0.023) runs too and gives D = 0.1201 at 0.2 ms against the implicit 0.1203.
TEST(StiffMembrane, ImplicitUpdateMatchesTheSmallStepExplicitRun) {
  for (double ks_factor : {1.0, 1.5}) {
    const fs::path dir = fresh_directory(ks_factor == 1.0 ? "stiff-implicit" : "stiff-implicit-ks1.5");
    const fs::path scene = write_scene(dir, scene_text("implicit", 0.75, ks_factor));
    const fs::path out = dir / "run";
    ASSERT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", out.string()}, dir / "plexus.log",
                  std::chrono::seconds(150)),
              0)
        << read_text(dir / "plexus.log");
    const auto rows = read_csv_rows(out / "cell_0.csv");
    ASSERT_EQ(rows.size(), std::size(explicit_d));
    double worst = 0;
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const double error = std::abs(rows[k][col_taylor] - explicit_d[k]) - 0.025 * explicit_d[k];
      worst = std::max(worst, error);
    }
    if (ks_factor == 1.0) {
      EXPECT_LE(worst, 0.001) << "D(t) off the explicit reference";
      for (const auto& row : rows) {
        EXPECT_NEAR(row[col_volume] / rows.front()[col_volume], 1.0, 0.002) << "volume at t = " << row[col_time];
        EXPECT_NEAR(row[col_area] / rows.front()[col_area], 1.0, 0.01) << "area at t = " << row[col_time];
      }
    } else {
      EXPECT_GT(worst, 0.001) << "ks x 1.5 still matches: the test does not see the shear modulus";
    }
  }
}
