// The smoothed-aggregation multigrid solver (cg_sa), which needs no nested meshes: it gives the
// direct answer on graded meshes, its iteration count stays bounded as the mesh is refined (a
// wrong prolongation, coarse operator or smoother damping shows here first), it copes with k
// jumping by 1e3 between neighbouring triangles and with cells stretched 1:50, a hierarchy kept
// across an update still converges to the new answer, the result does not depend on the run,
// and auto picks it for a mesh without levels.

#include "flow/darcy_model.hpp"
#include "flow/darcy_system.hpp"
#include "flow/flow_config.hpp"
#include "flow/linear_solver.hpp"
#include "flow/mesh_builder.hpp"
#include "flow_test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

namespace {

constexpr double kRw = 0.01, kRe = 0.1;  // m
constexpr double kPw = 0.0, kPe = 1.0e6; // Pa
constexpr double kMu = 1e-3;             // Pa s

/// A gmsh perforation mesh graded 10:1 from the well to the outer circle (no refinements:
/// what a user's own mesh looks like to the solver). `scale` divides both sizes.
coupler::CouplingMesh graded(double scale) {
  flow::PerforationSpec s = flow::schema_defaults().mesh.perforation;
  s.well_radius = kRw;
  s.outer_radius = kRe;
  s.size_well = 0.001 / scale;
  s.size_outer = 0.01 / scale;
  return flow::generate_perforation_mesh(s);
}

flow::DarcySystem perforation_system(const coupler::CouplingMesh& m) {
  flow::DarcySystem system(m, {"outer", "well"}, 1.0);
  system.set_boundary_pressure("outer", kPe);
  system.set_boundary_pressure("well", kPw);
  return system;
}

std::unique_ptr<flow::LinearSolver> solver(const std::string& kind, std::size_t n,
                                           double rtol = 1e-10) {
  flow::SolverOptions o = flow::schema_defaults().solver;
  o.kind = kind;
  o.rtol = rtol;
  return flow::make_linear_solver(o, n);
}

struct Comparison {
  int iterations;
  double difference; // max |x - x_direct| / max |x_direct|
};

/// cg_sa from x = 0 against the direct solve of the same system.
Comparison sa_against_direct(const flow::DarcySystem& system, double rtol = 1e-10) {
  auto sa = solver("cg_sa", system.n_free(), rtol);
  sa->update(system.matrix(), true);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(system.n_free()));
  const flow::SolveStats st = sa->solve(system.rhs(), x);
  EXPECT_EQ(st.method, "cg_sa");
  auto direct = solver("direct", system.n_free());
  direct->update(system.matrix(), true);
  Eigen::VectorXd y;
  direct->solve(system.rhs(), y);
  return {st.iterations, (x - y).lpNorm<Eigen::Infinity>() / y.lpNorm<Eigen::Infinity>()};
}

TEST(FlowSa, SameAnswerAsDirectAndMeshIndependentIterations) {
  // Arrange / Act: three graded meshes, each with about 4x the unknowns of the last.
  std::vector<int> iterations;
  for (const double scale : {1.0, 2.0, 4.0}) {
    const coupler::CouplingMesh m = graded(scale);
    flow::DarcySystem system = perforation_system(m);
    system.assemble_system(flow_test::wave_mobility(m, kMu));
    const Comparison c = sa_against_direct(system);
    std::printf("scale %.0f: %zu unknowns, %d iterations, max diff %.2e\n", scale, system.n_free(),
                c.iterations, c.difference);
    // Assert: a residual of 1e-10 ||b|| leaves differences of about cond * 1e-10; 1e-7 of
    // max |p| is well above that and far below any wrong answer.
    EXPECT_LT(c.difference, 1e-7);
    iterations.push_back(c.iterations);
  }
  // Smoothed aggregation contracts by ~0.15 per iteration at every size (measured 12, 12, 12
  // to 1e-10 here): 22 fails for a broken prolongation or coarse operator, which take tens to
  // hundreds, and the spread bounds the growth with the number of levels.
  for (int its : iterations) {
    EXPECT_LE(its, 22);
  }
  EXPECT_LE(*std::max_element(iterations.begin(), iterations.end()) -
                *std::min_element(iterations.begin(), iterations.end()),
            4);
}

