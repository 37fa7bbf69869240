// The SIMD collide-and-stream sweep (lbm_sweep.hpp) against the per-cell reference kernels
// (lbm_kernels.hpp) on a random state, for every lattice, collision and forcing, on both AA
// parities, for bricks along each axis, of fluid cells only and with solid lanes (not stored: the
// slots they would write keep their values, checked over the whole array), and odd steps with
// random bounce-back masks (walls closed in the kernel). Each brick streams with
// nine random rows of bricks (the odd step reads and writes the neighbours of lane 0 and lane 7
// in the bricks before and after a row's brick), so every lane shift of every direction is
// checked against the slot the reference computes cell by cell.
// The two kernels order their floating-point operations differently: agreement to 1e-14
// relative to the populations (tens of ulps) is round-off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "plexus/fluid/lbm_sweep.hpp"

namespace plexus::fluid {
namespace {

using kernels::Forcing;
using kernels::lanes;

constexpr std::size_t bricks = 40;
constexpr std::size_t stride = bricks * lanes + 16;

// Storage index of f_i read (write = false) or written by lane l of the brick with rows r, for
// bricks along axis A.
template <class L, bool Even, int A>
std::size_t slot(const kernels::BrickRows& r, int i, int l, bool write) {
  const int o = L::opposite[i];
  if (Even) return (write ? o : i) * stride + r.row[kernels::row_of(0, 0)] + l;
  const int sign = write ? 1 : -1;
  const int ca = L::c[i][A], cb = L::c[i][(A + 1) % 3], cc = L::c[i][(A + 2) % 3];
  return (write ? i : o) * stride + r.row[kernels::row_of(sign * cb, sign * cc)] + l + sign * ca;
}

// walls: odd steps only, random bounce-back masks over the fluid lanes (lbm_sweep.hpp): lane l
// bouncing in direction i reads f_opp(i) from (opp(i), own) and writes f*_i to (opp(i), own).
template <class L, Collision C, Forcing F, bool Even, int A>
void expect_brick_matches_reference(std::uint8_t fluid_lanes, std::mt19937& rng, bool walls = false) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<double> f(stride * L::q), field(3 * stride);
  for (std::size_t x = 0; x < stride; ++x) {
    const double u[3] = {0.05 * unit(rng), 0.05 * unit(rng), 0.05 * unit(rng)};
    for (int i = 0; i < L::q; ++i)
      f[i * stride + x] = kernels::equilibrium<L>(i, 1.0 + 0.01 * unit(rng), u) * (1.0 + 0.05 * unit(rng));
  }
  for (double& v : field) v = 1e-3 * unit(rng);
  // Rows anywhere but the first and last brick, so that the bricks before and after exist.
  kernels::BrickRows rows;
  // Nine distinct rows: a bounce-back lane writes its own brick's slots, which no other row may alias.
  std::vector<std::uint32_t> candidates;
  for (std::size_t k = 1; k + 1 < bricks; ++k) candidates.push_back(static_cast<std::uint32_t>(lanes * k));
  std::shuffle(candidates.begin(), candidates.end(), rng);
  for (int k = 0; k < 9; ++k) rows.row[k] = candidates[k];
  const kernels::Relaxation relax = kernels::relaxation(0.73, 3.0 / 16.0);
  const kernels::BlockForce force{field.data() + 3 * rows.row[kernels::row_of(0, 0)], {2e-4, -1e-4, 3e-4}};

  std::uint8_t bounce[L::q] = {};
  if (walls)
    for (int i = 1; i < L::q; ++i) {
      bounce[i] = static_cast<std::uint8_t>(rng() & rng() & fluid_lanes);
      if (i == 1 || i == 3) bounce[i] = fluid_lanes;  // every fluid lane in one direction: the loads skipped
      // A lane bounces back along A only where its neighbour in the brick is not fluid (that
      // neighbour would write the same slot).
      const int ca = L::c[i][A];
      if (L::c[i][(A + 1) % 3] == 0 && L::c[i][(A + 2) % 3] == 0)
        for (int l = 0; l < lanes; ++l)
          if (l + ca >= 0 && l + ca < lanes && (fluid_lanes >> (l + ca) & 1))
            bounce[i] = static_cast<std::uint8_t>(bounce[i] & ~(1u << l));
    }
  // Where lane l reads f_i and writes f*_i, bounce-back included.
  const auto read = [&](int i, int l) {
    if (bounce[L::opposite[i]] >> l & 1) return i * stride + rows.row[kernels::row_of(0, 0)] + l;
    return slot<L, Even, A>(rows, i, l, false);
  };
  const auto write = [&](int i, int l) {
    if (bounce[i] >> l & 1) return L::opposite[i] * stride + rows.row[kernels::row_of(0, 0)] + l;
    return slot<L, Even, A>(rows, i, l, true);
  };

