// The fluid's part of a scene file: [domain], [geometry], [boundaries], [fluid].
// Read in physical units, converted to lattice units once, here (LatticeUnits).
//
//   [domain]      dx = "1 um"; size = ["200 um", "100 um", "10 um"] (box and pillars)
//   [geometry]    shape = "box" | "pillars" | "mask"
//                 pillars: [[geometry.pillars]] center = ["x um", "y um"], radius = "r um"
//                 mask:    image = "geometry/plexus.png" (relative to the scene file),
//                          pixel_size = "1 um", depth = "10 um" (required for "extrude"; "round"
//                          takes the widest vessel without it), threshold = 0.5 | "otsu",
//                          fluid = "light"|"dark", min_pillar_area = "0.5 um^2",
//                          min_vessel_area = "0 um^2", construction = "extrude"|"round" (mask.hpp)
//   [boundaries]  x = "inlet-outlet" | "periodic" | "walls";  y, z = "walls" | "periodic" | "moving-walls"
//                 peak_velocity = "60 um/s" (inlet-outlet); wall_velocity = "1 mm/s" (moving-walls:
//                 the max face moves at +wall_velocity along x, the min face at -wall_velocity)
//   [fluid]       lattice = "D3Q27"|"D3Q19"; collision = "BGK"|"TRT"; density = "1025 kg/m^3";
//                 viscosity = "1.2 mPa*s"; tau = 1.0 (sets dt = (tau - 1/2)/3 dx^2 / nu);
//                 body_force = ["1 kN/m^3", "0 N/m^3", "0 N/m^3"]; mach_limit = 0.1;
//                 ibm_kernel = "cosine4" (seed eq. 14) | "peskin4" | "roma3" | "linear2"
//                 spin_up = true | false (default: true for an inlet-driven scene with cells; the
//                 launcher runs the fluid alone to a developed flow first, spin_up.hpp);
//                 spin_up_tau = 0.6 (the charging phase's tau; default fast_spin_up_tau)
//   [contact]     walls = true (cell-wall repulsion, contact.hpp); wall_range = "1 um" (default dx);
//                 wall_strength = "2 pN" (default 6 pi mu dx U, U the inlet peak or wall velocity);
//                 wall_gap = "0.5 um" (default 0, off: no cell comes closer to a wall, contact.hpp
//                 hold_off_walls);
//                 the cell_* keys of this section belong to the membrane (membrane/scene.hpp)
#pragma once
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "plexus/common/config.hpp"
#include "plexus/common/units.hpp"
#include "plexus/fluid/contact.hpp"
#include "plexus/fluid/geometry.hpp"
#include "plexus/fluid/ibm.hpp"
#include "plexus/fluid/solver.hpp"

namespace plexus::fluid {

enum class Shape { Box, Pillars, Mask };

struct PillarSpec {
  double x, y, radius;  // lattice units
};

struct MaskSpec {
  std::filesystem::path image;
  double pixel_size = 0;  // m
  int depth = 0;          // cells; 0 for a round construction without a depth
  double threshold = 0.5; // of full scale
  bool otsu = false;      // threshold = "otsu"
  bool fluid_is_light = true;
  double min_pillar_area = 0.5e-12;  // m^2 (docs/scenes.md: below the smallest reported pillars)
  double min_vessel_area = 0;        // m^2
  bool round = false;                // construction = "round"
};

struct FluidScene {
  LatticeUnits units{1, 1, 1};
  FluidParams params;
  DeltaKernel kernel = DeltaKernel::Cosine4;
  Shape shape = Shape::Box;
  int nx = 0, ny = 0, nz = 0;  // box and pillars; for masks from the image
  std::vector<PillarSpec> pillars;
  MaskSpec mask;
  std::array<FaceBoundary, 6> faces;
  double viscosity = 0;  // Pa s
  double density = 0;    // kg/m^3
  double peak_velocity = 0;  // m/s, inlet (0 when none)
  double wall_velocity = 0;  // m/s, moving walls (0 when none)
  // Cell-wall repulsion (contact.hpp), lattice units; strength 0 when off. The SI values and
  // whether they are the defaults, for the report.
  WallRepulsion wall_repulsion;
  double wall_range_si = 0, wall_strength_si = 0;
  bool wall_defaults = true;
  double wall_gap_si = 0;  // [contact] wall_gap (m), 0 when off; wall_gap in lattice units
  double wall_gap = 0;
  std::optional<bool> spin_up;  // not given: the launcher decides (inlet and cells)
  std::optional<double> spin_up_tau;  // not given: fast_spin_up_tau of the geometry
  int ranks = 1;  // [fluid] ranks: MPI ranks of plexus-fluid (plexus run --fluid-ranks overrides)
};

// Reads and validates the four sections (unknown keys refused); errors are ConfigError
// naming the key. scene_dir resolves relative image paths.
FluidScene read_fluid_scene(ConfigNode& root, const std::filesystem::path& scene_dir);

struct MaskSegmentation;  // mask.hpp

// The lattice and the boundaries: shapes and masks generated, inlet profile computed,
// inlet-to-outlet connectivity checked. For a mask, `segmentation` (if given) receives what the
// segmentation did (its summary() for the log, its image() for write_mask_png).
Geometry build_geometry(const FluidScene& scene, MaskSegmentation* segmentation = nullptr);

// The numbers a researcher checks before a run (printed by `plexus check` and at start-up).
struct FluidReport {
  double dx, dt, rho;              // scale factors (m, s, kg/m^3)
  double tau, nu_lattice;
  double velocity_lattice;         // characteristic velocity (peak inlet, wall, or 0)
  double mach;                     // velocity_lattice / c_s
  double reynolds;                 // U L / nu, L the smallest wall-bounded extent across x
  double length;                   // L in m
  std::size_t cells, fluid_cells;  // after build_geometry; 0 before
  double wall_range, wall_strength;  // cell-wall repulsion (m, N); strength 0 when off
};
FluidReport report(const FluidScene& scene, const Geometry* geometry = nullptr);
std::string format_report(const FluidReport& r);

}  // namespace plexus::fluid
