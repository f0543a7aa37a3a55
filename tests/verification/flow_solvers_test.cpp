// Every solver choice gives the same pressure and fluxes on a graded perforation mesh with a
// heterogeneous porosity; reactions balance to round-off (direct) or to the CG tolerance; the
// AMG hierarchy is reused across exchanges while k changes little and CG warm-starts.

#include "flow/darcy_model.hpp"
#include "flow/flow_config.hpp"
#include "flow/mesh_builder.hpp"

#include <gtest/gtest.h>

#include <Eigen/Sparse>
#include <cmath>
#include <cstdio>

namespace {

constexpr double kRtol = 1e-10;

const coupler::CouplingMesh& mesh() {
  static const coupler::CouplingMesh m = [] {
    flow::PerforationSpec s = flow::schema_defaults().mesh.perforation;
    s.size_well = 0.0008;
    s.size_outer = 0.006;
    return flow::generate_perforation_mesh(s);
  }();
  return m;
}

flow::FlowConfig config(const std::string& solver) {
  flow::FlowConfig c = flow::schema_defaults();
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

  for (const std::string kind : {"cg_amg", "cg_sa", "cg_jacobi", "auto"}) {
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

// CHOLMOD's two factorisations give the same answer to round-off; "auto" picks by the size and
// the BLAS this process loaded, as bench/flow/blas.py measured.
TEST(FlowSolvers, SimplicialAndSupernodalFactorisationsAgree) {
  std::vector<std::vector<double>> p;
  for (const std::string f : {"simplicial", "supernodal"}) {
    flow::FlowConfig c = config("direct");
    c.solver.factorisation = f;
    flow::DarcyModel model(mesh(), c);
    model.set_porosity(porosity(0.0));
    const auto st = model.solve();
    EXPECT_LT(st.mass_balance, 1e-10) << f;
    p.push_back(model.pressure());
  }
  EXPECT_LT(max_rel_diff(p[0], p[1], 2.0e6), 1e-12);
  EXPECT_EQ(flow::resolve_factorisation("auto", 10000, true), "simplicial");
  EXPECT_EQ(flow::resolve_factorisation("auto", 100000, true), "supernodal");
  EXPECT_EQ(flow::resolve_factorisation("auto", 100000, false), "simplicial");
  EXPECT_EQ(flow::resolve_factorisation("auto", 500000, false), "supernodal");
  EXPECT_EQ(flow::resolve_factorisation("simplicial", 500000, true), "simplicial");
  flow::FlowConfig bad = config("direct");
  bad.solver.factorisation = "multifrontal";
  EXPECT_THROW(flow::DarcyModel(mesh(), bad), std::invalid_argument);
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

// At rtol 1e-8 alone a warm solve leaves the boundary fluxes unbalanced by more than the
// flux-balance rule's 1e-9. The imbalance is -t times the sum of the free rows' residual, which
// the project's own CG keeps at zero (deflation by the constant vector): the fluxes balance to
// round-off at the same rtol, with no restarted, 100x tighter solve (compute_fluxes' fallback)
// and no more iterations than the plain CG (one allowed: a different Krylov space).
TEST(FlowSolvers, FluxBalanceIsMetInsideTheWarmCgRun) {
  for (const char* kind : {"cg_gmg", "cg_sa", "cg_jacobi"}) {
    flow::FlowConfig c = config(kind);
    c.solver.rtol = 1e-8;
    flow::FlowConfig off = c;
    off.solver.flux_balance = 0.0;
    flow::DarcyModel with_rule(mesh(), c), without(mesh(), off);
    for (flow::DarcyModel* m : {&with_rule, &without}) {
      m->set_porosity(porosity(0.0));
      m->solve();
      m->set_porosity(porosity(0.3));
    }
    const auto plain = without.solve();
    const auto ruled = with_rule.solve();
    std::printf("%-9s plain: %d its, imbalance %.2e; deflated: %d its, imbalance %.2e\n", kind,
                plain.solve.iterations, plain.mass_balance, ruled.solve.iterations,
                ruled.mass_balance);
    EXPECT_EQ(plain.tightened, 0) << kind;
    EXPECT_GT(plain.mass_balance, c.solver.flux_balance) << kind << ": the scene needs the rule";
    EXPECT_LT(ruled.mass_balance, 1e-3 * c.solver.flux_balance) << kind << ": not round-off";
    EXPECT_EQ(ruled.tightened, 0) << kind << ": met by a restarted solve, not inside CG";
    EXPECT_LE(ruled.solve.iterations, plain.solve.iterations + 1) << kind;
  }
}

/// A perforation mesh of about 3e4 unknowns (bench/flow's sizing rule).
const coupler::CouplingMesh& fine_mesh() {
  static const coupler::CouplingMesh m = [] {
    const double f = std::sqrt(7131.0 / 3.0e4);
    flow::PerforationSpec s = flow::schema_defaults().mesh.perforation;
    s.size_well = 0.0005 * f;
    s.size_outer = 0.005 * f;
    return flow::generate_perforation_mesh(s);
  }();
  return m;
}

std::vector<double> fine_porosity(double shift) {
  const auto& m = fine_mesh();
  std::vector<double> phi(m.n_triangles());
  for (std::size_t e = 0; e < phi.size(); ++e) {
    const std::int32_t* t = &m.triangles[3 * e];
    const double x = (m.xy[2 * t[0]] + m.xy[2 * t[1]] + m.xy[2 * t[2]]) / 3.0;
    const double y = (m.xy[2 * t[0] + 1] + m.xy[2 * t[1] + 1] + m.xy[2 * t[2] + 1]) / 3.0;
    phi[e] = 0.25 + 0.15 * std::sin(40.0 * x + shift) * std::cos(30.0 * y);
  }
  return phi;
}

/// ||b - A x|| / ||b|| of the model's current pressure, computed here from the system.
double independent_residual(const flow::DarcyModel& model) {
  const auto& sys = model.system();
  const Eigen::VectorXd x = sys.restrict_to_free(model.pressure());
  return (sys.rhs() - sys.matrix() * x).norm() / sys.rhs().norm();
}

TEST(FlowSolvers, AmgIterationsStayBoundedAndTheToleranceIsReached) {
  flow::DarcyModel model(fine_mesh(), config("cg_amg"));
  ASSERT_GT(model.system().n_free(), 20000u);
  // Cold start (mean boundary pressure) to 1e-10 with k spanning two decades. A working
  // BoomerAMG V-cycle contracts the error ~10x per CG iteration, independently of the mesh size
  // (measured: 9 iterations here, 8 at 1e6 unknowns to 1e-8); Jacobi-CG needs ~600 and a
  // mis-set AMG (wrong smoother, no coarse levels) some tens to hundreds, so 15 catches those.
  model.set_porosity(fine_porosity(0.0));
  const auto cold = model.solve();
  EXPECT_LE(cold.solve.iterations, 15);
  EXPECT_LE(cold.solve.residual, kRtol);
  // The reported residual is the true one, not hypre's recursive estimate.
  EXPECT_LE(independent_residual(model), kRtol);
  EXPECT_NEAR(independent_residual(model), cold.solve.residual, 1e-3 * kRtol);

  // Next exchange, k moved by up to ~10 %: the hierarchy is reused with refreshed fine-level
  // values and CG warm-starts (measured: 8 iterations; the counts are deterministic, the margin
  // is for other hypre versions).
  model.set_porosity(fine_porosity(0.05));
  const auto warm = model.solve();
  std::printf("unknowns %zu: cold %d iterations (residual %.2e), warm %d iterations\n",
              model.system().n_free(), cold.solve.iterations, cold.solve.residual,
              warm.solve.iterations);
  EXPECT_TRUE(warm.solve.setup_reused);
  EXPECT_LE(warm.solve.iterations, 12);
  EXPECT_LE(independent_residual(model), kRtol);
}

TEST(FlowSolvers, NonConvergenceIsAnErrorNotAnAnswer) {
  flow::FlowConfig c = config("cg_jacobi");
  c.solver.max_iterations = 5; // far too few for this mesh
  flow::DarcyModel model(mesh(), c);
  model.set_porosity(porosity(0.0));
  EXPECT_THROW(model.solve(), flow::SolverError);

  // The same for CG + AMG, whose iterations run inside hypre: two V-cycles cannot reach 1e-10.
  flow::FlowConfig amg = config("cg_amg");
  amg.solver.max_iterations = 2;
  flow::DarcyModel amg_model(mesh(), amg);
  amg_model.set_porosity(porosity(0.0));
  EXPECT_THROW(amg_model.solve(), flow::SolverError);
}

} // namespace