TEST(FlowSa, PermeabilityJumpsOfAThousandBetweenTriangles) {
  // Arrange: k = 1e-12 or 1e-9 m^2 per triangle at random, so the jumps sit on every edge
  // and cross every aggregate.
  const coupler::CouplingMesh m = graded(2.0);
  flow::DarcySystem system = perforation_system(m);
  std::mt19937 rng(7);
  std::vector<double> mobility(m.n_triangles());
  for (double& k : mobility) {
    k = ((rng() & 1u) ? 1e-12 : 1e-9) / kMu;
  }
  system.assemble_system(mobility);
  // Act
  const Comparison c = sa_against_direct(system);
  auto jacobi = solver("cg_jacobi", system.n_free());
  jacobi->update(system.matrix(), true);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(system.n_free()));
  const int jacobi_its = jacobi->solve(system.rhs(), x).iterations;
  std::printf("k jumps 1e3: cg_sa %d iterations (cg_jacobi %d), max diff %.2e\n", c.iterations,
              jacobi_its, c.difference);
  // Assert: the strength of connection keeps the weak links out of the aggregates: bounded
  // at 40 (measured 17, against 12 for the smooth k), and at least 10x fewer than diagonal
  // scaling (381).
  EXPECT_LE(c.iterations, 40);
  EXPECT_LT(10 * c.iterations, jacobi_its);
  EXPECT_LT(c.difference, 1e-6); // contrast 1e3 raises the condition number by about that
}

TEST(FlowSa, StretchedCellsAndDirichletOnOneSideOnly) {
  // Arrange: a 2 m x 1 m rectangle of 400 x 8 cells (aspect 1:25 after the diagonal split),
  // pressure on the left and right, top and bottom sealed: the answer is linear in x, which
  // P1 reproduces exactly.
  flow::FlowConfig c = flow::schema_defaults();
  c.viscosity = kMu;
  c.permeability.kind = flow::PermeabilityKind::Constant;
  c.permeability.value = 1e-12;
  c.solver.kind = "cg_sa";
  c.solver.rtol = 1e-10;
  c.boundary_pressure = {{"left", 3.0e5}, {"right", 1.0e5}};
  flow::DarcyModel model(flow::make_rectangle_mesh(2.0, 1.0, 400, 8), c);
  model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
  // Act
  const auto st = model.solve();
  double err = 0.0;
  for (std::size_t i = 0; i < model.mesh().n_nodes(); ++i) {
    const double x = model.mesh().xy[2 * i];
    err = std::max(err, std::abs(model.pressure()[i] - (3.0e5 - 1.0e5 * x)));
  }
  std::printf("stretched cells: %d iterations, max error %.2e of 3e5 Pa\n", st.solve.iterations,
              err / 3.0e5);
  // Assert: CG at 1e-10 of ||b|| gives about 1e-10 of the pressure scale; the strong links
  // run along the short side, so the aggregates follow them and the count stays bounded.
  EXPECT_EQ(st.solve.method, "cg_sa");
  EXPECT_LT(err / 3.0e5, 1e-8);
  EXPECT_LE(st.solve.iterations, 30);
  // And with pressure held on the well only and a source elsewhere (no-flux outside).
  const coupler::CouplingMesh m = graded(1.0);
  flow::DarcySystem well_only(m, {"well"}, 1.0);
  well_only.set_boundary_pressure("well", kPw);
  well_only.set_load(std::vector<double>(m.n_nodes(), 1e-9));
  well_only.assemble_system(std::vector<double>(m.n_triangles(), 1e-12 / kMu));
  const Comparison w = sa_against_direct(well_only);
  EXPECT_LE(w.iterations, 22);   // as on the two-tag meshes
  EXPECT_LT(w.difference, 1e-7); // as in the mesh test
}

