// The collide-and-stream sweep: the kernels of lbm_kernels.hpp rewritten to update a brick of
// `lanes` cells at once, one SIMD lane per cell. Same equations, same AA pattern (see
// lbm_solver.cpp), over the structure-of-arrays populations f[i * stride + slot].
//
// Bricks: the cells a = 8 ba .. 8 ba + 7 along the brick axis A (x, y or z, chosen per geometry)
// of one row (b, c) of the two other axes B = A + 1, C = A + 2 (mod 3) share one brick, stored as
// one aligned block of `lanes` slots per direction; the bricks of a row are stored
// consecutively, and every brick next to a brick with fluid is stored (solid and beyond the box:
// ghost slots, see lbm_solver.cpp). So the slots a brick streams from and to in direction i are
// always `lanes` consecutive slots of two neighbouring bricks of the row (b + c_iB, c + c_iC),
// shifted by c_iA:
//   even step: read f_i at (i, x), write the post-collision f*_i to (opposite(i), x);
//   odd step:  read f_i at (opposite(i), x - c_i), write f*_i to (i, x + c_i);
// each an aligned load or two aligned loads and a lane shift, and one store. No direction of any
// brick needs a gather, a mask or a branch.
// The velocity loop is unrolled at compile time (for_each_velocity), so c_i . u folds to
// additions of the components that are non-zero, and every lattice, collision and forcing is
// its own kernel. Results agree with the per-cell reference kernels to round-off
// (tests/fluid/test_lbm_sweep.cpp).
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

enum class Forcing { None, Uniform, Field };  // no force, the body force alone, body + field

