// Per-cell lattice Boltzmann collision, templated on the lattice descriptor (lattice.hpp).
// Each function takes the Q populations of one cell arriving at it (f_in), and overwrites
// them with the post-collision populations (f_out). g is the force density of the cell
// (lattice units), or nullptr for a cell without force: then the forcing term is skipped.
//
// Equations (numbers of the seed, Djukic et al. 2016, see shared/seed-model.md):
//   moments (5-6), Guo's half-force shift:  rho = sum f_i,  rho u = sum f_i c_i + g/2
//   equilibrium (3):  f_eq_i = w_i rho [1 + c.u/cs2 + (c.u)^2/(2 cs2^2) - u.u/(2 cs2)]
//   Guo forcing (4):  F_i = w_i [(c_i - u)/cs2 + (c_i.u) c_i/cs2^2] . g
//                     (Guo, Zheng & Shi, Phys. Rev. E 65, 046308 (2002), eqs. 19-20)
//   BGK (1):          f_out = f_in - (f_in - f_eq)/tau + (1 - 1/(2 tau)) F_i
//   TRT:              the same on the symmetric and antisymmetric parts f_i^+-, each with its
//                     own rate: omega+ = 1/tau (viscosity), omega- from the magic parameter
//                     Lambda = (1/omega+ - 1/2)(1/omega- - 1/2) (Ginzburg, Verhaeghe &
//                     d'Humieres, Commun. Comput. Phys. 3, 427 (2008), eqs. 8-11); the
//                     forcing splits the same way, F^+- scaled by (1 - omega^+-/2), which
//                     reduces to Guo's (1 - 1/(2 tau)) F_i when omega- = omega+.
#pragma once
#include "plexus/fluid/lattice.hpp"

namespace plexus::fluid::kernels {

struct Relaxation {
  double omega_plus;   // 1 / tau: sets nu = cs2 (tau - 1/2)
  double omega_minus;  // TRT only: from the magic parameter
};

inline Relaxation relaxation(double tau, double magic) {
  const double lambda_plus = tau - 0.5;
  return {1.0 / tau, 1.0 / (magic / lambda_plus + 0.5)};
}

struct Moments {
  double rho;
  double u[3];
};

// Eqs. 5-6 with Guo's half-force shift.
template <class L>
inline Moments moments(const double* f, const double* g) {
  double rho = 0, jx = 0, jy = 0, jz = 0;
  #pragma GCC unroll 27
  for (int i = 0; i < L::q; ++i) {
    rho += f[i];
    jx += f[i] * L::c[i][0];
    jy += f[i] * L::c[i][1];
    jz += f[i] * L::c[i][2];
  }
  if (g) {
    jx += 0.5 * g[0];
    jy += 0.5 * g[1];
    jz += 0.5 * g[2];
  }
  const double inv_rho = 1.0 / rho;
  return {rho, {jx * inv_rho, jy * inv_rho, jz * inv_rho}};
}

// Eq. 3.
template <class L>
inline double equilibrium(int i, double rho, const double* u) {
  const double cu = L::c[i][0] * u[0] + L::c[i][1] * u[1] + L::c[i][2] * u[2];
  const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
  return L::w[i] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * uu);
}

// Eq. 4 without the (1 - omega/2) prefactor.
template <class L>
inline double guo_source(int i, const double* u, const double* g) {
  const double cx = L::c[i][0], cy = L::c[i][1], cz = L::c[i][2];
  const double cu = cx * u[0] + cy * u[1] + cz * u[2];
  return L::w[i] * (3.0 * ((cx - u[0]) * g[0] + (cy - u[1]) * g[1] + (cz - u[2]) * g[2]) +
                    9.0 * cu * (cx * g[0] + cy * g[1] + cz * g[2]));
}

template <class L>
inline void collide_bgk(double* f, const Relaxation& r, const double* g) {
  const Moments m = moments<L>(f, g);
  const double omega = r.omega_plus;
  #pragma GCC unroll 27
  for (int i = 0; i < L::q; ++i) f[i] -= omega * (f[i] - equilibrium<L>(i, m.rho, m.u));
  if (g) {
    const double scale = 1.0 - 0.5 * omega;
    #pragma GCC unroll 27
    for (int i = 0; i < L::q; ++i) f[i] += scale * guo_source<L>(i, m.u, g);
  }
}

template <class L>
inline void collide_trt(double* f, const Relaxation& r, const double* g) {
  const Moments m = moments<L>(f, g);
  double feq[L::q], source[L::q];
  #pragma GCC unroll 27
  for (int i = 0; i < L::q; ++i) feq[i] = equilibrium<L>(i, m.rho, m.u);
  #pragma GCC unroll 27
  for (int i = 0; i < L::q; ++i) source[i] = g ? guo_source<L>(i, m.u, g) : 0.0;
  const double wp = r.omega_plus, wm = r.omega_minus;
  const double sp = 1.0 - 0.5 * wp, sm = 1.0 - 0.5 * wm;
  f[0] += -wp * (f[0] - feq[0]) + sp * source[0];  // the rest population is symmetric
  #pragma GCC unroll 27
  for (int i = 1; i < L::q; ++i) {
    const int o = L::opposite[i];
    if (o < i) continue;  // each pair once
    const double f_plus = 0.5 * (f[i] + f[o]), f_minus = 0.5 * (f[i] - f[o]);
    const double eq_plus = 0.5 * (feq[i] + feq[o]), eq_minus = 0.5 * (feq[i] - feq[o]);
    const double s_plus = 0.5 * (source[i] + source[o]), s_minus = 0.5 * (source[i] - source[o]);
    const double even = -wp * (f_plus - eq_plus) + sp * s_plus;
    const double odd = -wm * (f_minus - eq_minus) + sm * s_minus;
    f[i] += even + odd;
    f[o] += even - odd;
  }
}

}  // namespace plexus::fluid::kernels
