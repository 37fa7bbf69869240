// Every membrane force term against central differences of its energy, zero force in the
// reference shape, translation/rotation invariance, and refusal of bad input.
#include <cmath>
#include <functional>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "plexus/common/error.hpp"
#include "plexus/membrane/forces.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/topology.hpp"

namespace plexus::membrane {
namespace {

using EnergyFn = std::function<double(const Membrane&, const Positions&)>;
using ForceFn = std::function<double(const Membrane&, const Positions&, Positions&)>;

struct Term {
  std::string name;
  EnergyFn energy;
  ForceFn forces;
};

std::vector<Term> all_terms() {
  return {{"shear", shear_energy, add_shear_forces},
          {"volume", volume_energy, add_volume_forces},
          {"local_area", local_area_energy, add_local_area_forces},
          {"global_area", global_area_energy, add_global_area_forces},
          {"bending", bending_energy, add_bending_forces},
          {"total", [](const Membrane& m, const Positions& x) { return membrane_energy(m, x).total(); },
           [](const Membrane& m, const Positions& x, Positions& f) { return membrane_forces(m, x, f).total(); }}};
}

// Every term switched on, of comparable strength on a cell of radius ~4 um.
Moduli test_moduli(ShearLaw law) {
  Moduli m;
  m.shear_law = law;
  m.ks = 15e-6;
  m.ka = law == ShearLaw::skalak ? 40e-6 : 0;
  m.volume = 30e-6;
  m.local_area = 5e-6;
  m.global_area = 20e-6;
  m.bending = 3e-19;
  return m;
}

// A random, large deformation: an affine stretch (so that volume and area change) plus nodal
// noise of 15 % of the mean edge length.
Positions deformed(const Mesh& mesh, double edge_length, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Matrix3d stretch;
  stretch << 1.2, 0.1, 0.0, -0.05, 0.9, 0.08, 0.03, 0.0, 1.1;
  Positions x = stretch * mesh.vertices;
  for (int i = 0; i < x.cols(); ++i) x.col(i) += 0.15 * edge_length * Vec3(u(rng), u(rng), u(rng));
  return x;
}

struct Cell {
  Mesh mesh;
  Membrane membrane;
};

Cell make_cell(const Mesh& mesh, ShearLaw law) {
  return {mesh, make_membrane(mesh, build_topology(mesh), test_moduli(law))};
}

// max over nodes of |F_fd - F| / max over nodes of |F|, with F_fd = -(E(x + h) - E(x - h)) / 2h.
double gradient_error(const Term& term, const Membrane& membrane, const Positions& x0) {
  Positions forces = Positions::Zero(3, x0.cols());
  term.forces(membrane, x0, forces);
  const double h = 1e-4 * membrane.reference.mean_edge_length;
  Positions x = x0;
  double max_error = 0;
  for (int i = 0; i < x.cols(); ++i) {
    for (int d = 0; d < 3; ++d) {
      x(d, i) = x0(d, i) + h;
      const double e_plus = term.energy(membrane, x);
      x(d, i) = x0(d, i) - h;
      const double e_minus = term.energy(membrane, x);
      x(d, i) = x0(d, i);
      max_error = std::max(max_error, std::abs(-(e_plus - e_minus) / (2 * h) - forces(d, i)));
    }
  }
  return max_error / forces.colwise().norm().maxCoeff();
}

class ForceTerms : public ::testing::TestWithParam<ShearLaw> {};

TEST_P(ForceTerms, ForcesAreTheNegativeEnergyGradient) {
  for (const Mesh& mesh : {icosphere(2, 4e-6), evans_fung_rbc(2)}) {
    const Cell cell = make_cell(mesh, GetParam());
    const Positions x = deformed(mesh, cell.membrane.reference.mean_edge_length, 7);
    for (const Term& term : all_terms()) {
      EXPECT_LT(gradient_error(term, cell.membrane, x), 1e-6) << term.name << ", " << mesh.vertex_count() << " nodes";
      // The energy the force evaluation returns is the term's energy (to rounding: the fused
      // kernels may contract multiply-adds differently).
      Positions forces = Positions::Zero(3, x.cols());
      const double energy = term.energy(cell.membrane, x);
      EXPECT_NEAR(term.forces(cell.membrane, x, forces), energy, 1e-12 * std::abs(energy)) << term.name;
    }
  }
}

TEST_P(ForceTerms, ForcesAndEnergiesVanishInTheReferenceShape) {
  const Cell cell = make_cell(evans_fung_rbc(3), GetParam());
  const double force_scale = cell.membrane.moduli.ks * cell.membrane.reference.mean_edge_length;
  for (const Term& term : all_terms()) {
    Positions forces = Positions::Zero(3, cell.mesh.vertex_count());
    const double energy = term.forces(cell.membrane, cell.mesh.vertices, forces);
    EXPECT_LT(forces.colwise().norm().maxCoeff(), 1e-12 * force_scale) << term.name;
    EXPECT_LT(std::abs(energy), 1e-12 * cell.membrane.moduli.ks * cell.membrane.reference.area) << term.name;
    EXPECT_LT(std::abs(term.energy(cell.membrane, cell.mesh.vertices)),
              1e-12 * cell.membrane.moduli.ks * cell.membrane.reference.area)
        << term.name;
  }
}

TEST_P(ForceTerms, TotalForceAndTorqueVanish) {
  const Mesh mesh = evans_fung_rbc(3);
  const Cell cell = make_cell(mesh, GetParam());
  const Positions x = deformed(mesh, cell.membrane.reference.mean_edge_length, 11);
  const double radius = 3.91e-6;
  for (const Term& term : all_terms()) {
    Positions forces = Positions::Zero(3, x.cols());
    term.forces(cell.membrane, x, forces);
    const double scale = forces.colwise().norm().maxCoeff();
    Vec3 torque = Vec3::Zero();
    for (int i = 0; i < x.cols(); ++i) torque += x.col(i).cross(forces.col(i));
    EXPECT_LT(forces.rowwise().sum().norm(), 1e-10 * scale) << term.name;
    EXPECT_LT(torque.norm(), 1e-10 * scale * radius) << term.name;
  }
}

TEST_P(ForceTerms, EnergyIsInvariantUnderRigidMotion) {
  const Mesh mesh = evans_fung_rbc(3);
  const Cell cell = make_cell(mesh, GetParam());
  const Positions x = deformed(mesh, cell.membrane.reference.mean_edge_length, 3);
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(1.1, Vec3(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const Positions moved = (rotation * x).colwise() + Vec3(40e-6, -25e-6, 10e-6);
  for (const Term& term : all_terms()) {
    const double e = term.energy(cell.membrane, x);
    EXPECT_NEAR(term.energy(cell.membrane, moved), e, 1e-9 * std::abs(e)) << term.name;
  }
}

INSTANTIATE_TEST_SUITE_P(ShearLaws, ForceTerms, ::testing::Values(ShearLaw::skalak, ShearLaw::neo_hookean),
                         [](const auto& param_info) { return param_info.param == ShearLaw::skalak ? "Skalak" : "NeoHookean"; });

// The volume and area the penalties use are those of the inscribed polyhedron: they converge to
// the sphere's at second order in the edge length (error ratio 4 per subdivision).
TEST(MembraneReference, VolumeAndAreaOfASphereConvergeAtSecondOrder) {
  const double r = 4e-6, v_exact = 4.0 / 3.0 * M_PI * r * r * r, a_exact = 4 * M_PI * r * r;
  double v_error[2], a_error[2];
  for (int level : {3, 4}) {
    const Cell cell = make_cell(icosphere(level, r), ShearLaw::skalak);
    v_error[level - 3] = (v_exact - cell.membrane.reference.volume) / v_exact;
    a_error[level - 3] = (a_exact - cell.membrane.reference.area) / a_exact;
  }
  EXPECT_LT(v_error[1], 3e-3);
  EXPECT_NEAR(v_error[0] / v_error[1], 4, 0.2);
  EXPECT_NEAR(a_error[0] / a_error[1], 4, 0.2);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.message();
  }
  return "no error";
}

TEST(MembraneInput, BadModuliAreRefused) {
  const Mesh mesh = icosphere(1, 4e-6);
  const Topology topology = build_topology(mesh);
  Moduli m = test_moduli(ShearLaw::skalak);
  m.ks = -1e-6;
  EXPECT_NE(error_of([&] { make_membrane(mesh, topology, m); }).find("ks"), std::string::npos);
  m = test_moduli(ShearLaw::skalak);
  m.bending = -1e-19;
  EXPECT_NE(error_of([&] { make_membrane(mesh, topology, m); }).find("bending"), std::string::npos);
  m = test_moduli(ShearLaw::skalak);
  m.volume = std::nan("");
  EXPECT_NE(error_of([&] { make_membrane(mesh, topology, m); }).find("volume"), std::string::npos);
  m = test_moduli(ShearLaw::skalak);
  m.ks = 0;
  EXPECT_NE(error_of([&] { make_membrane(mesh, topology, m); }).find("ks = 0"), std::string::npos);
  m = test_moduli(ShearLaw::neo_hookean);
  m.ka = 1e-5;
  EXPECT_NE(error_of([&] { make_membrane(mesh, topology, m); }).find("neo-Hookean"), std::string::npos);
  EXPECT_NE(error_of([&] { make_sheet(mesh, test_moduli(ShearLaw::skalak)); }).find("open membrane patch"),
            std::string::npos);
}

TEST(MembraneInput, BadMeshesAreRefused) {
  const Mesh mesh = icosphere(1, 4e-6);
  const Topology topology = build_topology(mesh);
  const Moduli m = test_moduli(ShearLaw::skalak);

  Mesh collapsed = mesh;
  const auto [a, b, c] = collapsed.triangles[5];
  collapsed.vertices.col(c) = 0.5 * (collapsed.vertices.col(a) + collapsed.vertices.col(b));
  EXPECT_NE(error_of([&] { make_membrane(collapsed, topology, m); }).find("zero area"), std::string::npos);

  Mesh inside_out = mesh;
  for (auto& t : inside_out.triangles) std::swap(t[1], t[2]);
  EXPECT_NE(error_of([&] { make_membrane(inside_out, topology, m); }).find("not positive"), std::string::npos);

  EXPECT_NE(error_of([&] { make_membrane(mesh, build_topology(icosphere(2, 1e-6)), m); }).find("edges"),
            std::string::npos);

  const Membrane membrane = make_membrane(mesh, topology, m);
  Positions forces;
  const Positions too_few = Positions::Zero(3, 10);
  EXPECT_NE(error_of([&] { membrane_forces(membrane, too_few, forces); }).find("nodes"), std::string::npos);
}

TEST(MembraneModuli, ParameterSetsInSI) {
  const Moduli seed = seed_moduli();
  EXPECT_DOUBLE_EQ(seed.ks, 0.75e-3);       // 0.75e3 pN/um
  EXPECT_DOUBLE_EQ(seed.ka, 75e-3);         // 75e3 pN/um
  EXPECT_DOUBLE_EQ(seed.volume, 50e-6);     // 50 pN/um
  EXPECT_DOUBLE_EQ(seed.local_area, 0.167e-6);
  EXPECT_DOUBLE_EQ(seed.global_area, 1.67e-6);
  EXPECT_DOUBLE_EQ(seed.bending, 0.1e-18);  // 0.1 pN um
  const Moduli human = human_rbc_moduli();
  EXPECT_DOUBLE_EQ(shear_modulus(human), 5.3e-6);
  EXPECT_DOUBLE_EQ(area_modulus(human), 50 * 5.3e-6);
  EXPECT_DOUBLE_EQ(std::sqrt(3.0) / 2 * human.bending, 2e-19);  // continuum bending rigidity
}

}  // namespace
}  // namespace plexus::membrane
