// The seed's stiff zebrafish cell next to a wall (docs/validation.md, "Mesh spacing and wall gap of
// a stiff membrane"): with its mesh edge near dx the flow around it stays the flow, and plexus check
// warns about the two settings that break that, a mesh much finer than dx and a node within half a
// cell of a wall.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "test_coupled_support.hpp"

namespace fs = std::filesystem;
using namespace plexus::test;

namespace {

// The probe channel (test_coupled_support.hpp, SeedChannel: the zebrafish scenes' fluid) with the seed's
// cell, implicit update, its rim `gap` from the wall y = 0 (centre 3 um + gap: the cell's half-height
// in y is 3 um).
std::string scene_text(int subdivisions, double gap_um, const std::string& duration) {
  SeedChannel c;
  c.name = "stiff-cell-at-wall";
  c.subdivisions = subdivisions;
  c.center_y_um = 3.0 + gap_um;
  c.duration = c.interval = duration;
  c.fluid_output = "[\"velocity\"]";
  return seed_channel_scene(c);
}

fs::path write_scene(const fs::path& dir, const std::string& text) {
  fs::create_directories(dir);
  std::ofstream(dir / "scene.toml") << text;
  return dir / "scene.toml";
}

double max_speed(const fs::path& file) {
  const std::vector<double> u = read_dataset(file, "velocity");
  double m = 0;
  for (std::size_t i = 0; i + 2 < u.size(); i += 3) m = std::max(m, std::hypot(u[i], u[i + 1], u[i + 2]));
  return m;
}

// The largest speed in the fluid at the end of a 0.25 ms run (585 steps) over that of the developed
// flow the cell is released into (the output at t = 0, before any membrane force).
double speed_ratio(const std::string& name, int subdivisions, double gap_um) {
  const fs::path dir = fresh_directory(name);
  const fs::path scene = write_scene(dir, scene_text(subdivisions, gap_um, "0.25 ms"));
  EXPECT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", (dir / "run").string()}, dir / "run.log",
                std::chrono::seconds(240)),
            0)
      << read_text(dir / "run.log");
  const std::vector<fs::path> frames = fluid_frames(dir / "run");
  if (frames.size() < 2) {
    ADD_FAILURE() << "expected the fluid at t = 0 and at the end in " << dir / "run";
    return 1e9;
  }
  const double before = max_speed(frames.front()), after = max_speed(frames.back());
  std::printf("%s: max |u| %.1f um/s at t = 0, %.1f um/s at 0.25 ms\n", name.c_str(), before * 1e6, after * 1e6);
  return after / before;
}

// The seed's cell (162 nodes, implicit update) carried at 600 um/s (10 x the seed's inlet) onto the
// upstream tip of a pillar, its rim 0.5 um from it; repulsion off. `time_and_output` and `contact`
// complete the scene.
std::string pillar_probe(const std::string& time_and_output, const std::string& contact) {
  return std::string(R"([scene]
name = "pillar-probe"
[domain]
dx = "1 um"
size = ["40 um", "20 um", "6 um"]
[geometry]
shape = "pillars"
[[geometry.pillars]]
center = ["26 um", "10 um"]
radius = "3 um"
[boundaries]
x = "inlet-outlet"
y = "walls"
z = "walls"
peak_velocity = "600 um/s"
[fluid]
lattice = "D3Q19"
collision = "TRT"
density = "1025 kg/m^3"
viscosity = "1.2 mPa*s"
tau = 2.0
[membrane]
law = "skalak"
parameters = "seed"
update = "implicit"
[[cells]]
shape = "zebrafish"
subdivisions = 2
center = ["17.5 um", "10.3 um", "3 um"]
)") + time_and_output + "[contact]\nwalls = false\n" + contact;
}

}  // namespace

// Mesh edge ~1 dx (162 nodes), rim 0.6 dx from the wall: the fastest fluid stays within the cell's
// blockage of the channel (the cell fills 12 % of its cross-section; without the wall the largest
// speed rises from 61 to 75-82 um/s, measured): bound 1.5 times the developed flow's maximum.
// Measured 1.29 (78.6 um/s). Kills the mesh at 642 nodes (edge 0.5 dx): watched, subdivisions = 3 at
// this gap gives 170 um/s (2.8 times; 5 to 15 times at 0.5-0.3 dx over 0.25-2 ms, validation.md).
TEST(StiffCellAtWall, FlowStaysTheFlowWithMeshEdgeNearDx) {
  EXPECT_LT(speed_ratio("stiff-wall-coarse", 2, 0.6), 1.5);
}

