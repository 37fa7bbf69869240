// Optical-tweezers stretching of a red blood cell, the membrane-only validation of plexus against
// Mills et al., Mech. Chem. Biosyst. 1, 169 (2004) (validation-data.md §3).
//
// The cell lies with its axis of symmetry along z. Forces +F and -F are spread evenly over the
// end_fraction of the nodes with the largest and the smallest x (the bead contact areas; 2 % is
// the usual convention, Dao et al. 2003), and the membrane is relaxed quasi-statically to
// equilibrium (dynamics.hpp). The axial diameter is the x extent of the cell, the transverse
// diameter its y extent (the in-plane width seen in the microscope).
#pragma once
#include <array>
#include <vector>

#include "plexus/membrane/dynamics.hpp"

namespace plexus::membrane {

// One row of Mills et al. 2004 (digitised): force (N), diameters (m), mean and experimental range.
struct TweezersMeasurement {
  double force;
  double transverse_mean, transverse_lo, transverse_hi;
  double axial_mean, axial_lo, axial_hi;
};
const std::array<TweezersMeasurement, 10>& mills_2004();

struct TweezersOptions {
  double end_fraction = 0.02;
  RelaxationOptions relaxation{1e-5, 200000};
};

struct TweezersPoint {
  double force = 0;                // N, stretching force on each end
  double axial_diameter = 0;       // m
  double transverse_diameter = 0;  // m
  RelaxationResult relaxation;
};

// Stretches the cell at each force in turn, each relaxation starting from the previous
// equilibrium (a quasi-static loading path). `shape` holds the reference positions on entry
// and the last equilibrium on return. Throws plexus::Error for a negative force or an
// end_fraction outside (0, 0.5).
std::vector<TweezersPoint> stretch_cell(const Membrane& membrane, Positions& shape, const std::vector<double>& forces,
                                        const TweezersOptions& options = {});

}  // namespace plexus::membrane
