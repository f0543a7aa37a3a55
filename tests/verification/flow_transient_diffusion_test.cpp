// Transient Darcy (backward Euler, lumped P1 mass) against 1-D Terzaghi-type diffusion on a
// strip: p = p0 at t = 0, p = 0 at x = 0 from t = 0+, no flow at x = L. With c = k/(mu S),
//   p(x,t) = p0 sum_n 4/((2n+1) pi) sin((2n+1) pi x/(2L)) exp(-(2n+1)^2 pi^2 c t/(4 L^2)).
// Checks: first order in dt, second in h, the steady limit equals DarcyModel, and per step
// sum of boundary fluxes + storage change ~ 0.

#include "flow/darcy_model.hpp"
#include "flow/darcy_transient.hpp"
#include "flow/flow_config.hpp"
#include "flow/mesh_builder.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace {

constexpr double kL = 1.0, kP0 = 1.0e6, kMu = 1.0e-3, kK = 1.0e-12, kS = 1.0e-9;
constexpr double kC = kK / (kMu * kS);    // m^2/s, consolidation coefficient (1e-0 here)
constexpr double kT = 0.1 * kL * kL / kC; // s, T_v = 0.1: the front has crossed a third of L

double series(double x, double t) {
  double p = 0.0;
  for (int n = 0; n < 400; ++n) {
    const double m = (2 * n + 1) * std::numbers::pi / (2 * kL);
    p += 2.0 / (m * kL) * std::sin(m * x) * std::exp(-m * m * kC * t);
  }
  return kP0 * p;
}

flow::FlowConfig strip_config() {
  flow::FlowConfig c = flow::schema_defaults();
  c.viscosity = kMu;
  c.boundary_pressure = {{"left", 0.0}};
  c.permeability.kind = flow::PermeabilityKind::Constant;
  c.permeability.value = kK;
  c.solver.kind = "direct";
  return c;
}

struct Run {
  double error;         // Pa, max nodal error at kT
  double worst_balance; // max over steps of |sum flux + storage| / scale
};

/// A strip of nx square cells of side h = L/nx (one row), tags left/right/top/bottom.
/// `smooth`: start from the first series mode p0 sin(pi x/2L) instead of the sudden drawdown,
/// whose exact solution is that mode decaying as exp(-pi^2 c t/4L^2).
Run run_strip(int nx, int steps, bool smooth = false) {
  const flow::FlowConfig c = strip_config();
  flow::TransientConfig tc;
  tc.storage = kS;
  tc.initial = "uniform";
  tc.initial_pressure = kP0;
  flow::DarcyTransientModel model(flow::make_rectangle_mesh(kL, kL / nx, nx, 1), c, tc);
  model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
  const double m1 = std::numbers::pi / (2 * kL);
  if (smooth) {
    std::vector<double> p0(model.mesh().n_nodes());
    for (std::size_t i = 0; i < p0.size(); ++i) {
      p0[i] = kP0 * std::sin(m1 * model.mesh().xy[2 * i]);
    }
    model.set_pressure(p0);
  }
  Run r{0.0, 0.0};
  for (int s = 0; s < steps; ++s) {
    const auto st = model.step(kT / steps);
    r.worst_balance = std::max(r.worst_balance, st.balance);
  }
  const auto& m = model.mesh();
  for (std::size_t i = 0; i < m.n_nodes(); ++i) {
    const double x = m.xy[2 * i];
    const double exact =
        smooth ? kP0 * std::sin(m1 * x) * std::exp(-m1 * m1 * kC * kT) : series(x, kT);
    r.error = std::max(r.error, std::abs(model.pressure()[i] - exact));
  }
  return r;
}

TEST(FlowTransient, ConstantPermeabilityIsRecognised) {
  // The test's analytic c needs k independent of porosity.
  flow::FlowConfig c = strip_config();
  std::vector<double> k;
  flow::evaluate(c.permeability, std::vector<double>{0.1, 0.5}, k);
  ASSERT_DOUBLE_EQ(k[0], kK);
  ASSERT_DOUBLE_EQ(k[1], kK);
}

TEST(FlowTransient, FirstOrderInTime) {
  // nx = 400: the h^2 error (~1e-5 p0) stays far below the dt errors measured here.
  std::vector<double> e;
  for (int steps : {10, 20, 40, 80}) {
    e.push_back(run_strip(400, steps).error);
    std::printf("steps %3d  max nodal error %.4e Pa\n", steps, e.back());
  }
  for (std::size_t i = 1; i < e.size(); ++i) {
    const double order = std::log2(e[i - 1] / e[i]);
    // Backward Euler: order 1, approached from below or above by ~0.15 at these dt.
    EXPECT_GT(order, 0.85) << "steps " << (10 << i);
    EXPECT_LT(order, 1.2) << "steps " << (10 << i);
  }
  EXPECT_LT(e.back(), 0.01 * kP0); // sanity: the solution is the series one
}