// The seed's cell carried at 600 um/s (10 x the seed's inlet) onto the upstream tip of a pillar,
// its rim 0.5 um from it at the start, repulsion off: the smallest node-wall distance (walls.csv,
// each ms for 4 ms). Without a wall gap the flow presses it to 0.27 um (measured); with
// [contact] wall_gap = "0.5 um" the cell is held as a whole and no node comes closer than the gap
// but for a drift: a node held at n.u = 0 that slides along the pillar's staircase, where the
// trilinear distance field's gradient is not that of the path, loses distance to second order in
// its step (u dt < 1e-3 um); measured 1e-4 um over the 4 ms (1.4e-3 without the direct forcing),
// bound 0.01 um (0.01 dx). The direct forcing of the held cell (its fluid stopped with it) lowers the
// jet between the cell and the pillar: the largest speed in the fluid at 4 ms is 0.78 of the free
// run's (4 990 um/s; the flow's own 915), 0.92 with the hold alone; bound 0.85, between the two.
// Kills (checked): the hold switched off in plexus-fluid (0.27 um); the direct forcing dropped (0.92).
TEST(StiffCellAtWall, WallGapHoldsTheCellOffAPillar) {
  struct Result {
    double distance_um, speed;
  };
  const auto smallest_distance = [](const std::string& name, const std::string& contact) {
    const fs::path dir = fresh_directory(name);
    const std::string text = pillar_probe("[time]\nduration = \"4 ms\"\n[output]\ninterval = \"1 ms\"\nfluid = [\"velocity\"]\n", contact);
    const fs::path scene = write_scene(dir, text);
    EXPECT_EQ(run({program("plexus").string(), "run", scene.string(), "--out", (dir / "run").string()}, dir / "run.log",
                  std::chrono::seconds(300)),
              0)
        << read_text(dir / "run.log");
    const auto rows = read_csv_rows(dir / "run" / "walls.csv");
    EXPECT_EQ(rows.size(), 5u) << "walls.csv: one row per ms";
    double smallest = 1e9;
    for (const auto& r : rows) smallest = std::min(smallest, r.at(1));
    const std::vector<fs::path> frames = fluid_frames(dir / "run");
    return Result{smallest * 1e6, frames.empty() ? 0.0 : max_speed(frames.back())};
  };
  const Result free = smallest_distance("pillar-no-gap", ""), held = smallest_distance("pillar-gap", "wall_gap = \"0.5 um\"\n");
  std::printf("smallest node-pillar distance: %.4f um free, %.4f um with wall_gap = 0.5 um; largest speed at 4 ms "
              "%.0f and %.0f um/s\n",
              free.distance_um, held.distance_um, free.speed * 1e6, held.speed * 1e6);
  EXPECT_LT(free.distance_um, 0.4) << "the scene must press the cell onto the pillar";
  EXPECT_GT(held.distance_um, 0.5 - 0.01);
  EXPECT_LT(held.speed, 0.85 * free.speed);
}

// A restart from a checkpoint taken while the cell is held on the pillar (from its first step)
// reproduces the uninterrupted run's cell and fluid to the bit: the direct forcing the held cell
// still owes the fluid is in fluid.h5 (on several ranks in fluid_hold.h5 beside the rank files).
// Kills (checked): hold_forces left out of fluid.h5 (one rank), fluid_hold.h5 not written (two).
void restart_held_cell(const std::string& name, const std::vector<std::string>& ranks) {
  const fs::path dir = fresh_directory(name);
  const fs::path scene = write_scene(
      dir, pillar_probe("[time]\nsteps = 400\n[output]\nevery = 200\nfluid = [\"velocity\"]\ncells = true\n"
                        "[checkpoint]\nevery = 200\n",
                        "wall_gap = \"0.5 um\"\n"));
  const fs::path whole = dir / "whole", resumed = dir / "resumed";
  std::vector<std::string> first{program("plexus").string(), "run", scene.string(), "--out", whole.string()};
  first.insert(first.end(), ranks.begin(), ranks.end());
  ASSERT_EQ(run(first, dir / "whole.log", std::chrono::seconds(120)), 0) << read_text(dir / "whole.log");
  ASSERT_EQ(read_text(whole / "checkpoints" / "latest"), "step_0000000200\n");
  copy_run(whole, resumed, {"cells_00000400.h5", "fluid_00000400.h5"});
  std::vector<std::string> again{program("plexus").string(), "run", "--restart", resumed.string()};
  again.insert(again.end(), ranks.begin(), ranks.end());
  ASSERT_EQ(run(again, dir / "restart.log", std::chrono::seconds(120)), 0) << read_text(dir / "restart.log");
  EXPECT_NE(read_text(whole / "fluid.log").find("held 0.5 dx off the walls"), std::string::npos);
  for (const auto& [file, dataset] : {std::pair{"cells_00000400.h5", "/cell_0/positions"},
                                      std::pair{"fluid_00000400.h5", "/velocity"}})
    EXPECT_EQ(read_dataset(whole / file, dataset), read_dataset(resumed / file, dataset)) << file;
}

