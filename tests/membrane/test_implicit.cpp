// The linearly implicit membrane update (membrane/dynamics.hpp, advance_positions_implicit).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <random>

#include "plexus/membrane/dynamics.hpp"
#include "plexus/membrane/generators.hpp"
#include "plexus/membrane/mobility.hpp"
#include "plexus/membrane/topology.hpp"

using namespace plexus::membrane;

namespace {

struct Capsule {
  Mesh mesh;
  Membrane membrane;
};

Capsule capsule(double ks, double ka, int subdivisions = 3) {
  Mesh m = icosphere(subdivisions, 4.5e-6);
  Moduli moduli;
  moduli.ks = ks;
  moduli.ka = ka;
  return {m, make_membrane(m, build_topology(m), moduli)};
}

}  // namespace

// A fluid modelled as a local mobility g (u = g F(X), the response to the forces spread this step)
// makes the update X+ = X + dt [g F(X) + m (F(X+) - F(X))]: backward Euler for m = g. From a
// perturbed, inflated shape the energy falls at every step for steps far beyond the explicit
// limit (dt g k >> 1), also when m over- or underestimates g by up to a factor 2 the other way
// (m >= g / 2, dynamics.hpp), and grows when m underestimates g by more. Kills: the sign of the
// correction (checked).
TEST(ImplicitUpdate, RelaxesStiffPerturbationsMonotonically) {
  Capsule c = capsule(3e-4, 3e-2);  // C = 100
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.02 * 4.5e-6 / 8);
  Positions x = c.mesh.vertices;
  for (int n = 0; n < x.cols(); ++n)
    for (int a = 0; a < 3; ++a) x(a, n) += noise(rng);
  x *= 1.01;  // and inflated by 1 %
  const Positions x_start = x;
  for (double ratio : {1.0, 0.6, 1.8}) {  // g / m, all with m >= g / 2
  x = x_start;
  const double m = 1 / (6 * M_PI * 1.2e-3 * 1.73e-6);
  ImplicitStep step;
  step.mobility = [m](const Positions& f, Positions& u) { u = m * f; };
  const double g = ratio * m;
  const double dt = 1.4e-6;  // explicit margin about 0.03 at these moduli
  double e = membrane_energy(c.membrane, x).total();
  const double e0 = e;
  Positions f(3, x.cols());
  for (int k = 0; k < 40; ++k) {
    membrane_forces(c.membrane, x, f);
    const Positions u = g * f;
    const auto r = advance_positions_implicit(c.membrane, x, u, dt, step);
    const double e_new = membrane_energy(c.membrane, x).total();
    if (k % 8 == 0)
      std::printf("g/m %.1f step %d: energy %.4e, %d iterations, residual %.1e%s\n", ratio, k, e_new, r.iterations,
                  r.residual, r.converged ? "" : " NOT CONVERGED");
    EXPECT_LT(e_new, e) << "g/m " << ratio << " step " << k;
    e = e_new;
  }
  EXPECT_LT(e, 0.5 * e0) << "g/m " << ratio;
  }
  // m < g / 2 is outside the bound: with g = 3 m the stiffest modes are amplified by about
  // 1 - g / m = -2 per step, as the analysis says.
  {
    x = x_start;
    const double m = 1 / (6 * M_PI * 1.2e-3 * 1.73e-6);
    ImplicitStep step;
    step.mobility = [m](const Positions& f, Positions& u) { u = m * f; };
    Positions f(3, x.cols());
    for (int k = 0; k < 40; ++k) {
      membrane_forces(c.membrane, x, f);
      advance_positions_implicit(c.membrane, x, 3 * m * f, 1.4e-6, step);
    }
    EXPECT_FALSE(membrane_energy(c.membrane, x).total() < membrane_energy(c.membrane, x_start).total())
        << "g = 3 m did not grow";
  }
  // The same steps explicitly (m = 0) blow up: the test is in the stiff regime.
  x = x_start;
  const double g = 1 / (6 * M_PI * 1.2e-3 * 1.73e-6);
  Positions f(3, x.cols());
  for (int k = 0; k < 10; ++k) {
    membrane_forces(c.membrane, x, f);
    advance_positions(x, g * f, 1.4e-6);
  }
  EXPECT_FALSE(membrane_energy(c.membrane, x).total() <= 10 * membrane_energy(c.membrane, x_start).total())
      << "NaN or grown tenfold";
}

