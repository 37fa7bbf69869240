#include "plexus/membrane/moduli.hpp"

#include <cmath>
#include <string>

#include "plexus/common/error.hpp"

namespace plexus::membrane {

namespace {
constexpr double pN_per_um = 1e-6;  // N/m
constexpr double pN_um = 1e-18;     // J

void require_non_negative(const char* name, double value, const char* unit) {
  if (!std::isfinite(value) || value < 0) {
    throw Error("membrane modulus " + std::string(name) + " = " + std::to_string(value) + " " + unit +
                    " is negative or not a number",
                "give " + std::string(name) + " as a finite value >= 0 in " + unit +
                    " (0 switches the term off)");
  }
}
}  // namespace

Moduli seed_moduli() {
  Moduli m;
  m.shear_law = ShearLaw::skalak;
  m.ks = 0.75e3 * pN_per_um;
  m.ka = 75e3 * pN_per_um;
  m.volume = 50 * pN_per_um;
  m.local_area = 0.167 * pN_per_um;
  m.global_area = 1.67 * pN_per_um;
  m.bending = 0.1 * pN_um;
  return m;
}

Moduli human_rbc_moduli() {
  const double gs = 5.3e-6;  // N/m, Mills et al. 2004
  const double kappa = 2e-19;  // J
  Moduli m;
  m.shear_law = ShearLaw::skalak;
  m.ks = 3 * gs;
  m.ka = (150 * gs - m.ks) / 2;  // (ks + 2 ka)/3 = 50 Gs
  m.volume = 50 * gs;
  m.local_area = 0;
  m.global_area = 0;
  m.bending = 2 * kappa / std::sqrt(3.0);
  return m;
}

double shear_modulus(const Moduli& moduli) { return moduli.ks / 3; }

double area_modulus(const Moduli& moduli) {
  return moduli.shear_law == ShearLaw::skalak ? (moduli.ks + 2 * moduli.ka) / 3 : moduli.ks;
}

void check_moduli(const Moduli& m) {
  require_non_negative("ks", m.ks, "N/m");
  require_non_negative("ka", m.ka, "N/m");
  require_non_negative("volume (kV)", m.volume, "N/m");
  require_non_negative("local_area (kAl)", m.local_area, "N/m");
  require_non_negative("global_area (kAt)", m.global_area, "N/m");
  require_non_negative("bending (kb)", m.bending, "J");
  if (m.ks == 0) {
    throw Error("membrane shear modulus ks = 0: the membrane has no in-plane elasticity",
                "give ks > 0 in N/m (ks = 3 Gs; human RBC: Gs = 5.3e-6 N/m)");
  }
  if (m.shear_law == ShearLaw::neo_hookean && m.ka != 0) {
    throw Error("ka = " + std::to_string(m.ka) + " N/m is given with the neo-Hookean law, which has no ka",
                "set ka = 0 for the neo-Hookean law, or choose the Skalak law to use ka");
  }
}

}  // namespace plexus::membrane
