// Every solver choice gives the same pressure and fluxes on a graded perforation mesh with a
// heterogeneous porosity; reactions balance to round-off (direct) or to the CG tolerance; the
// AMG hierarchy is reused across exchanges while k changes little and CG warm-starts.

#include "flow/darcy_model.hpp"
#include "flow/mesh_builder.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

constexpr double kRtol = 1e-10;

const coupler::CouplingMesh& mesh() {
  static const coupler::CouplingMesh m = [] {
    flow::PerforationSpec s;
    s.size_well = 0.0008;
    s.size_outer = 0.006;
    return flow::generate_perforation_mesh(s);
  }();
  return m;
}

flow::FlowConfig config(const std::string& solver) {
  flow::FlowConfig c;
  c.boundary_pressure = {{"outer", 2.0e6}, {"well", 1.0e5}};
  c.permeability.coefficient = 1e-10;
  c.solver.kind = solver;
  c.solver.rtol = kRtol;
  return c;
}

/// A smooth but strongly varying porosity (k spans about two decades).
std::vector<double> porosity(double shift) {
  const auto& m = mesh();
  std::vector<double> phi(m.n_triangles());
  for (std::size_t e = 0; e < phi.size(); ++e) {
    const std::int32_t* t = &m.triangles[3 * e];
    const double x = (m.xy[2 * t[0]] + m.xy[2 * t[1]] + m.xy[2 * t[2]]) / 3.0;
    const double y = (m.xy[2 * t[0] + 1] + m.xy[2 * t[1] + 1] + m.xy[2 * t[2] + 1]) / 3.0;
    phi[e] = 0.25 + 0.15 * std::sin(40.0 * x + shift) * std::cos(30.0 * y);
  }
  return phi;
}

double max_rel_diff(const std::vector<double>& a, const std::vector<double>& b, double scale) {
  double d = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    d = std::max(d, std::abs(a[i] - b[i]));
  }
  return d / scale;
}

TEST(FlowSolvers, EverySolverGivesTheDirectAnswer) {
  flow::DarcyModel direct(mesh(), config("direct"));
  direct.set_porosity(porosity(0.0));
  const auto sd = direct.solve();
  EXPECT_LT(sd.mass_balance, 1e-10); // Cholesky: round-off
  const double q_ref = direct.fluxes()[flow::find_tag(mesh(), "well")];

  for (const std::string kind : {"cg_amg", "cg_jacobi", "auto"}) {
    flow::DarcyModel model(mesh(), config(kind));
    model.set_porosity(porosity(0.0));
    const auto st = model.solve();
    // CG stops at ||r|| <= 1e-10 ||b||; the pressure error is that times the condition
    // number of a graded mesh (~1e4 here), so 1e-6 of the pressure range is a safe bound.
    EXPECT_LT(max_rel_diff(model.pressure(), direct.pressure(), 2.0e6), 1e-6) << kind;
    const double q = model.fluxes()[flow::find_tag(mesh(), "well")];
    EXPECT_NEAR(q / q_ref, 1.0, 1e-6) << kind;
    // The flux sum is t * sum of the free-row residual, bounded by sqrt(n) rtol ||b||.
    EXPECT_LT(st.mass_balance, 1e3 * kRtol) << kind;
    EXPECT_LE(st.solve.residual, kRtol) << kind;
  }
}

TEST(FlowSolvers, AmgHierarchyIsReusedWhileKChangesLittle) {
  flow::FlowConfig c = config("cg_amg");
  c.solver.amg_rebuild_tolerance = 0.5;
  flow::DarcyModel model(mesh(), c);
  model.set_porosity(porosity(0.0));
  const auto first = model.solve();
  EXPECT_FALSE(first.solve.setup_reused);

  // Same porosity again: the warm start is already converged.
  model.set_porosity(porosity(0.0));
  const auto again = model.solve();
  EXPECT_TRUE(again.solve.setup_reused);
  EXPECT_EQ(again.solve.iterations, 0);

  // A small shift of the field: k moves by well under e^0.5, hierarchy kept, answer still right.
  model.set_porosity(porosity(0.02));
  const auto moved = model.solve();
  EXPECT_TRUE(moved.solve.setup_reused);
  EXPECT_LT(moved.max_log_k_change, 0.5);
  flow::DarcyModel direct(mesh(), config("direct"));
  direct.set_porosity(porosity(0.02));
  direct.solve();
  // As in EverySolverGivesTheDirectAnswer: CG tolerance times the conditioning.
  EXPECT_LT(max_rel_diff(model.pressure(), direct.pressure(), 2.0e6), 1e-6);

  // A large change rebuilds.
  model.set_porosity(porosity(2.0));
  const auto rebuilt = model.solve();
  EXPECT_GT(rebuilt.max_log_k_change, 0.5);
  EXPECT_FALSE(rebuilt.solve.setup_reused);
}

TEST(FlowSolvers, NonConvergenceIsAnErrorNotAnAnswer) {
  flow::FlowConfig c = config("cg_jacobi");
  c.solver.max_iterations = 5; // far too few for this mesh
  flow::DarcyModel model(mesh(), c);
  model.set_porosity(porosity(0.0));
  EXPECT_THROW(model.solve(), flow::SolverError);
}

} // namespace