// The step mobility (mobility.hpp): G is the Gram matrix of the nodes' kernels, so c G is symmetric
// and positive semi-definite, and a lone node's diagonal is (sum_k phi_k^2)^3 = (3/8)^3 for
// Peskin's kernel at any offset (Peskin 2002, eq. 6.4). Kills: a weight taken at the wrong node
// (first + k - X off by one: checked, the diagonal fails), a missing axis in the product.
TEST(StepMobility, IsTheSymmetricGramMatrixOfTheKernels) {
  const double dx = 1e-6, c = 2.0;
  StepMobility lone(plexus::DeltaKernel::Peskin4, dx, c);
  for (double offset : {0.0, 0.3, 0.5, 0.77}) {
    Positions x(3, 1);
    x << (10 + offset) * dx, (3 - offset) * dx, (-7 + 0.5 * offset) * dx;
    lone.set_positions(x);
    Positions f = Positions::Zero(3, 1), u;
    f(1, 0) = 1.0;
    lone.apply(f, u);
    EXPECT_NEAR(u(1, 0), c * std::pow(3.0 / 8.0, 3), 1e-12) << "offset " << offset;
    EXPECT_NEAR(u(0, 0), 0.0, 1e-15);
  }
  Capsule cap = capsule(3e-4, 3e-2);
  StepMobility m(plexus::DeltaKernel::Cosine4, dx, c);
  m.set_positions(cap.mesh.vertices);
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  Positions f1(3, cap.mesh.vertices.cols()), f2(3, cap.mesh.vertices.cols()), u1, u2;
  for (Eigen::Index i = 0; i < f1.size(); ++i) {
    f1.data()[i] = n01(rng);
    f2.data()[i] = n01(rng);
  }
  m.apply(f1, u1);
  m.apply(f2, u2);
  const double a = (f2.array() * u1.array()).sum(), b = (f1.array() * u2.array()).sum();
  EXPECT_NEAR(a, b, 1e-12 * std::abs(a)) << "symmetric";
  EXPECT_GT((f1.array() * u1.array()).sum(), 0) << "positive";
  // A smooth mode (every node pushed the same way) is answered about (nodes within a kernel's
  // reach) times more strongly than a lone node: the reason a self-mobility cannot stabilise it.
  Positions ones = Positions::Zero(3, f1.cols()), u;
  ones.row(0).setOnes();
  m.apply(ones, u);
  const double smooth = u.row(0).mean() / c, self = std::pow(3.0 / 8.0, 3);
  std::printf("smooth-mode response / lone-node response: %.1f\n", smooth / self);
  EXPECT_GT(smooth / self, 10.0);
}

// The explicit step number (mobility.hpp) against a dense eigen-decomposition of dt c G H on a
// 162-node capsule (H assembled column by column from central differences of the forces, c G from
// the mobility applied to unit vectors), and explicit Euler with the fluid modelled as its step
// response, X+ = X + dt c G F(X): stable just below S = 2, unstable just above, as 1 - S says.
// Kills: the factor dt dropped from the result (the step number is 1/dt too large; checked).
TEST(ExplicitStepNumber, IsTheLargestEigenvalueOfTheStepMap) {
  Capsule c = capsule(3e-4, 3e-2, 2);
  const Eigen::Index n = c.mesh.vertices.cols(), dof = 3 * n;
  const double dx = 1e-6, rho = 1025.0, dt = 1e-7;
  StepMobility mobility(plexus::DeltaKernel::Cosine4, dx, dt / (rho * dx * dx * dx));
  const double s = explicit_step_number(c.membrane, c.mesh.vertices, mobility, dt);

  Eigen::MatrixXd h(dof, dof), g(dof, dof);
  const double eps = 1e-6 * c.membrane.reference.mean_edge_length;
  Positions plus(3, n), minus(3, n), unit = Positions::Zero(3, n), column;
  mobility.set_positions(c.mesh.vertices);
  for (Eigen::Index k = 0; k < dof; ++k) {
    unit.data()[k] = 1;
    membrane_forces(c.membrane, c.mesh.vertices + eps * unit, plus);
    membrane_forces(c.membrane, c.mesh.vertices - eps * unit, minus);
    h.col(k) = Eigen::Map<const Eigen::VectorXd>(Positions((minus - plus) / (2 * eps)).data(), dof);
    mobility.apply(unit, column);
    g.col(k) = Eigen::Map<const Eigen::VectorXd>(column.data(), dof);
    unit.data()[k] = 0;
  }
  const Eigen::VectorXcd eigenvalues = Eigen::EigenSolver<Eigen::MatrixXd>(dt * g * h, false).eigenvalues();
  const double dense = eigenvalues.cwiseAbs().maxCoeff();
  std::printf("explicit step number: power iteration %.6g, dense %.6g\n", s, dense);
  EXPECT_NEAR(s, dense, 1e-3 * dense);

  // The toy coupled step at dt scaled so that S = 1.9 and S = 2.1 (S grows as dt^2).
  Positions x0 = c.mesh.vertices;
  for (Eigen::Index i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) x0(a, i) += 1e-4 * dx * std::sin(3.0 * static_cast<double>(i) + a);
  for (double target : {1.9, 2.1}) {
    const double step = dt * std::sqrt(target / s);
    StepMobility toy(plexus::DeltaKernel::Cosine4, dx, step / (rho * dx * dx * dx));
    Positions x = x0, f(3, n), u;
    const double e0 = membrane_energy(c.membrane, x).total();
    for (int k = 0; k < 400; ++k) {
      membrane_forces(c.membrane, x, f);
      toy.set_positions(x);
      toy.apply(f, u);
      advance_positions(x, u, step);
    }
    const double e = membrane_energy(c.membrane, x).total();
    std::printf("S = %.1f: energy %.3e -> %.3e over 400 explicit steps\n", target, e0, e);
    if (target < 2)
      EXPECT_LT(e, e0) << "S = 1.9 must decay";
    else
      EXPECT_FALSE(e < 10 * e0) << "S = 2.1 must grow";
  }
}