TEST(FlowSa, AKeptHierarchyConvergesToTheNewAnswerAndRunsRepeatBitwise) {
  // Arrange: set up for the wave, then k doubles in the right half without a rebuild.
  const coupler::CouplingMesh m = graded(2.0);
  flow::DarcySystem system = perforation_system(m);
  std::vector<double> mobility = flow_test::wave_mobility(m, kMu);
  system.assemble_system(mobility);
  auto sa = solver("cg_sa", system.n_free());
  sa->update(system.matrix(), true);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(system.n_free()));
  const int first = sa->solve(system.rhs(), x).iterations;
  for (std::size_t e = 0; e < mobility.size(); ++e) {
    if (m.xy[2 * m.triangles[3 * e]] > 0.0) {
      mobility[e] *= 2.0;
    }
  }
  system.assemble_system(mobility);
  // Act
  sa->update(system.matrix(), false);
  const flow::SolveStats kept = sa->solve(system.rhs(), x);
  auto direct = solver("direct", system.n_free());
  direct->update(system.matrix(), true);
  Eigen::VectorXd y;
  direct->solve(system.rhs(), y);
  // Assert: the coarse levels keep the old k, the fine level smooths with the new A: CG still
  // reaches the new answer, within a few iterations of a fresh hierarchy's count.
  EXPECT_TRUE(kept.setup_reused);
  EXPECT_LT((x - y).lpNorm<Eigen::Infinity>() / y.lpNorm<Eigen::Infinity>(), 1e-7);
  EXPECT_LE(kept.iterations, first + 5);
  // Two solvers built the same way give the same bits (the aggregation and the spectral
  // estimate depend on nothing but A).
  auto s1 = solver("cg_sa", system.n_free());
  auto s2 = solver("cg_sa", system.n_free());
  s1->update(system.matrix(), true);
  s2->update(system.matrix(), true);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(x.size()), b = a;
  s1->solve(system.rhs(), a);
  s2->solve(system.rhs(), b);
  EXPECT_EQ((a - b).lpNorm<Eigen::Infinity>(), 0.0);
}

TEST(FlowSa, SmallSystemsAreFactorisedAndTheToleranceIsChecked) {
  // Arrange: a mesh below the coarsest-level size: one level, solved by its factor.
  flow::FlowConfig c = flow::schema_defaults();
  c.viscosity = kMu;
  c.permeability.kind = flow::PermeabilityKind::Constant;
  c.permeability.value = 1e-12;
  c.solver.kind = "cg_sa";
  c.boundary_pressure = {{"left", 3.0e5}, {"right", 1.0e5}};
  flow::DarcyModel small(flow::make_rectangle_mesh(2.0, 1.0, 8, 4), c);
  small.set_porosity(std::vector<double>(small.mesh().n_triangles(), 0.3));
  // Act / Assert: no CG iterations, the residual of a Cholesky solve.
  const auto st = small.solve();
  EXPECT_EQ(st.solve.iterations, 0);
  EXPECT_LT(st.solve.residual, 1e-12);
  // One iteration cannot reach 1e-10 on a mesh that has levels: refused, not returned.
  c.solver.rtol = 1e-10;
  c.solver.max_iterations = 1;
  c.boundary_pressure = {{"outer", kPe}, {"well", kPw}};
  flow::DarcyModel model(graded(1.0), c);
  model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
  EXPECT_THROW(model.solve(), flow::SolverError);
}

TEST(FlowSa, AutoPicksItForAMeshWithoutLevels) {
  flow::SolverOptions o = flow::schema_defaults().solver;
  o.kind = "auto";
  o.auto_threshold = 10;
  EXPECT_EQ(flow::resolve_solver_kind(o, 100, false), "cg_sa");
  EXPECT_EQ(flow::resolve_solver_kind(o, 100, true), "cg_gmg");
  EXPECT_EQ(flow::resolve_solver_kind(o, 5, false), "direct");
  // And a model on a mesh without levels solves with it (not with coarsened cg_gmg levels,
  // which only an explicit solver.type = "cg_gmg" builds).
  flow::FlowConfig c = flow::schema_defaults();
  c.viscosity = kMu;
  c.permeability.kind = flow::PermeabilityKind::Constant;
  c.permeability.value = 1e-12;
  c.solver.auto_threshold = 10;
  c.boundary_pressure = {{"outer", kPe}, {"well", kPw}};
  for (const std::string kind : {"auto", "cg_gmg"}) {
    c.solver.kind = kind;
    flow::DarcyModel model(graded(1.0), c);
    model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
    EXPECT_EQ(model.solve().solve.method, kind == "auto" ? "cg_sa" : "cg_gmg");
  }
}

} // namespace