// Collision of `lanes` cells in place under the force density g (the same in every lane for
// Forcing::Uniform, where c_i . g is one number per direction: g_uniform); eqs. and references
// as in lbm_kernels.hpp.
template <class L, Collision C, Forcing F>
inline void collide_block(Lanes (&f)[L::q], const Relaxation& r, const Lanes* g, const double* g_uniform) {
  constexpr bool Forced = F != Forcing::None;
  // Eqs. 5-6 a pair (i, opposite(i)) at a time: rho takes f_i + f_o, j takes c_i (f_i - f_o)
  // (measured: the forced kernels 20 % faster than summing the Q populations one by one).
  Lanes rho = f[0], j[3] = {Lanes{} + 0.0, Lanes{} + 0.0, Lanes{} + 0.0};
  for_each_velocity<L::q>([&](auto i) {
    constexpr int o = L::opposite[i];
    if constexpr (i > 0 && i < o) {
      rho += f[i] + f[o];
      const Lanes d = f[i] - f[o];
      for_each_velocity<3>([&](auto a) {
        if constexpr (L::c[i][a] == 1) j[a] += d;
        if constexpr (L::c[i][a] == -1) j[a] -= d;
      });
    }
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
  // equilibrium and source split into the even part and the odd part of the pair:
  //   even = -wp/2 (f_i + f_o) + wp w rho (base + 9/2 (c.u)^2) + sp w (9 (c.u)(c.g) - 3 u.g),
  //   odd  = -wm/2 (f_i - f_o) + wm w rho 3 c.u                 + sm w 3 c.g        (eq. 4),
  // with the rates and weights gathered into one factor per term.
  const Lanes wp_rho = wp * rho, wm_rho3 = (3.0 * wm) * rho, sp_ug3 = (3.0 * sp) * ug;
  for_each_velocity<L::q>([&](auto i) {
    constexpr int o = L::opposite[i];
    if constexpr (i > 0 && i < o) {
      constexpr double w = L::w[i];
      const Lanes cu = dot_c<L, i>(u);
      const Lanes sum = f[i] + f[o], difference = f[i] - f[o];
      Lanes even = (-0.5 * wp) * sum + (w * wp_rho) * (base + 4.5 * (cu * cu));
      Lanes odd = (-0.5 * wm) * difference + (w * wm_rho3) * cu;
      if constexpr (F == Forcing::Field) {
        const Lanes cg = dot_c<L, i>(g);
        even += (9.0 * w * sp) * (cu * cg) - w * sp_ug3;
        odd += (3.0 * w * sm) * cg;
      }
      if constexpr (F == Forcing::Uniform) {
        const double cg = L::c[i][0] * g_uniform[0] + L::c[i][1] * g_uniform[1] + L::c[i][2] * g_uniform[2];
        even += (9.0 * w * sp * cg) * cu - w * sp_ug3;
        odd += 3.0 * w * sm * cg;
      }
      f[i] += even + odd;
      f[o] += even - odd;
    }
  });
}

// A brick and the bricks its cells stream with: row[row_of(db, dc)] is the slot of lane 0 of the
// brick at (ba, b + db, c + dc) (wrapped on periodic axes), row_of(0, 0) the brick's own.
struct BrickRows {
  std::uint32_t row[9];
};
constexpr int row_of(int db, int dc) { return (db + 1) + 3 * (dc + 1); }

struct Sweep {
  double* __restrict f;  // populations, f[i * stride + slot]
  std::size_t stride;
};


struct BlockForce {
  const double* field;  // 3 per lane of the brick (ForceField::g from the brick's lane 0), zero where untouched
  double body[3];
};

// The lanes slots from + s .. from + s + lanes - 1 of a row of bricks, from aligned (s = -1, 0, 1).
template <int Shift>
inline Lanes load_shifted(const double* from) {
  Lanes here;
  __builtin_memcpy(&here, from, sizeof(Lanes));
  if constexpr (Shift == 0) {
    return here;
  } else {
    Lanes next;
    __builtin_memcpy(&next, from + Shift * lanes, sizeof(Lanes));
    if constexpr (Shift == 1) return __builtin_shufflevector(here, next, 1, 2, 3, 4, 5, 6, 7, 8);
    else return __builtin_shufflevector(next, here, 7, 8, 9, 10, 11, 12, 13, 14);
  }
}

// The lanes of v whose bit is set in `mask` into to[0 .. lanes); the other slots are not written
// at all (no load-blend-store: another thread may be writing them).
inline void store_lanes(double* to, const Lanes& v, std::uint8_t mask) {
#ifdef __AVX512F__
  _mm512_mask_storeu_pd(to, mask, reinterpret_cast<const __m512d&>(v));
#else
  for (int l = 0; l < lanes; ++l)
    if (mask >> l & 1) to[l] = v[l];
#endif
}

// A select of lanes by a bit mask: bit l of mask set takes a[l], else b[l].
inline Lanes select_lanes(std::uint8_t mask, const Lanes& a, const Lanes& b) {
  using Mask = long __attribute__((vector_size(lanes * sizeof(long))));
  const Mask lane_bit = {1, 2, 4, 8, 16, 32, 64, 128};
  return (lane_bit & static_cast<long>(mask)) != 0 ? a : b;
}

// One brick: fluid_lanes has bit l set where lane l is a fluid cell. The other lanes (solid
// cells of the brick, cells beyond the box) are computed along and not stored, so that a sweep
// writes only slots that fluid cells own and the link copies after a brick (lbm_solver.cpp) need
// not wait for the bricks of other threads.
//
// bounce (odd steps only; nullptr: none): bounce[i] has bit l set where the link of lane l in
// direction i is a halfway bounce-back without a delta (x + c_i solid or beyond a wall face).
// Such a link is closed in place, with the AA slots (Bailey et al. 2009) of the cell itself:
// the even step before left f*_opp(i) of the cell in (i, x), which is f_i of this step (read
// there instead of at x - c_i); f*_i goes to (opposite(i), x), where the next even step reads
// f_opp(i) (written instead of x + c_i). The slots at x -+ c_i are not touched: a wall needs no
// ghost slot and no copy. Even steps are local and need nothing.
// Flattened: every lambda and kernel inlined, so the populations stay in vector registers.
template <class L, Collision C, Forcing F, bool Even, int A>
[[gnu::flatten]] inline void collide_stream_brick(const Sweep& s, const BrickRows& b, std::uint8_t fluid_lanes,
                                                  const Relaxation& r, const BlockForce& force,
                                                  const std::uint8_t* bounce = nullptr) {
  const std::size_t own = b.row[row_of(0, 0)];
  Lanes p[L::q];
  const auto from = [&](auto i) -> const double* {
    constexpr int cb = L::c[i][(A + 1) % 3], cc = L::c[i][(A + 2) % 3];
    return s.f + L::opposite[i] * s.stride + b.row[row_of(-cb, -cc)];
  };
  if (Even || !bounce) [[likely]] {
    for_each_velocity<L::q>([&](auto i) {
      constexpr int ca = L::c[i][A];
      if constexpr (Even)
        __builtin_memcpy(&p[i], s.f + i * s.stride + own, sizeof(Lanes));
      else
        p[i] = load_shifted<-ca>(from(i));
    });
  } else {
    for_each_velocity<L::q>([&](auto i) {
      constexpr int ca = L::c[i][A];
      const std::uint8_t back = bounce[L::opposite[i]];
      if (back == 0) {
        p[i] = load_shifted<-ca>(from(i));
      } else {
        Lanes here;  // loaded only where a link in this direction bounces back
        __builtin_memcpy(&here, s.f + i * s.stride + own, sizeof(Lanes));
        p[i] = back == fluid_lanes ? here : select_lanes(back, here, load_shifted<-ca>(from(i)));
      }
    });
  }
  Lanes g[3] = {};
  if constexpr (F == Forcing::Uniform)
    for (int a = 0; a < 3; ++a) g[a] = Lanes{} + force.body[a];
  if constexpr (F == Forcing::Field)
    for (int a = 0; a < 3; ++a)
      for (int l = 0; l < lanes; ++l) g[a][l] = force.body[a] + force.field[3 * l + a];
  collide_block<L, C, F>(p, r, g, force.body);
  const auto to = [&](auto i) -> double* {
    constexpr int ca = L::c[i][A], cb = L::c[i][(A + 1) % 3], cc = L::c[i][(A + 2) % 3];
    return s.f + (Even ? L::opposite[i] * s.stride + own : i * s.stride + b.row[row_of(cb, cc)] + ca);
  };
  if (Even || !bounce) [[likely]] {
    if (fluid_lanes == 0xff) [[likely]]
      for_each_velocity<L::q>([&](auto i) { __builtin_memcpy(to(i), &p[i], sizeof(Lanes)); });
    else
      for_each_velocity<L::q>([&](auto i) { store_lanes(to(i), p[i], fluid_lanes); });
  } else {
    for_each_velocity<L::q>([&](auto i) {
      const std::uint8_t back = bounce[i], on = fluid_lanes & ~back;
      if (on == 0xff)
        __builtin_memcpy(to(i), &p[i], sizeof(Lanes));
      else if (on != 0)
        store_lanes(to(i), p[i], on);
      if (back != 0) store_lanes(s.f + L::opposite[i] * s.stride + own, p[i], back);
    });
  }
}

}  // namespace plexus::fluid::kernels
