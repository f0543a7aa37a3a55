// Manufactured solution with a permeability jump along x = 1/2 (aligned with element edges):
// p = sin(2 pi x) cos(pi y) / k(x), k = k_left for x < 1/2, k_right otherwise. p and the flux
// k dp/dx are continuous across the jump, and -div(k grad p) = 5 pi^2 sin(2 pi x) cos(pi y)
// does not depend on k. Expected: L2 rate 2, H1 rate 1.

#include "flow/darcy_system.hpp"
#include "flow/flow_config.hpp"
#include "flow/linear_solver.hpp"
#include "flow/mesh_builder.hpp"
#include "flow_test_support.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <numbers>

namespace {

constexpr double kLeft = 1.0, kRight = 10.0; // mobility k/mu, m^2/(Pa s)
constexpr double kPi = std::numbers::pi;

double mobility_at(double x) {
  return x < 0.5 ? kLeft : kRight;
}
double exact(double x, double y) {
  return std::sin(2 * kPi * x) * std::cos(kPi * y) / mobility_at(x);
}

struct Errors {
  double n_nodes, l2, h1, balance;
};

Errors run(int n) {
  const coupler::CouplingMesh mesh = flow::make_rectangle_mesh(1.0, 1.0, n, n);
  flow::DarcySystem sys(mesh, {"left", "right", "bottom", "top"}, 1.0);
  std::vector<double> mobility(mesh.n_triangles()), nodal(mesh.n_nodes());
  std::vector<double> centroid_x(mesh.n_triangles());
  for (std::size_t e = 0; e < mesh.n_triangles(); ++e) {
    double cx = 0.0;
    for (int i = 0; i < 3; ++i) {
      cx += mesh.xy[2 * mesh.triangles[3 * e + i]] / 3.0;
    }
    centroid_x[e] = cx;
    mobility[e] = mobility_at(cx);
  }
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    nodal[i] = exact(mesh.xy[2 * i], mesh.xy[2 * i + 1]);
  }
  sys.set_dirichlet_values(nodal);
  sys.set_load(flow_test::load_vector(mesh, [](double x, double y) {
    return 5 * kPi * kPi * std::sin(2 * kPi * x) * std::cos(kPi * y);
  }));
  sys.assemble_system(mobility);
  flow::SolverOptions o = flow::schema_defaults().solver;
  o.kind = "direct";
  auto solver = flow::make_linear_solver(o, sys.n_free());
  solver->update(sys.matrix(), true);
  Eigen::VectorXd x;
  solver->solve(sys.rhs(), x);
  std::vector<double> p;
  sys.expand(x, p);

  // The exact solution is evaluated with the element's own k, so the quadrature never
  // straddles the jump.
  const auto grad = sys.pressure_gradient(p);
  const double h1 = flow_test::h1_error(mesh, grad, [&](double x, double y, std::size_t e) {
    const double k = mobility_at(centroid_x[e]);
    return std::array<double, 2>{2 * kPi * std::cos(2 * kPi * x) * std::cos(kPi * y) / k,
                                 -kPi * std::sin(2 * kPi * x) * std::sin(kPi * y) / k};
  });
  // Exact p is smooth inside each half; the L2 integrand uses the same per-element k.
  const double l2 = flow_test::l2_error(mesh, p, [&](double x, double y, std::size_t e) {
    return std::sin(2 * kPi * x) * std::cos(kPi * y) / mobility_at(centroid_x[e]);
  });
  const auto q = sys.boundary_fluxes(p);
  double sum = -sys.total_source(), scale = std::abs(sys.total_source());
  for (double v : q) {
    sum += v;
    scale = std::max(scale, std::abs(v));
  }
  return {static_cast<double>(mesh.n_nodes()), l2, h1, std::abs(sum) / scale};
}

TEST(FlowManufactured, JumpAlignedWithEdgesGivesL2RateTwoAndH1RateOne) {
  std::vector<Errors> e;
  for (int n : {8, 16, 32, 64}) {
    e.push_back(run(n));
    std::printf("n_nodes %6.0f  L2 %.4e  H1 %.4e  balance %.2e\n", e.back().n_nodes, e.back().l2,
                e.back().h1, e.back().balance);
  }
  for (std::size_t i = 1; i < e.size(); ++i) {
    const double r2 = flow_test::rate(e[i - 1].l2, e[i].l2, e[i - 1].n_nodes, e[i].n_nodes);
    const double r1 = flow_test::rate(e[i - 1].h1, e[i].h1, e[i - 1].n_nodes, e[i].n_nodes);
    std::printf("refinement %zu: L2 rate %.3f, H1 rate %.3f\n", i, r2, r1);
    if (i + 1 == e.size()) {
      // Structured halving: the finest pair is in the asymptotic range; 0.1 absorbs the
      // (n+1)^2 node count used as the size measure.
      EXPECT_NEAR(r2, 2.0, 0.1);
      EXPECT_NEAR(r1, 1.0, 0.1);
    }
  }
  for (const Errors& x : e) {
    // Direct solve, source included: fluxes balance the load to round-off.
    EXPECT_LT(x.balance, 1e-10);
  }
}

} // namespace