TEST(StiffCellAtWall, RestartOfAHeldCellIsBitIdentical) { restart_held_cell("held-restart", {}); }

#ifdef PLEXUS_MPIEXEC
TEST(StiffCellAtWall, RestartOfAHeldCellOnTwoFluidRanksIsBitIdentical) {
  restart_held_cell("held-restart-ranks", {"--fluid-ranks", "2"});
}
#endif

// wall_gap needs the cells' reference meshes in the fluid's WELCOME (docs/protocol.md 4.1.2, 1.3):
// a coupler started by hand on a run directory without them (no `plexus meshes`) gets an ERROR from
// the fluid naming the cause and both fixes, and every process exits non-zero.
// Kills (checked): the fluid not reading the meshes at the handshake (it fails only at the first step,
// with a node count that names neither fix).
TEST(StiffCellAtWall, WallGapWithoutReferenceMeshesIsRefused) {
  const fs::path dir = fresh_directory("wall-gap-no-meshes");
  std::string text = scene_text(2, 1.0, "0.05 ms");
  text += "[contact]\nwall_gap = \"0.5 um\"\n";
  const fs::path scene = write_scene(dir, text);
  const std::string endpoint = "ipc://" + (dir / "coupler.sock").string();
  Child coupler({program("plexus-coupler").string(), "--scene", scene.string(), "--out", (dir / "run").string(),
                 "--endpoint", endpoint},
                dir / "coupler.log");
  Child fluid({program("plexus-fluid").string(), "--connect", endpoint}, dir / "fluid.log");
  Child membrane({program("plexus-membrane").string(), "--connect", endpoint, "--connect-timeout", "5"},
                 dir / "membrane.log");
  EXPECT_NE(fluid.wait(std::chrono::seconds(60)), 0) << read_text(dir / "fluid.log");
  EXPECT_NE(coupler.wait(std::chrono::seconds(30)), 0) << read_text(dir / "coupler.log");
  EXPECT_NE(membrane.wait(std::chrono::seconds(30)), 0) << read_text(dir / "membrane.log");
  const std::string log = read_text(dir / "fluid.log");
  EXPECT_NE(log.find("carried no reference meshes"), std::string::npos) << log;
  EXPECT_NE(log.find("run with plexus run"), std::string::npos) << log;
  EXPECT_NE(log.find("or remove wall_gap"), std::string::npos) << log;
}

// plexus check names both causes, and is silent for the resolved cell.
TEST(StiffCellAtWall, CheckWarnsAboutFineMeshAndWallGap) {
  const fs::path dir = fresh_directory("stiff-wall-check");
  auto check = [&](int subdivisions, double gap, const std::string& name) {
    const fs::path scene = write_scene(dir / name, scene_text(subdivisions, gap, "1 ms"));
    EXPECT_EQ(run({program("plexus").string(), "check", scene.string()}, dir / (name + ".log")), 0);
    return read_text(dir / (name + ".log"));
  };
  const std::string fine = check(3, 0.6, "fine");
  EXPECT_NE(fine.find("mean mesh edge is 0.5"), std::string::npos) << fine;
  const std::string close = check(2, 0.3, "close");
  EXPECT_NE(close.find("within 0.5 dx of a wall"), std::string::npos) << close;
  EXPECT_EQ(close.find("mean mesh edge"), std::string::npos) << close;
  const std::string resolved = check(2, 0.6, "resolved");
  EXPECT_EQ(resolved.find("warning: cell"), std::string::npos) << resolved;
}
