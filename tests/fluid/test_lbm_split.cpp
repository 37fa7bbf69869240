// Split steps (FluidSolver::begin_step, finish_step; lbm_solver.cpp, "Split steps"): after
// begin_step() the moments of every touched cell are those of the whole step, and after
// finish_step() every population is, bit for bit. Force blobs sit at the inlet, the outlet, the
// moving lid, a sphere, pillars and across periodic faces, on both AA parities, for bricks along
// each axis, both lattices and both collisions. The boxes are large enough that the near half
// leaves most bricks to the far half, which the test checks.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "test_lbm_scenes.hpp"

namespace plexus::fluid {
namespace {

using testing::box;
using testing::inlet_scene;
using testing::periodic_scene;

// Adds a force to every fluid cell within sqrt(r2) cells of `centre` (wrapped on periodic axes):
// r2 = 6 a blob like an immersed-boundary stencil's, r2 = 0 one lone cell.
void push_blob(FluidSolver& s, const std::array<int, 3>& centre, int r2) {
  const Geometry& g = s.geometry();
  const int n[3] = {g.nx, g.ny, g.nz};
  for (int dz = -2; dz <= 2; ++dz)
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        if (dx * dx + dy * dy + dz * dz > r2) continue;
        int p[3] = {centre[0] + dx, centre[1] + dy, centre[2] + dz};
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
          if (g.faces[2 * a].kind == BoundaryKind::Periodic) p[a] = (p[a] + n[a]) % n[a];
          inside = inside && p[a] >= 0 && p[a] < n[a];
        }
        if (!inside) continue;
        const std::int32_t cell = s.fluid_index()[g.index(p[0], p[1], p[2])];
        if (cell >= 0) s.force_field().add(cell, 1e-4 * (1 + dx), -2e-4 * (1 + dy), 5e-5 * (2 + dz));
      }
}

void expect_split_is_whole(const Geometry& geo, const std::vector<std::array<int, 3>>& blobs, int r2,
                           const char* scene) {
  for (LatticeKind lattice : {LatticeKind::D3Q19, LatticeKind::D3Q27})
    for (Collision collision : {Collision::BGK, Collision::TRT})
      for (int axis : {0, 1, 2}) {
        const std::string what = std::string(scene) + (lattice == LatticeKind::D3Q19 ? " D3Q19" : " D3Q27") +
                                 (collision == Collision::BGK ? " BGK" : " TRT") + " axis " + std::to_string(axis);
        FluidParams p;
        p.lattice = lattice;
        p.collision = collision;
        p.tau = 0.7;
        p.body_force = {1e-6, 0, 0};
        p.brick_axis = axis;
        const auto whole = make_solver(geo, p), split = make_solver(geo, p);
        bool far_left_behind = false;
        for (std::size_t t = 0; t < 2 * blobs.size() + 1; ++t) {
          push_blob(*whole, blobs[t % blobs.size()], r2);
          push_blob(*split, blobs[t % blobs.size()], r2);
          whole->step();
          split->begin_step();
          ASSERT_EQ(split->steps_done(), whole->steps_done()) << what;
          for (std::int32_t cell : split->force_field().touched) {
            ASSERT_EQ(split->velocity(cell), whole->velocity(cell)) << what << " step " << t << " cell " << cell;
            ASSERT_EQ(split->density(cell), whole->density(cell)) << what << " step " << t << " cell " << cell;
          }
          // Somewhere the split step has not arrived yet: the near half is not the whole box.
          const std::int32_t far = split->fluid_index()[geo.index(geo.nx - 1 - blobs[t % blobs.size()][0] / 2,
                                                                  geo.ny / 2, 0)];
          if (far >= 0 && split->velocity(far) != whole->velocity(far)) far_left_behind = true;
          split->finish_step();
          const auto a = whole->populations(), b = split->populations();
          ASSERT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << what << " step " << t;
          whole->force_field().clear();
          split->force_field().clear();
        }
        EXPECT_TRUE(far_left_behind) << what << ": the near half swept the whole box";
      }
}

TEST(LbmSplitStep, GivesTheWholeStepAtInletOutletLidAndSphere) {
  // 63 x 39 x 33; sphere at (27, 18, 15), radius 9.6; y periodic.
  expect_split_is_whole(inlet_scene(3), {{1, 5, 5}, {61, 20, 30}, {40, 19, 16}, {20, 0, 2}, {62, 38, 32}}, 6,
                        "inlet scene");
}

TEST(LbmSplitStep, GivesTheWholeStepAcrossPeriodicFacesAndPillars) {
  // 57 x 30 x 27, x and z periodic; pillars at (15, 12), radius 7.5, and (42, 18), radius 6.
  expect_split_is_whole(periodic_scene(3), {{0, 25, 0}, {56, 3, 13}, {28, 15, 26}, {23, 12, 13}}, 6,
                        "periodic scene");
}

// One touched cell: its moments need the most around it where they come from afar, at the outlet
// (the donor's neighbours and links) and across a periodic face (the partner's links).
TEST(LbmSplitStep, GivesTheWholeStepForLoneCellsAtTheOutletAndPeriodicFaces) {
  expect_split_is_whole(inlet_scene(3), {{62, 10, 10}, {62, 0, 32}, {62, 20, 0}}, 0, "inlet scene, lone cells");
  expect_split_is_whole(periodic_scene(3), {{0, 25, 13}, {56, 2, 26}, {30, 1, 0}}, 0, "periodic scene, lone cells");
}

TEST(LbmSplitStep, WithNothingTouchedTheFarHalfDoesTheWholeStep) {
  const Geometry geo = periodic_scene(2);
  FluidParams p;
  p.body_force = {1e-5, 0, 0};
  const auto whole = make_solver(geo, p), split = make_solver(geo, p);
  for (int t = 0; t < 3; ++t) {
    whole->step();
    split->begin_step();
    split->finish_step();
  }
  const auto a = whole->populations(), b = split->populations();
  EXPECT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end()));
}

TEST(LbmSplitStep, RefusesToStepAgainBeforeTheSplitStepIsFinished) {
  const auto s = make_solver(box(16, 16, 16), FluidParams{});
  EXPECT_THROW(s->finish_step(), std::logic_error);
  s->begin_step();
  EXPECT_THROW(s->step(), std::logic_error);
  EXPECT_THROW(s->begin_step(), std::logic_error);
  s->finish_step();
  EXPECT_NO_THROW(s->step());
}

}  // namespace
}  // namespace plexus::fluid
