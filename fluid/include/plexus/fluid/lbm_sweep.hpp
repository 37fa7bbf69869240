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

// The odd step streams through the link table. Where the lanes targets of a block and
// direction are consecutive storage slots (a fluid run along x) the block moves them with one
// vector load or store: run[b * Q + i] is the storage index of lane 0's slot. Where a solid,
// a row end or a periodic wrap breaks the run, the targets still fall into a few runs — the
// lanes before the break, the bounce-back lanes (the cells' own slots), the lanes after it —
// and the block moves each with one masked vector load or store (a SplitRun). Only targets in
// more than split_parts runs go element by element. The tables cost Q 4 bytes per block of
// lanes cells, plus 16 bytes per split (block, direction), in one stream block after block.
inline constexpr int split_parts = 3;
inline constexpr std::uint32_t split_tag = 0x80000000u;  // run[] >= split_tag: split[run - split_tag]
inline constexpr std::uint32_t no_run = 0xffffffffu;     // element by element through the link table

struct SplitRun {
  std::int32_t base[split_parts];  // lane l of part k takes slot base[k] + l
  std::uint8_t mask[split_parts];  // the lanes of part k (0: part unused, base 0)
};

struct Streaming {
  double* __restrict f;                    // populations, f[i * stride + cell]
  const std::uint32_t* __restrict link;    // link[i * stride + cell], see lbm_solver.cpp
  const std::uint32_t* __restrict run;     // run[b * Q + i]: a run, split_tag + a split, or no_run
  const SplitRun* __restrict split;
  std::size_t stride, blocks;
};

// run and split for the link table link[i * stride + cell] of q directions over `blocks`
// blocks; storage indices below split_tag (the caller checks q stride < split_tag).
template <class RunVector, class SplitVector>
void build_run_table(const std::uint32_t* link, int q, std::size_t stride, std::size_t blocks, RunVector& run,
                     SplitVector& split) {
  run.assign(blocks * q, no_run);
  split.clear();
  for (std::size_t b = 0; b < blocks; ++b)
    for (int i = 0; i < q; ++i) {
      const std::uint32_t* to = link + i * stride + b * lanes;
      SplitRun s{};
      int parts = 0;
      bool fits = true;
      for (int l = 0; l < lanes && fits; ++l) {
        const std::int64_t base = std::int64_t(to[l]) - l;
        int k = 0;
        while (k < parts && s.base[k] != base) ++k;
        if (k == parts) {
          fits = parts < split_parts && base >= 0;
          if (fits) s.base[parts++] = static_cast<std::int32_t>(base);
        }
        if (fits) s.mask[k] |= static_cast<std::uint8_t>(1u << l);
      }
      if (fits && parts == 1) {
        run[b * q + i] = static_cast<std::uint32_t>(s.base[0]);
      } else if (fits && split.size() < no_run - split_tag) {
        run[b * q + i] = split_tag + static_cast<std::uint32_t>(split.size());
        split.push_back(s);
      }
    }
}

// Masked vector moves of a split run (every lane is in one part).
inline Lanes load_split(const double* f, const SplitRun& s) {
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
inline void store_split(double* f, const SplitRun& s, Lanes v) {
#ifdef __AVX512F__
  for (int k = 0; k < split_parts; ++k) _mm512_mask_storeu_pd(f + s.base[k], s.mask[k], v);
#else
  for (int k = 0; k < split_parts; ++k)
    for (int l = 0; l < lanes; ++l)
      if (s.mask[k] >> l & 1) f[s.base[k] + l] = v[l];
#endif
}

// The targets of a block that fit no split: element by element through the link table.
inline Lanes gather(const double* f, const std::uint32_t* from) {
  Lanes v;
  for (int l = 0; l < lanes; ++l) v[l] = f[from[l]];
  return v;
}
inline void scatter(double* f, const std::uint32_t* to, Lanes v) {
  for (int l = 0; l < lanes; ++l) f[to[l]] = v[l];
}

// One block b of `lanes` cells (cells b * lanes .. b * lanes + lanes - 1, all fluid).
// Flattened: every lambda and kernel inlined, so the populations stay in vector registers.
template <class L, Collision C, bool Forced, bool Even>
[[gnu::flatten]] inline void collide_stream_block(const Streaming& s, std::size_t b, const Relaxation& r, const BlockForce& force) {
  const std::size_t x0 = b * lanes;
  Lanes p[L::q];
  for_each_velocity<L::q>([&](auto i) {
    constexpr int o = L::opposite[i];
    if constexpr (Even) {
      __builtin_memcpy(&p[i], s.f + i * s.stride + x0, sizeof(Lanes));
    } else if (const std::uint32_t run = s.run[b * L::q + o]; run < split_tag) [[likely]] {
      __builtin_memcpy(&p[i], s.f + run, sizeof(Lanes));
    } else if (run != no_run) {
      p[i] = load_split(s.f, s.split[run - split_tag]);
    } else [[unlikely]] {
      p[i] = gather(s.f, s.link + o * s.stride + x0);
    }
  });
  Lanes g[3] = {};
  if constexpr (Forced)
    for (int a = 0; a < 3; ++a)
      for (int l = 0; l < lanes; ++l) g[a][l] = force.body[a] + force.field[3 * (x0 + l) + a];
  collide_block<L, C, Forced>(p, r, g);
  for_each_velocity<L::q>([&](auto i) {
    if constexpr (Even) {
      __builtin_memcpy(s.f + L::opposite[i] * s.stride + x0, &p[i], sizeof(Lanes));
    } else if (const std::uint32_t run = s.run[b * L::q + i]; run < split_tag) [[likely]] {
      __builtin_memcpy(s.f + run, &p[i], sizeof(Lanes));
    } else if (run != no_run) {
      store_split(s.f, s.split[run - split_tag], p[i]);
    } else [[unlikely]] {
      scatter(s.f, s.link + i * s.stride + x0, p[i]);
    }
  });
}

}  // namespace plexus::fluid::kernels