TEST(FlowTransient, SecondOrderInSpace) {
  // Smooth data (the first mode), so the rate is the scheme's and not the sudden drawdown's
  // initial layer. Square cells (strip height h): a fixed-height strip changes the cell aspect
  // ratio with nx and is not in the asymptotic regime at these h. 40000 steps: the dt error
  // (~1 Pa) stays far below the h errors measured here (1e2..6e3 Pa).
  std::vector<double> e;
  for (int nx : {5, 10, 20, 40}) {
    e.push_back(run_strip(nx, 40000, true).error);
    std::printf("nx %3d  max nodal error %.4e Pa\n", 5 << (e.size() - 1), e.back());
  }
  for (std::size_t i = 1; i < e.size(); ++i) {
    const double order = std::log2(e[i - 1] / e[i]);
    EXPECT_GT(order, 1.8) << "nx " << (5 << i); // P1 + lumped mass: h^2 at the nodes
  }
}

TEST(FlowTransient, MassBalancePerStep) {
  // Sum of fluxes + storage change is the free-row residual: solver tolerance (direct: ~1e-12).
  EXPECT_LT(run_strip(50, 20).worst_balance, 1e-9);
}

TEST(FlowTransient, SteadyLimitEqualsTheSteadySolver) {
  // A heterogeneous case on the perforation-like rectangle with two pressure boundaries.
  flow::FlowConfig c = flow::schema_defaults();
  c.viscosity = kMu;
  c.boundary_pressure = {{"left", kP0}, {"right", 0.0}};
  c.permeability.kind = flow::PermeabilityKind::KozenyCarman;
  c.permeability.coefficient = 1e-10;
  c.solver.kind = "direct";
  const auto mesh = flow::make_rectangle_mesh(1.0, 0.5, 30, 15);
  std::vector<double> phi(mesh.n_triangles());
  for (std::size_t e = 0; e < phi.size(); ++e) {
    phi[e] = 0.1 + 0.3 * std::abs(std::sin(0.37 * static_cast<double>(e)));
  }
  flow::DarcyModel steady(mesh, c);
  steady.set_porosity(phi);
  steady.solve();

  flow::TransientConfig tc;
  tc.storage = kS;
  tc.initial = "uniform";
  tc.initial_pressure = 0.3 * kP0;
  flow::DarcyTransientModel model(mesh, c, tc);
  model.set_porosity(phi);
  // dt = 1e20 diffusion times: S M/dt is 1e-20 of K, below round-off.
  for (int s = 0; s < 3; ++s) {
    model.step(1e20);
  }
  double diff = 0.0;
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    diff = std::max(diff, std::abs(model.pressure()[i] - steady.pressure()[i]));
  }
  EXPECT_LT(diff / kP0, 1e-10); // direct solves of the same SPD system: round-off
  for (std::size_t t = 0; t < mesh.n_tags(); ++t) {
    EXPECT_NEAR(model.fluxes()[t], steady.fluxes()[t],
                1e-9 * std::abs(steady.fluxes()[flow::find_tag(mesh, "left")]));
  }

  // The "steady" initial pressure starts in equilibrium: one finite step does not move it.
  tc.initial = "steady";
  flow::DarcyTransientModel eq(mesh, c, tc);
  eq.set_porosity(phi);
  const auto st = eq.step(1e-3);
  diff = 0.0;
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    diff = std::max(diff, std::abs(eq.pressure()[i] - steady.pressure()[i]));
  }
  EXPECT_LT(diff / kP0, 1e-10);
  EXPECT_LT(std::abs(st.storage_change), 1e-9 * std::abs(steady.fluxes()[0]) + 1e-30);
}

TEST(FlowTransient, WindowLengthFromTheCase) {
  const auto c = flow::parse_transient_config(
      "schema = 1\n[case]\nname = \"t\"\n[dem.time]\ndt = 2e-6\n[coupling]\nwindows = 1\n"
      "exchange_every = 50\n"
      "[flow.transient]\nstorage = 3e-9\ninitial = \"uniform\"\ninitial_pressure = 5.0\n",
      "t.toml");
  EXPECT_DOUBLE_EQ(c.window, 1e-4);
  EXPECT_DOUBLE_EQ(c.storage, 3e-9);
  EXPECT_EQ(c.initial, "uniform");
  const auto w = flow::parse_transient_config(
      "schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = 1\n[flow.transient]\nwindow = 0.5\n",
      "t.toml");
  EXPECT_DOUBLE_EQ(w.window, 0.5);
  try {
    flow::parse_transient_config("schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = "
                                 "1\n[flow.transient]\nstorage = -1.0\n",
                                 "bad.toml");
    FAIL() << "negative storage accepted";
  } catch (const flow::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.toml"), std::string::npos) << what;
    EXPECT_NE(what.find("flow.transient.storage"), std::string::npos) << what;
    EXPECT_NE(what.find("-1"), std::string::npos) << what;
  }
}

} // namespace
