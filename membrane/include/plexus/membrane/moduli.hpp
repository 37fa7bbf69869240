// Elastic moduli of a cell membrane, in SI units, with the two parameter sets plexus ships.
//
// Shear law per reference area (this project's convention, Krüger 2012; validation-data.md §1):
//   Skalak (seed eq. 8):  W = ks/12 (I1^2 + 2 I1 - 2 I2) + ka/12 I2^2,
//                         shear modulus Gs = ks/3, area-dilation modulus K = (ks + 2 ka)/3;
//   neo-Hookean (thin incompressible sheet, Ramanujan & Pozrikidis 1998):
//                         W = ks/6 (I1 + 1/(I2 + 1) - 1),  Gs = ks/3, K = ks.
// Penalty terms after Dupin et al., Phys. Rev. E 75, 066707 (2007), normalised so that all three
// penalty moduli are tensions (N/m) and the bending modulus an energy (J); the energies are
// written out in forces.hpp.
#pragma once

namespace plexus::membrane {

enum class ShearLaw { skalak, neo_hookean };

struct Moduli {
  ShearLaw shear_law = ShearLaw::skalak;
  double ks = 0;           // N/m   shear (Gs = ks/3)
  double ka = 0;           // N/m   Skalak area dilation; must be 0 for the neo-Hookean law
  double volume = 0;       // N/m   kV,  E_V  = kV/2 A0 ((V - V0)/V0)^2
  double local_area = 0;   // N/m   kAl, E_Al = kAl/2 sum_t (A_t - A0_t)^2 / A0_t
  double global_area = 0;  // N/m   kAt, E_At = kAt/2 (A - A0)^2 / A0
  double bending = 0;      // J     kb,  E_B  = kb sum_edges (1 - cos(theta - theta0))
};

// The seed's printed set (Djukic et al. 2016, Results; taken from Dupin et al. 2007), numbers as
// printed "pN/um": ks = 0.75e3, ka = 75e3, K_V = 50, K_Al = 0.167, K_At = 1.67 are read as
// pN/um = 1e-6 N/m; K_B = 0.1 is an energy and is read as pN*um = 1e-18 J.
Moduli seed_moduli();

// Human RBC (validation-data.md §3): Gs = 5.3 uN/m (ks = 3 Gs), K = (ks + 2 ka)/3 = 50 Gs,
// volume penalty kV = 50 Gs, no extra area penalties; bending rigidity kappa = 2e-19 J mapped to
// the dihedral spring as kb = 2 kappa / sqrt(3) (Gompper & Kroll 1996; Fedosov et al. 2010).
Moduli human_rbc_moduli();

// Gs and K of the shear law (N/m), for time-step margins and capillary numbers.
double shear_modulus(const Moduli& moduli);
double area_modulus(const Moduli& moduli);

// Throws plexus::Error naming the offending modulus: negative or non-finite values, ks = 0,
// ka != 0 with the neo-Hookean law.
void check_moduli(const Moduli& moduli);

}  // namespace plexus::membrane
