// Lattice descriptors D3Q19 and D3Q27 (c_s^2 = 1/3): discrete velocities, weights and the
// index of the opposite velocity. The kernels in lbm_kernels.hpp are templated on them.
// Weights: Qian, d'Humieres & Lallemand, Europhys. Lett. 17, 479 (1992); Kruger et al.,
// "The Lattice Boltzmann Method" (2017), table 3.3. Velocity 0 is the rest velocity.
#pragma once
#include <array>

namespace plexus::fluid {

inline constexpr double cs2 = 1.0 / 3.0;  // lattice speed of sound squared

namespace detail {

// All c in {-1,0,1}^3 with |c|^2 <= max_norm2, rest velocity first.
template <int Q>
constexpr std::array<std::array<int, 3>, Q> velocities(int max_norm2) {
  std::array<std::array<int, 3>, Q> c{};
  int n = 1;  // c[0] = (0,0,0)
  for (int z = -1; z <= 1; ++z)
    for (int y = -1; y <= 1; ++y)
      for (int x = -1; x <= 1; ++x) {
        const int norm2 = x * x + y * y + z * z;
        if (norm2 > 0 && norm2 <= max_norm2) c[n++] = {x, y, z};
      }
  return c;
}

template <int Q>
constexpr std::array<int, Q> opposites(const std::array<std::array<int, 3>, Q>& c) {
  std::array<int, Q> opp{};
  for (int i = 0; i < Q; ++i)
    for (int j = 0; j < Q; ++j)
      if (c[j][0] == -c[i][0] && c[j][1] == -c[i][1] && c[j][2] == -c[i][2]) opp[i] = j;
  return opp;
}

// Weight by speed class |c|^2 = 0, 1, 2, 3.
template <int Q>
constexpr std::array<double, Q> weights(const std::array<std::array<int, 3>, Q>& c,
                                        const std::array<double, 4>& by_norm2) {
  std::array<double, Q> w{};
  for (int i = 0; i < Q; ++i) w[i] = by_norm2[c[i][0] * c[i][0] + c[i][1] * c[i][1] + c[i][2] * c[i][2]];
  return w;
}

}  // namespace detail

struct D3Q19 {
  static constexpr int q = 19;
  static constexpr const char* name = "D3Q19";
  static constexpr std::array<std::array<int, 3>, q> c = detail::velocities<q>(2);
  static constexpr std::array<double, q> w = detail::weights<q>(c, {1.0 / 3, 1.0 / 18, 1.0 / 36, 0.0});
  static constexpr std::array<int, q> opposite = detail::opposites<q>(c);
};

struct D3Q27 {
  static constexpr int q = 27;
  static constexpr const char* name = "D3Q27";
  static constexpr std::array<std::array<int, 3>, q> c = detail::velocities<q>(3);
  static constexpr std::array<double, q> w = detail::weights<q>(c, {8.0 / 27, 2.0 / 27, 1.0 / 54, 1.0 / 216});
  static constexpr std::array<int, q> opposite = detail::opposites<q>(c);
};

}  // namespace plexus::fluid
