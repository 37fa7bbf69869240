// Node update (eq. 17), explicit stability margins and quasi-static relaxation.
#include <cmath>

#include <gtest/gtest.h>

#include "plexus/common/error.hpp"
#include "plexus/membrane/dynamics.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/topology.hpp"

namespace plexus::membrane {
namespace {

TEST(NodeUpdate, ExplicitEuler) {
  Positions x(3, 2), u(3, 2);
  x << 1e-6, 2e-6, 0, -1e-6, 3e-6, 5e-6;
  u << 1e-4, 0, -2e-4, 3e-4, 0, 1e-5;
  const Positions expected = x + 1e-7 * u;
  advance_positions(x, u, 1e-7);
  EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-22);
  EXPECT_THROW(advance_positions(x, Positions::Zero(3, 3), 1e-7), Error);
}

// validation-data.md §8: dx = 0.5 um, dt = 1e-7 s, Gs = 5 uN/m, K = 50 Gs, mu = 1.2 mPa s: the area
// term binds with about 20 steps of margin (mu l / K / dt = 24 at l = 0.5 um).
TEST(StabilityMargins, HemoCellSettings) {
  Mesh mesh = icosphere(3, 1.0);
  const Topology topology = build_topology(mesh);
  const double unit_edge = make_membrane(mesh, topology, human_rbc_moduli()).reference.mean_edge_length;
  transform(mesh, Eigen::Matrix3d::Identity(), Vec3::Zero(), 0.5e-6 / unit_edge);  // mean edge 0.5 um
  Moduli m;
  m.ks = 3 * 5e-6;
  m.ka = (150 * 5e-6 - m.ks) / 2;
  m.bending = 2e-19;
  const Membrane membrane = make_membrane(mesh, topology, m);
  const StabilityMargins s = stability_margins(membrane, 1.2e-3, 1e-7);
  EXPECT_NEAR(s.area, 24.0, 1e-9);
  EXPECT_NEAR(s.shear, 1200.0, 1e-6);
  EXPECT_NEAR(s.bending, 1.2e-3 * 0.125e-18 / 2e-19 / 1e-7, 1e-9);
  EXPECT_EQ(s.smallest(), s.area);
  EXPECT_THROW(stability_margins(membrane, 1.2e-3, 0), Error);
  EXPECT_THROW(stability_margins(membrane, -1, 1e-7), Error);
}

// Dead loads equal to minus the membrane force of the uniformly inflated shape lambda X: the
// equilibrium is x = lambda X, and by the virial identity sum_i f_i . X_i = d/dlambda E(lambda X)
// = A0 dW/dlambda with the Skalak equibiaxial energy W(lambda) (I1 = 2(lambda^2 - 1),
// I2 = lambda^4 - 1), plus the volume term kV A0 (lambda^3 - 1) 3 lambda^2 (bending is unchanged
// by a uniform scaling).
TEST(Relaxation, InflatedSphereUnderDeadLoads) {
  const Mesh mesh = icosphere(2, 4e-6);
  const Membrane membrane = make_membrane(mesh, build_topology(mesh), human_rbc_moduli());
  const Moduli& m = membrane.moduli;
  const double lambda = 1.1;
  const Positions target = lambda * mesh.vertices;
  Positions loads;
  membrane_forces(membrane, target, loads);
  loads = -loads;

  const double i1 = 2 * (lambda * lambda - 1), i2 = std::pow(lambda, 4) - 1;
  const double dw_dlambda = m.ks / 12 * (2 * i1 * 4 * lambda + 8 * lambda - 8 * lambda * lambda * lambda) +
                            m.ka / 12 * 2 * i2 * 4 * lambda * lambda * lambda;
  const double v_ratio = membrane.reference.volume * (std::pow(lambda, 3) - 1) / membrane.reference.volume;
  const double a0 = membrane.reference.area;
  const double virial = a0 * dw_dlambda + m.volume * a0 * v_ratio * 3 * lambda * lambda;
  EXPECT_NEAR((loads.array() * mesh.vertices.array()).sum(), virial, 1e-9 * virial);

  Positions x = mesh.vertices;
  const RelaxationResult r = relax(membrane, loads, x, {1e-7, 100000});
  ASSERT_TRUE(r.converged) << r.iterations << " iterations, residual " << r.residual;
  EXPECT_GT(r.iterations, 10);
  EXPECT_LT((x - target).colwise().norm().maxCoeff(), 1e-4 * membrane.reference.mean_edge_length);
}

TEST(Relaxation, UnloadedReferenceIsAnEquilibrium) {
  const Mesh mesh = evans_fung_rbc(2);
  const Membrane membrane = make_membrane(mesh, build_topology(mesh), human_rbc_moduli());
  Positions x = mesh.vertices;
  const RelaxationResult r = relax(membrane, Positions::Zero(3, x.cols()), x);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_THROW(relax(membrane, Positions::Zero(3, 5), x), Error);
  EXPECT_THROW(relax(membrane, Positions::Zero(3, x.cols()), x, {0, 10}), Error);
}

}  // namespace
}  // namespace plexus::membrane
