// The SIMD collide-and-stream sweep (lbm_sweep.hpp) against the per-cell reference kernels
// (lbm_kernels.hpp) on a random state, for every lattice, collision, with and without force,
// on both AA parities. The odd step streams through a random link table that is valid for
// the AA pattern (each cell owns its Q slots: a permutation per direction pair, the inverse
// for the opposite direction), with runs of consecutive targets, split runs and gathered
// blocks mixed.
// The two kernels order their floating-point operations differently: agreement to 1e-14
// relative to the populations (tens of ulps) is round-off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <vector>

#include "plexus/fluid/lbm_sweep.hpp"

namespace plexus::fluid {
namespace {

using kernels::lanes;

template <class L>
struct State {
  std::size_t blocks, n, stride;
  std::vector<double> f, g;
  std::vector<std::uint32_t> link, run;
  std::vector<kernels::SplitRun> split;
};

// Populations near equilibrium at rho ~ 1, |u| ~ 0.05, force density ~ 1e-3, and a link table
// whose permutations keep runs of lanes consecutive cells for half of the blocks.
template <class L>
State<L> random_state(std::size_t blocks, std::mt19937& rng) {
  State<L> s;
  s.blocks = blocks;
  s.n = blocks * lanes;
  s.stride = s.n + 16;
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  s.f.assign(s.stride * L::q, 0.0);
  for (std::size_t x = 0; x < s.n; ++x) {
    const double u[3] = {0.05 * unit(rng), 0.05 * unit(rng), 0.05 * unit(rng)};
    for (int i = 0; i < L::q; ++i)
      s.f[i * s.stride + x] = kernels::equilibrium<L>(i, 1.0 + 0.01 * unit(rng), u) * (1.0 + 0.05 * unit(rng));
  }
  s.g.resize(3 * s.n);
  for (double& v : s.g) v = 1e-3 * unit(rng);
  s.link.assign(s.stride * L::q, 0);
  for (std::size_t x = 0; x < s.n; ++x) s.link[x] = static_cast<std::uint32_t>(x);  // rest: stays
  for (int i = 1; i < L::q; ++i) {
    const int o = L::opposite[i];
    if (o < i) continue;
    // Block-wise: runs of consecutive targets shifted by 1 or 2 cells (misaligned, as the
    // neighbours of a fluid row; the last block wraps: a split run), or aligned blocks; in the
    // first half of the blocks these are permuted, every other one with its lanes shuffled
    // (element by element) or rotated (a split run). The second half keeps blocks of runs.
    const int shift = i % 3;
    std::vector<std::uint32_t> target(s.n), block_order(blocks);
    std::iota(block_order.begin(), block_order.end(), 0u);
    if (shift == 0) std::shuffle(block_order.begin(), block_order.begin() + blocks / 2, rng);
    for (std::size_t b = 0; b < blocks; ++b) {
      std::vector<std::uint32_t> lane(lanes);
      std::iota(lane.begin(), lane.end(), 0u);
      const bool irregular = shift == 0 && b < blocks / 2;
      if (irregular && b % 2) std::shuffle(lane.begin(), lane.end(), rng);
      if (irregular && b % 4 == 2) std::rotate(lane.begin(), lane.begin() + 3, lane.end());
      for (int l = 0; l < lanes; ++l) target[b * lanes + l] = (block_order[b] * lanes + lane[l] + shift) % s.n;
    }
    for (std::size_t x = 0; x < s.n; ++x) {
      s.link[i * s.stride + x] = static_cast<std::uint32_t>(i * s.stride + target[x]);
      s.link[o * s.stride + target[x]] = static_cast<std::uint32_t>(o * s.stride + x);
    }
  }
  kernels::build_run_table(s.link.data(), L::q, s.stride, blocks, s.run, s.split);
  return s;
}

template <class L, Collision C, bool Forced, bool Even>
void expect_sweep_matches_reference(std::mt19937& rng) {
  State<L> s = random_state<L>(24, rng);
  // Odd steps take all three paths: blocks of vector runs, split blocks of masked runs, and
  // in those directions element by element.
  std::size_t run_blocks = 0;
  for (std::size_t b = 0; b < s.blocks; ++b) run_blocks += s.run[b * L::q] < kernels::split_tag;
  ASSERT_GT(run_blocks, 0u);
  ASSERT_LT(run_blocks, s.blocks);
  ASSERT_TRUE(std::any_of(s.split.begin(), s.split.end(), [](const kernels::SplitRun& r) { return r.mask[0] == 0; }));
  ASSERT_TRUE(std::any_of(s.split.begin(), s.split.end(), [](const kernels::SplitRun& r) { return r.mask[1] != 0; }));
  const kernels::Relaxation r = kernels::relaxation(0.73, 3.0 / 16.0);
  const kernels::BlockForce force{s.g.data(), {2e-4, -1e-4, 3e-4}};

  const std::vector<double> initial = s.f;
  std::vector<double> reference = s.f;
  for (std::size_t x = 0; x < s.n; ++x) {
    double cell[L::q], g[3];
    for (int i = 0; i < L::q; ++i)
      cell[i] = reference[Even ? i * s.stride + x : s.link[L::opposite[i] * s.stride + x]];
    for (int a = 0; a < 3; ++a) g[a] = force.body[a] + s.g[3 * x + a];
    if constexpr (C == Collision::BGK)
      kernels::collide_bgk<L>(cell, r, Forced ? g : nullptr);
    else
      kernels::collide_trt<L>(cell, r, Forced ? g : nullptr);
    for (int i = 0; i < L::q; ++i) reference[Even ? L::opposite[i] * s.stride + x : s.link[i * s.stride + x]] = cell[i];
  }

  const kernels::Streaming streaming{s.f.data(), s.link.data(), s.run.data(), s.split.data(), s.stride, s.blocks};
  for (std::size_t b = 0; b < s.blocks; ++b) kernels::collide_stream_block<L, C, Forced, Even>(streaming, b, r, force);

  double worst = 0, moved = 0;
  for (std::size_t k = 0; k < s.f.size(); ++k) {
    worst = std::max(worst, std::abs(s.f[k] - reference[k]));
    moved = std::max(moved, std::abs(initial[k] - reference[k]));
  }
  EXPECT_LT(worst, 1e-14) << L::name << (C == Collision::BGK ? " BGK" : " TRT") << (Forced ? " forced" : "")
                          << (Even ? " even" : " odd") << " step";
  EXPECT_GT(moved, 1e-3);  // the step changed the state: the comparison is not of untouched arrays
}

template <class L, Collision C>
void expect_all_variants(std::mt19937& rng) {
  expect_sweep_matches_reference<L, C, false, true>(rng);
  expect_sweep_matches_reference<L, C, false, false>(rng);
  expect_sweep_matches_reference<L, C, true, true>(rng);
  expect_sweep_matches_reference<L, C, true, false>(rng);
}

TEST(LbmSweep, MatchesThePerCellReferenceKernelsToRoundOff) {
  std::mt19937 rng(20240611);
  expect_all_variants<D3Q19, Collision::BGK>(rng);
  expect_all_variants<D3Q19, Collision::TRT>(rng);
  expect_all_variants<D3Q27, Collision::BGK>(rng);
  expect_all_variants<D3Q27, Collision::TRT>(rng);
}

}  // namespace
}  // namespace plexus::fluid