  const std::vector<double> initial = f;
  std::vector<double> reference = f;
  for (int l = 0; l < lanes; ++l) {
    double cell[L::q], g[3];
    for (int i = 0; i < L::q; ++i) cell[i] = initial[read(i, l)];
    const std::size_t own = rows.row[kernels::row_of(0, 0)] + l;
    for (int a = 0; a < 3; ++a) g[a] = force.body[a] + (F == Forcing::Field ? field[3 * own + a] : 0.0);
    if constexpr (C == Collision::BGK)
      kernels::collide_bgk<L>(cell, relax, F == Forcing::None ? nullptr : g);
    else
      kernels::collide_trt<L>(cell, relax, F == Forcing::None ? nullptr : g);
    // Solid lanes are computed but not stored: their slots keep what they held.
    if (fluid_lanes >> l & 1)
      for (int i = 0; i < L::q; ++i) reference[write(i, l)] = cell[i];
  }

  kernels::collide_stream_brick<L, C, F, Even, A>(kernels::Sweep{f.data(), stride}, rows, fluid_lanes, relax, force,
                                                  walls ? bounce : nullptr);

  double worst = 0, moved = 0;
  for (std::size_t k = 0; k < f.size(); ++k) {
    worst = std::max(worst, std::abs(f[k] - reference[k]));
    moved = std::max(moved, std::abs(initial[k] - reference[k]));
  }
  EXPECT_LT(worst, 1e-14) << L::name << (C == Collision::BGK ? " BGK" : " TRT") << " forcing " << int(F)
                          << (Even ? " even" : " odd") << " step, fluid lanes " << int(fluid_lanes) << ", axis " << A
                          << (walls ? ", with walls" : "");
  EXPECT_GT(moved, 1e-3);  // the step changed the state: the comparison is not of untouched arrays
}

template <class L, Collision C, int A>
void expect_all_variants(std::mt19937& rng) {
  for (std::uint8_t fluid_lanes : {std::uint8_t{0xff}, std::uint8_t{0b10110010}}) {
    expect_brick_matches_reference<L, C, Forcing::None, true, A>(fluid_lanes, rng);
    expect_brick_matches_reference<L, C, Forcing::None, false, A>(fluid_lanes, rng);
    expect_brick_matches_reference<L, C, Forcing::Uniform, true, A>(fluid_lanes, rng);
    expect_brick_matches_reference<L, C, Forcing::Uniform, false, A>(fluid_lanes, rng);
    expect_brick_matches_reference<L, C, Forcing::Field, true, A>(fluid_lanes, rng);
    expect_brick_matches_reference<L, C, Forcing::Field, false, A>(fluid_lanes, rng);
    expect_brick_matches_reference<L, C, Forcing::None, false, A>(fluid_lanes, rng, true);
    expect_brick_matches_reference<L, C, Forcing::Field, false, A>(fluid_lanes, rng, true);
  }
}

template <class L, Collision C>
void expect_all_axes(std::mt19937& rng) {
  expect_all_variants<L, C, 0>(rng);
  expect_all_variants<L, C, 1>(rng);
  expect_all_variants<L, C, 2>(rng);
}

TEST(LbmSweep, MatchesThePerCellReferenceKernelsToRoundOff) {
  std::mt19937 rng(20240611);
  expect_all_axes<D3Q19, Collision::BGK>(rng);
  expect_all_axes<D3Q19, Collision::TRT>(rng);
  expect_all_axes<D3Q27, Collision::BGK>(rng);
  expect_all_axes<D3Q27, Collision::TRT>(rng);
}

}  // namespace
}  // namespace plexus::fluid
