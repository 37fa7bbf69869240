// The fast collide-and-stream sweep: the kernels of lbm_kernels.hpp rewritten to update
// `lanes` consecutive fluid cells at once, one SIMD lane per cell, over the structure-of-arrays
// populations f[i * stride + cell]. Same equations, same AA pattern (see lbm_solver.cpp):
//   even step: read (cell, i), write the post-collision f*_i to (cell, opposite(i));
//   odd step:  read link[opposite(i) * stride + cell], write f*_i to link[i * stride + cell].
// The velocity loop is unrolled at compile time (for_each_velocity), so c_i . u folds to
// additions of the components that are non-zero, and every lattice, collision and the
// with/without-force choice is its own kernel without a branch inside. Results agree with
// the per-cell reference kernels to round-off (tests/fluid/test_lbm_sweep.cpp).
#pragma once
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

#include "plexus/fluid/lattice.hpp"
#include "plexus/fluid/lbm_kernels.hpp"
#include "plexus/fluid/solver.hpp"

namespace plexus::fluid::kernels {

inline constexpr int lanes = 8;  // one AVX-512 register of doubles (two AVX2 registers)
using Lanes = double __attribute__((vector_size(lanes * sizeof(double))));

// body(std::integral_constant<int, i>) for i = 0 .. Q-1, expanded at compile time.
template <int Q, class F>
inline void for_each_velocity(F&& body) {
  [&]<int... I>(std::integer_sequence<int, I...>) {
    (body(std::integral_constant<int, I>{}), ...);
  }(std::make_integer_sequence<int, Q>{});
}

// sum_a c_a v_a for a velocity of {-1, 0, 1}^3: additions only, in the reference's order.
template <class L, int I>
inline Lanes dot_c(const Lanes* v) {
  Lanes s = Lanes{} + 0.0;
  for_each_velocity<3>([&](auto a) {
    if constexpr (L::c[I][a] == 1) s += v[a];
    if constexpr (L::c[I][a] == -1) s -= v[a];
  });
  return s;
}

// Force density of `lanes` cells, uniform body force plus the immersed-boundary field.
struct BlockForce {
  const double* field;  // 3 per fluid cell, zero where untouched (ForceField::g)
  double body[3];
};

// Collision of `lanes` cells in place; eqs. and references as in lbm_kernels.hpp.
template <class L, Collision C, bool Forced>
inline void collide_block(Lanes (&f)[L::q], const Relaxation& r, const Lanes* g) {
  Lanes rho = f[0], j[3] = {Lanes{} + 0.0, Lanes{} + 0.0, Lanes{} + 0.0};
  for_each_velocity<L::q>([&](auto i) {  // eqs. 5-6
    if constexpr (i > 0) rho += f[i];
    for_each_velocity<3>([&](auto a) {
      if constexpr (L::c[i][a] == 1) j[a] += f[i];
      if constexpr (L::c[i][a] == -1) j[a] -= f[i];
    });
  });
  if constexpr (Forced)
    for (int a = 0; a < 3; ++a) j[a] += 0.5 * g[a];
  const Lanes inv_rho = 1.0 / rho;
  const Lanes u[3] = {j[0] * inv_rho, j[1] * inv_rho, j[2] * inv_rho};
  const Lanes uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
  const Lanes base = 1.0 - 1.5 * uu;  // eq. 3 without the c_i terms
  Lanes ug = Lanes{} + 0.0;           // u . g of eq. 4
  if constexpr (Forced) ug = u[0] * g[0] + u[1] * g[1] + u[2] * g[2];
  const double wp = r.omega_plus, wm = C == Collision::TRT ? r.omega_minus : r.omega_plus;
  const double sp = 1.0 - 0.5 * wp, sm = 1.0 - 0.5 * wm;

  // Rest population: symmetric, c = 0.
  {
    const Lanes feq = L::w[0] * rho * base;
    f[0] += -wp * (f[0] - feq);
    if constexpr (Forced) f[0] += sp * (L::w[0] * (-3.0 * ug));
  }
  // Each pair (i, opposite(i)) once: c_opp = -c_i, so c.u and c.g change sign and the
  // equilibrium and source split into the even part (e) and the odd part (o) of the pair.
  for_each_velocity<L::q>([&](auto i) {
    constexpr int o = L::opposite[i];
    if constexpr (i > 0 && i < o) {
      constexpr double w = L::w[i];
      const Lanes cu = dot_c<L, i>(u);
      const Lanes wrho = w * rho;
      const Lanes eq_e = wrho * (base + 4.5 * cu * cu), eq_o = wrho * (3.0 * cu);
      const Lanes f_e = 0.5 * (f[i] + f[o]), f_o = 0.5 * (f[i] - f[o]);
      Lanes even = -wp * (f_e - eq_e), odd = -wm * (f_o - eq_o);
      if constexpr (Forced) {  // eq. 4: w [3 (c - u) . g + 9 (c.u)(c.g)], even and odd parts
        const Lanes cg = dot_c<L, i>(g);
        even += sp * (w * (9.0 * cu * cg - 3.0 * ug));
        odd += sm * (w * (3.0 * cg));
      }
      f[i] += even + odd;
      f[o] += even - odd;
    }
  });
}

// The odd step streams through the link table. Where the lanes targets of every direction of
// a block are consecutive storage slots (fluid runs along x) the block moves each direction
// with one vector load or store: run[b * Q + i] is the storage index of lane 0's slot (4 bytes
// per block and direction). Where a solid, a row end or a periodic wrap breaks a run, the
// targets still fall into a few runs — the lanes before the break, the bounce-back lanes (the
// cells' own slots), the lanes after it — and such a block moves every direction as
// split_parts masked vector loads or stores, without a branch per direction (with pillars
// about half of the directions are broken, in no predictable order): run[b * Q] is then
// split_tag + k and split[k * Q + i] describes direction i (16 bytes per block and direction).
// Only a direction whose targets fall into more than split_parts runs goes element by element.
inline constexpr int split_parts = 3;
inline constexpr std::uint32_t split_tag = 0x80000000u;  // run[b * Q] >= split_tag: a split block

struct SplitRun {
  std::int32_t base[split_parts];  // lane l of part k takes slot base[k] + l
  std::uint8_t mask[split_parts];  // the lanes of part k (0: part unused); all 0: element by element
};

struct Streaming {
  double* __restrict f;                  // populations, f[i * stride + cell]
  const std::uint32_t* __restrict link;  // link[i * stride + cell], see lbm_solver.cpp
  const std::uint32_t* __restrict run;   // run[b * Q + i], or split_tag + k in run[b * Q]
  const SplitRun* __restrict split;      // split[k * Q + i]
  std::size_t stride, blocks;
};

// The targets to[0 .. lanes) as runs: the parts, or all masks 0 if they need more.
inline SplitRun split_run(const std::uint32_t* to) {
  SplitRun s{};
  int parts = 0;
  for (int l = 0; l < lanes; ++l) {
    const std::int64_t base = std::int64_t(to[l]) - l;
    int k = 0;
    while (k < parts && s.base[k] != base) ++k;
    if (k == parts) {
      if (parts == split_parts || base < 0) return SplitRun{};
      s.base[parts++] = static_cast<std::int32_t>(base);
    }
    s.mask[k] |= static_cast<std::uint8_t>(1u << l);
  }
  // An unused part moves nothing, but its address still enters the load-store unit: point it at
  // the first part, not at a slot shared by every block (with base 0, two threads contended for
  // one cache line and every block's empty moves aliased those of the block before).
  for (int k = parts; k < split_parts; ++k) s.base[k] = s.base[0];
  return s;
}

// run and split for the link table link[i * stride + cell] of q directions over `blocks`
// blocks; storage indices below split_tag (the caller checks q stride < split_tag).
template <class RunVector, class SplitVector>
void build_run_table(const std::uint32_t* link, int q, std::size_t stride, std::size_t blocks, RunVector& run,
                     SplitVector& split) {
  run.assign(blocks * q, 0);
  split.clear();
  std::vector<SplitRun> block(q);
  for (std::size_t b = 0; b < blocks; ++b) {
    bool runs = true;
    for (int i = 0; i < q; ++i) {
      block[i] = split_run(link + i * stride + b * lanes);
      runs = runs && block[i].mask[0] == 0xff;
    }
    if (runs) {
      for (int i = 0; i < q; ++i) run[b * q + i] = static_cast<std::uint32_t>(block[i].base[0]);
    } else {
      run[b * q] = split_tag + static_cast<std::uint32_t>(split.size() / q);
      split.insert(split.end(), block.begin(), block.end());
    }
  }
}

// Masked vector moves of a split run (every lane is in one part); a direction that fits no
// split goes element by element through the link table `at`.
inline Lanes load_split(const double* f, const SplitRun& s, const std::uint32_t* at) {
  if (s.mask[0] == 0) [[unlikely]] {
    Lanes v;
    for (int l = 0; l < lanes; ++l) v[l] = f[at[l]];
    return v;
  }
#ifdef __AVX512F__
  __m512d v = _mm512_maskz_loadu_pd(s.mask[0], f + s.base[0]);
  for (int k = 1; k < split_parts; ++k) v = _mm512_mask_loadu_pd(v, s.mask[k], f + s.base[k]);
  return v;
#else
  Lanes v = Lanes{} + 0.0;
  for (int k = 0; k < split_parts; ++k)
    for (int l = 0; l < lanes; ++l)
      if (s.mask[k] >> l & 1) v[l] = f[s.base[k] + l];
  return v;
#endif
}
inline void store_split(double* f, const SplitRun& s, const std::uint32_t* at, Lanes v) {
  if (s.mask[0] == 0) [[unlikely]] {
    for (int l = 0; l < lanes; ++l) f[at[l]] = v[l];
    return;
  }
#ifdef __AVX512F__
  for (int k = 0; k < split_parts; ++k) _mm512_mask_storeu_pd(f + s.base[k], s.mask[k], v);
#else
  for (int k = 0; k < split_parts; ++k)
    for (int l = 0; l < lanes; ++l)
      if (s.mask[k] >> l & 1) f[s.base[k] + l] = v[l];
#endif
}

// One block b of `lanes` cells (cells b * lanes .. b * lanes + lanes - 1, all fluid).
// Flattened: every lambda and kernel inlined, so the populations stay in vector registers.
template <class L, Collision C, bool Forced, bool Even>
[[gnu::flatten]] inline void collide_stream_block(const Streaming& s, std::size_t b, const Relaxation& r, const BlockForce& force) {
  const std::size_t x0 = b * lanes;
  const std::uint32_t* const run = s.run + b * L::q;
  const bool runs = Even || run[0] < split_tag;
  const SplitRun* const split = s.split + (runs ? 0 : (run[0] - split_tag) * std::size_t(L::q));
  Lanes p[L::q];
  if (runs) [[likely]] {
    for_each_velocity<L::q>([&](auto i) {
      const std::size_t from = Even ? i * s.stride + x0 : run[L::opposite[i]];
      __builtin_memcpy(&p[i], s.f + from, sizeof(Lanes));
    });
  } else {
    for_each_velocity<L::q>([&](auto i) {
      constexpr int o = L::opposite[i];
      p[i] = load_split(s.f, split[o], s.link + o * s.stride + x0);
    });
  }
  Lanes g[3] = {};
  if constexpr (Forced)
    for (int a = 0; a < 3; ++a)
      for (int l = 0; l < lanes; ++l) g[a][l] = force.body[a] + force.field[3 * (x0 + l) + a];
  collide_block<L, C, Forced>(p, r, g);
  if (runs) [[likely]] {
    for_each_velocity<L::q>([&](auto i) {
      const std::size_t to = Even ? L::opposite[i] * s.stride + x0 : run[i];
      __builtin_memcpy(s.f + to, &p[i], sizeof(Lanes));
    });
  } else {
    for_each_velocity<L::q>([&](auto i) { store_split(s.f, split[i], s.link + i * s.stride + x0, p[i]); });
  }
}

}  // namespace plexus::fluid::kernels
