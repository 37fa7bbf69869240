// Physical quantities with units, and the one converter between SI and lattice units.
//
// Scene files write every dimensional value as a string with its unit ("60 um/s",
// "1.2 mPa*s", "5.3 uN/m"). parse_quantity() turns it into SI with its dimension; the
// LatticeUnits converter maps SI to lattice units with the three scale factors
// dx (m), dt (s), rho (kg/m^3), as in Kruger et al., "The Lattice Boltzmann Method" (2017), ch. 7.
#pragma once
#include <string>
#include <string_view>

namespace plexus {

// Exponents of metre, kilogram and second.
struct Dimension {
  int m = 0, kg = 0, s = 0;
  friend bool operator==(const Dimension&, const Dimension&) = default;
};

namespace dim {
inline constexpr Dimension none{0, 0, 0};
inline constexpr Dimension length{1, 0, 0};
inline constexpr Dimension time{0, 0, 1};
inline constexpr Dimension rate{0, 0, -1};                // 1/s (shear rate)
inline constexpr Dimension velocity{1, 0, -1};            // m/s
inline constexpr Dimension acceleration{1, 0, -2};        // m/s^2
inline constexpr Dimension density{-3, 1, 0};             // kg/m^3
inline constexpr Dimension dynamic_viscosity{-1, 1, -1};  // Pa s
inline constexpr Dimension kinematic_viscosity{2, 0, -1}; // m^2/s
inline constexpr Dimension pressure{-1, 1, -2};           // Pa
inline constexpr Dimension force{1, 1, -2};               // N
inline constexpr Dimension force_density{-2, 1, -2};      // N/m^3
inline constexpr Dimension tension{0, 1, -2};             // N/m (membrane moduli)
inline constexpr Dimension energy{2, 1, -2};              // J (bending modulus)
inline constexpr Dimension area{2, 0, 0};
inline constexpr Dimension volume{3, 0, 0};
}  // namespace dim

// "kg m^-1 s^-1"; the SI unit of a dimension, for messages.
std::string to_string(Dimension d);
// A name a researcher recognises ("a velocity (m/s)"), or the SI unit when unnamed.
std::string describe(Dimension d);

struct Quantity {
  double si = 0;  // value in SI units
  Dimension dim;
};

// Parses "<number> <unit>", e.g. "60 um/s", "1.2 mPa*s", "1025 kg/m^3", "2e-19 J", "0.5 1/s".
// Units: m g s N Pa J Hz, and the angles rad and deg (dimensionless), with prefixes p n u (or µ) m c k; products with '*', quotients with '/',
// integer powers with '^'. A bare number is dimensionless. Throws plexus::Error on bad text.
Quantity parse_quantity(std::string_view text);

// SI <-> lattice units. A quantity of dimension m^L kg^M s^T has the lattice scale
// rho^M dx^(L+3M) dt^T (mass scale rho dx^3).
class LatticeUnits {
 public:
  LatticeUnits(double dx, double dt, double rho);
  double dx() const { return dx_; }
  double dt() const { return dt_; }
  double rho() const { return rho_; }

  double scale(Dimension d) const;  // SI value of one lattice unit of dimension d
  double to_lattice(double si, Dimension d) const { return si / scale(d); }
  double to_lattice(const Quantity& q) const { return to_lattice(q.si, q.dim); }
  double to_si(double lattice, Dimension d) const { return lattice * scale(d); }

  double length(double m) const { return m / dx_; }                        // [m] -> [dx]
  double velocity(double m_per_s) const { return m_per_s * dt_ / dx_; }   // [m/s] -> [dx/dt]
  double kinematic_viscosity(double m2_per_s) const { return m2_per_s * dt_ / (dx_ * dx_); }
  double force(double newton) const { return to_lattice(newton, dim::force); }

 private:
  double dx_, dt_, rho_;
};

}  // namespace plexus
