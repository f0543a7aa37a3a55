// Nested meshes and the geometric multigrid solver (cg_gmg): refined meshes pass the mesh
// checks and survive a .msh round trip node for node, Thiem's L2 rate 2 holds on them, cg_gmg
// gives the direct answer, its iteration count stays bounded and nearly independent of the
// number of levels (a wrong prolongation or coarse operator would show here first), it copes
// with k jumping by 1e3 across element edges, and it works with Dirichlet data on one tag only
// and on mixed tags.

#include "flow/darcy_model.hpp"
#include "flow/darcy_system.hpp"
#include "flow/flow_config.hpp"
#include "flow/linear_solver.hpp"
#include "flow/mesh_builder.hpp"
#include "flow/mesh_hierarchy.hpp"
#include "flow_test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

namespace {

constexpr double kRw = 0.01, kRe = 0.1;    // m
constexpr double kPw = 0.0, kPe = 1.0e6;   // Pa
constexpr double kK = 1.0e-12, kMu = 1e-3; // m^2, Pa s

const std::vector<flow::BoundaryCircle> kCircles = {{"well", 0.0, 0.0, kRw},
                                                    {"outer", 0.0, 0.0, kRe}};

/// A coarse graded perforation mesh (a few hundred nodes) and its refinements.
flow::MeshHierarchy perforation(int refinements) {
  flow::PerforationSpec s = flow::schema_defaults().mesh.perforation;
  s.size_well = 0.004;
  s.size_outer = 0.03;
  return flow::make_hierarchy(flow::generate_perforation_mesh(s), refinements, kCircles);
}

flow::FlowConfig config(const std::string& solver) {
  flow::FlowConfig c = flow::schema_defaults();
  c.viscosity = kMu;
  c.boundary_pressure = {{"outer", kPe}, {"well", kPw}};
  c.permeability.kind = flow::PermeabilityKind::Constant;
  c.permeability.value = kK;
  c.solver.kind = solver;
  c.solver.rtol = 1e-10;
  return c;
}

double thiem(double x, double y, std::size_t) {
  return kPw + (kPe - kPw) * std::log(std::hypot(x, y) / kRw) / std::log(kRe / kRw);
}

/// Solves A x = b on `system` (values already assembled) with cg_gmg from x = 0, and with the
/// direct solver; returns the iterations and the largest difference relative to max |x|.
struct Comparison {
  int iterations;
  double difference;
};
Comparison gmg_against_direct(const flow::MeshHierarchy& h, const flow::DarcySystem& system,
                              double rtol) {
  flow::SolverOptions o = flow::schema_defaults().solver;
  o.kind = "cg_gmg";
  o.rtol = rtol;
  auto gmg = flow::make_linear_solver(o, system.n_free(), flow::make_prolongations(h, system));
  gmg->update(system.matrix(), true);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(system.n_free()));
  const flow::SolveStats st = gmg->solve(system.rhs(), x);
  o.kind = "direct";
  auto direct = flow::make_linear_solver(o, system.n_free());
  direct->update(system.matrix(), true);
  Eigen::VectorXd y;
  direct->solve(system.rhs(), y);
  return {st.iterations, (x - y).lpNorm<Eigen::Infinity>() / y.lpNorm<Eigen::Infinity>()};
}

TEST(FlowGmg, RefinedMeshPassesChecksAndSurvivesMshRoundTrip) {
  // Arrange
  const flow::MeshHierarchy h = perforation(2);
  const auto& fine = h.finest();
  // Act
  flow::check_mesh(fine, {{"outer", "well"}, {"outer", "well"}, 0, "refined"});
  const auto file = std::filesystem::temp_directory_path() / "sandcosim_flow_gmg_test.msh";
  flow::write_msh(fine, file);
  const coupler::CouplingMesh back = flow::read_msh(file);
  std::filesystem::remove(file);
  // Assert: 4^L triangles, every fine node a copy or an edge midpoint, well nodes on the circle.
  EXPECT_EQ(fine.n_triangles(), 16 * h.levels[0].n_triangles());
  EXPECT_EQ(back.xy, fine.xy); // bitwise: binary MSH keeps every coordinate
  EXPECT_EQ(back.triangles, fine.triangles);
  EXPECT_EQ(back.boundary_edges, fine.boundary_edges);
  EXPECT_EQ(back.edge_tags, fine.edge_tags);
  EXPECT_EQ(back.tag_names, fine.tag_names);
  const int well = flow::find_tag(fine, "well");
  for (std::size_t k = 0; k < fine.edge_tags.size(); ++k) {
    if (fine.edge_tags[k] == well) {
      const std::int32_t v = fine.boundary_edges[2 * k];
      // Projected midpoints: on the circle to round-off.
      EXPECT_NEAR(std::hypot(fine.xy[2 * v], fine.xy[2 * v + 1]), kRw, 1e-15);
    }
  }
}

TEST(FlowGmg, ThiemL2RateTwoOnRefinedMeshes) {
  // Arrange / Act: one gmsh mesh refined 1, 2, 3 times (each halves h).
  std::vector<double> errors;
  for (int l = 1; l <= 3; ++l) {
    flow::DarcyModel model(perforation(l), config("cg_gmg"));
    model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
    model.solve();
    errors.push_back(flow_test::l2_error(model.mesh(), model.pressure(), thiem));
  }
  // Assert: rate 2 per halving; 1.8 leaves room for the pre-asymptotic first step (the
  // coarsest polygon's chords are far from the circle).
  for (std::size_t k = 1; k < errors.size(); ++k) {
    const double rate = std::log2(errors[k - 1] / errors[k]);
    std::printf("L2 error %.4e -> %.4e, rate %.3f\n", errors[k - 1], errors[k], rate);
    EXPECT_GT(rate, 1.8);
  }
}

TEST(FlowGmg, SameAnswerAsDirectAndLevelIndependentIterations) {
  // Arrange: a porosity wave, so k spans about two decades (Kozeny-Carman).
  std::vector<int> iterations;
  for (int l = 2; l <= 4; ++l) {
    const flow::MeshHierarchy h = perforation(l);
    flow::DarcySystem system(h.finest(), {"outer", "well"}, 1.0);
    system.set_boundary_pressure("outer", kPe);
    system.set_boundary_pressure("well", kPw);
    const std::vector<double> mobility = flow_test::wave_mobility(h.finest(), kMu);
    system.assemble_system(mobility);
    // Act: from x = 0 (cold) to 1e-10.
    const Comparison c = gmg_against_direct(h, system, 1e-10);
    std::printf("L = %d: %zu unknowns, %d iterations, max diff %.2e\n", l, system.n_free(),
                c.iterations, c.difference);
    // Assert: a residual of 1e-10 ||b|| leaves differences of about cond * 1e-10; 1e-7 of
    // max |p| is well above that on these meshes and far below any wrong answer.
    EXPECT_LT(c.difference, 1e-7);
    iterations.push_back(c.iterations);
  }
  // A correct V-cycle contracts by ~0.1-0.2 per iteration whatever the depth: 12 from cold to
  // 1e-10 fails for a wrong prolongation or coarse operator (tens to hundreds of iterations).
  for (int its : iterations) {
    EXPECT_LE(its, 12);
  }
  EXPECT_LE(*std::max_element(iterations.begin(), iterations.end()) -
                *std::min_element(iterations.begin(), iterations.end()),
            3);
}

TEST(FlowGmg, ReachingTheToleranceIsChecked) {
  // Arrange: one iteration cannot reach 1e-10 from the mean boundary pressure.
  flow::FlowConfig c = config("cg_gmg");
  c.solver.max_iterations = 1;
  flow::DarcyModel model(perforation(2), c);
  model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
  // Act / Assert
  EXPECT_THROW(model.solve(), flow::SolverError);
}

// A mesh without nested levels (a user's .msh, refinements = 0) gets coarsened ones: each a
// maximal independent set of the finer level's nodes, the others interpolated linearly.
TEST(FlowGmg, CoarsenedLevelsOnAMeshWithoutRefinements) {
  std::vector<int> iterations;
  for (const double scale : {1.0, 2.0, 4.0}) {
    // Arrange: a graded gmsh mesh as it comes (no refinements), the porosity wave.
    flow::PerforationSpec spec = flow::schema_defaults().mesh.perforation;
    spec.size_well = 0.001 / scale;
    spec.size_outer = 0.01 / scale;
    const coupler::CouplingMesh m = flow::generate_perforation_mesh(spec);
    flow::DarcySystem system(m, {"outer", "well"}, 1.0);
    system.set_boundary_pressure("outer", kPe);
    system.set_boundary_pressure("well", kPw);
    system.assemble_system(flow_test::wave_mobility(m, kMu));
    // Act
    const std::vector<flow::Prolongation> p = flow::make_coarsened_prolongations(m, system);
    // Assert: each level a quarter to a half of the next finer one (an independent set of a
    // triangle mesh), down to at most 600 unknowns.
    ASSERT_GE(p.size(), 1u);
    EXPECT_LE(p.front().n_coarse, 600u);
    for (const flow::Prolongation& t : p) {
      EXPECT_EQ(t.width, 3);
      EXPECT_LT(t.n_coarse, t.n_fine() / 2);
      EXPECT_GT(t.n_coarse, t.n_fine() / 6);
    }
    // The finest transfer reproduces a linear field wherever a node and its parents are free
    // (P1 interpolation; float weights: 1e-6 of the field's range), for nearly every node.
    const flow::Prolongation& fine = p.back();
    std::vector<double> xc(fine.n_coarse), yc(fine.n_coarse);
    std::vector<double> xf(fine.n_fine()), yf(fine.n_fine());
    for (std::size_t i = 0; i < m.n_nodes(); ++i) {
      if (system.free_index(i) >= 0) {
        xf[static_cast<std::size_t>(system.free_index(i))] = m.xy[2 * i];
        yf[static_cast<std::size_t>(system.free_index(i))] = m.xy[2 * i + 1];
      }
    }
    // Coarse dofs are fine dofs' copies: a row with one parent of weight 1 names its copy.
    std::vector<char> known(fine.n_coarse, 0);
    for (std::size_t r = 0; r < fine.n_fine(); ++r) {
      if (fine.from[3 * r + 1] < 0 && fine.weight[3 * r] == 1.0 && fine.from[3 * r] >= 0) {
        const auto c = static_cast<std::size_t>(fine.from[3 * r]);
        xc[c] = xf[r];
        yc[c] = yf[r];
        known[c] = 1;
      }
    }
    std::size_t exact = 0, complete = 0;
    for (std::size_t r = 0; r < fine.n_fine(); ++r) {
      double sum_w = 0.0, fx = 0.0;
      bool all = true;
      for (int k = 0; k < 3; ++k) {
        const std::int32_t c = fine.from[3 * r + k];
        if (c >= 0) {
          all = all && known[static_cast<std::size_t>(c)];
          sum_w += fine.weight[3 * r + k];
          fx += fine.weight[3 * r + k] * (1.0 + 20.0 * xc[c] + 30.0 * yc[c]);
        }
      }
      if (!all || std::abs(sum_w - 1.0) > 1e-6) {
        continue; // a parent held by the well or outer pressure (the weight is dropped)
      }
      ++complete;
      exact += std::abs(fx - (1.0 + 20.0 * xf[r] + 30.0 * yf[r])) < 1e-6 * 6.0 ? 1 : 0;
    }
    EXPECT_GT(static_cast<double>(exact), 0.97 * static_cast<double>(complete))
        << exact << " of " << complete;
    // The solve: the direct answer, in a bounded number of iterations.
    flow::SolverOptions o = flow::schema_defaults().solver;
    o.kind = "cg_gmg";
    o.rtol = 1e-10;
    auto gmg = flow::make_linear_solver(o, system.n_free(), p);
    gmg->update(system.matrix(), true);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(system.n_free()));
    const int its = gmg->solve(system.rhs(), x).iterations;
    o.kind = "direct";
    auto direct = flow::make_linear_solver(o, system.n_free());
    direct->update(system.matrix(), true);
    Eigen::VectorXd y;
    direct->solve(system.rhs(), y);
    const double diff = (x - y).lpNorm<Eigen::Infinity>() / y.lpNorm<Eigen::Infinity>();
    std::printf("coarsened, scale %.0f: %zu unknowns, %zu levels, %d iterations, diff %.2e, "
                "%zu of %zu rows linear-exact\n",
                scale, system.n_free(), p.size() + 1, its, diff, exact, complete);
    EXPECT_LT(diff, 1e-7); // as in the nested-level test
    iterations.push_back(its);
  }
  // Linear interpolation from coarsened levels contracts like the nested levels' (measured
  // 9, 10, 10 to 1e-10 here, the nested levels 9): 16 fails for a wrong interpolation (tens to
  // hundreds).
  for (int its : iterations) {
    EXPECT_LE(its, 16);
  }
  EXPECT_LE(*std::max_element(iterations.begin(), iterations.end()) -
                *std::min_element(iterations.begin(), iterations.end()),
            4);
  // auto: cg_gmg with nested levels, else cg_sa (robust to k jumps without geometry).
  flow::SolverOptions o = flow::schema_defaults().solver;
  o.kind = "auto";
  o.auto_threshold = 10;
  EXPECT_EQ(flow::resolve_solver_kind(o, 100, true), "cg_gmg");
  EXPECT_EQ(flow::resolve_solver_kind(o, 100, false), "cg_sa");
}

TEST(FlowGmg, PermeabilityJumpsOfAThousandAcrossElementEdges) {
  // Arrange: each triangle of the mesh once refined gets k = 1 or 1e3 at random, so the jumps
  // sit on element edges of every finer level (and inside the coarser ones' triangles).
  const flow::MeshHierarchy h = perforation(3);
  const auto& fine = h.finest();
  flow::DarcySystem system(fine, {"outer", "well"}, 1.0);
  system.set_boundary_pressure("outer", kPe);
  system.set_boundary_pressure("well", kPw);
  std::mt19937 rng(7);
  std::vector<double> k_parent(h.levels[1].n_triangles());
  for (double& k : k_parent) {
    k = (rng() & 1u) ? 1e-12 : 1e-9;
  }
  // Children of level-1 triangle e are triangles 4e..4e+3 of level 2, and so on.
  std::vector<double> mobility(fine.n_triangles());
  for (std::size_t e = 0; e < mobility.size(); ++e) {
    mobility[e] = k_parent[e / 16] / kMu;
  }
  system.assemble_system(mobility);
  // Act
  const Comparison c = gmg_against_direct(h, system, 1e-10);
  flow::SolverOptions o = flow::schema_defaults().solver;
  o.kind = "cg_jacobi";
  o.rtol = 1e-10;
  auto jacobi = flow::make_linear_solver(o, system.n_free());
  jacobi->update(system.matrix(), true);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(system.n_free()));
  const int jacobi_its = jacobi->solve(system.rhs(), x).iterations;
  std::printf("k jumps 1e3: cg_gmg %d iterations (cg_jacobi %d), max diff %.2e\n", c.iterations,
              jacobi_its, c.difference);
  // Assert: Galerkin coarse operators see the jumps: about 3x the smooth-k count (28 measured),
  // bounded at 40, and at least 10x fewer than diagonal scaling needs (~600 here).
  EXPECT_LE(c.iterations, 40);
  EXPECT_LT(10 * c.iterations, jacobi_its);
  EXPECT_LT(c.difference, 1e-6); // contrast 1e3 raises the condition number by about that
}

TEST(FlowGmg, DirichletOnOneTagAndMixedTags) {
  // Arrange (a): pressure held on the well only, a uniform source elsewhere (no-flux outside).
  {
    const flow::MeshHierarchy h = perforation(2);
    flow::DarcySystem system(h.finest(), {"well"}, 1.0);
    system.set_boundary_pressure("well", kPw);
    system.set_load(std::vector<double>(h.finest().n_nodes(), 1e-9));
    system.assemble_system(std::vector<double>(h.finest().n_triangles(), kK / kMu));
    // Act / Assert
    const Comparison c = gmg_against_direct(h, system, 1e-10);
    EXPECT_LE(c.iterations, 15);   // bounded like the two-tag case
    EXPECT_LT(c.difference, 1e-7); // as in the level test
  }
  // Arrange (b): a rectangle refined 3 times, pressures on left and right, top and bottom
  // sealed: the answer is linear in x, which P1 reproduces exactly.
  {
    const flow::MeshHierarchy h =
        flow::make_hierarchy(flow::make_rectangle_mesh(2.0, 1.0, 6, 3), 3, {});
    flow::FlowConfig c = config("cg_gmg");
    c.boundary_pressure = {{"left", 3.0e5}, {"right", 1.0e5}};
    flow::DarcyModel model(h, c);
    model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
    const auto st = model.solve();
    double err = 0.0;
    for (std::size_t i = 0; i < model.mesh().n_nodes(); ++i) {
      const double x = model.mesh().xy[2 * i];
      err = std::max(err, std::abs(model.pressure()[i] - (3.0e5 - 1.0e5 * x)));
    }
    // Assert: CG at 1e-10 of ||b||, about 1e-10 of the pressure scale.
    EXPECT_LT(err / 3.0e5, 1e-8);
    EXPECT_LE(st.solve.iterations, 12);
    EXPECT_EQ(st.solve.method, "cg_gmg");
  }
}

TEST(FlowGmg, CaseKeyBuildsTheHierarchyAndAutoPicksCgGmg) {
  // Arrange: log-graded rings with 4 and 64 (so 2^2 x 16) cells, refined twice.
  const std::string text = "schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = "
                           "1\n[flow.mesh]\nkind = \"rings\"\nn_rings = 16\nn_sectors = 64\n"
                           "refinements = 2\n[flow.solver]\nauto_threshold = 100\n"
                           "[flow.boundary.well]\npressure = 0.0\n"
                           "[flow.boundary.outer]\npressure = 1.0e6\n";
  const flow::FlowConfig c = flow::parse_flow_config(text, "gmg.toml", ".");
  // Act
  flow::MeshHierarchy h = flow::build_mesh_hierarchy(c, {});
  ASSERT_EQ(h.levels.size(), 3u);
  EXPECT_EQ(h.levels[0].n_triangles(), 2u * 4 * 16); // 4 rings x 16 sectors, 2 per quad
  flow::DarcyModel model(std::move(h), c);
  model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
  const auto st = model.solve();
  // Assert: auto resolves to cg_gmg above its threshold when levels exist.
  EXPECT_EQ(st.solve.method, "cg_gmg");
  EXPECT_EQ(model.mesh().n_triangles(), 2u * 16 * 64);
  // And a file mesh cannot be refined: the error names the file, the key and the value.
  try {
    flow::parse_flow_config("schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = "
                            "1\n[flow.mesh]\nkind = \"file\"\nfile = \"m.msh\"\nrefinements = 1\n"
                            "[flow.boundary.well]\npressure = 0\n",
                            "bad.toml", ".");
    ADD_FAILURE() << "refinements with kind = file accepted";
  } catch (const flow::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.toml"), std::string::npos) << what;
    EXPECT_NE(what.find("flow.mesh.refinements"), std::string::npos) << what;
  }
}

} // namespace

TEST(FlowGmg, RefreshSingleCopyMatchesTheSolversOwnBitwise) {
  // Arrange: random k per triangle (the refresh's rounding must not depend on k being smooth).
  const flow::MeshHierarchy h = perforation(2);
  flow::DarcySystem system(h.finest(), {"outer", "well"}, 1.0);
  system.set_boundary_pressure("outer", kPe);
  system.set_boundary_pressure("well", kPw);
  system.keep_single_copy(true);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> k(1e-13, 1e-11);
  std::vector<double> mobility(h.finest().n_triangles());
  for (double& m : mobility) {
    m = k(rng) / kMu;
  }
  system.assemble_system(mobility);
  // Every rounded value is float(A) and every inverse diagonal 1 / float(a_ii).
  const flow::SingleCopy copy = system.single_copy();
  const flow::SparseMatrix& a = system.matrix();
  ASSERT_EQ(copy.values->size(), static_cast<std::size_t>(a.nonZeros()));
  for (Eigen::Index s = 0; s < a.nonZeros(); ++s) {
    ASSERT_EQ((*copy.values)[s], static_cast<float>(a.valuePtr()[s])) << "entry " << s;
  }
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    ASSERT_EQ((*copy.inverse_diagonal)[r],
              1.0 / static_cast<double>(static_cast<float>(a.coeff(r, r))))
        << "row " << r;
  }
  // Act: the same solve with the copy handed over and with the solver making its own.
  flow::SolverOptions o = flow::schema_defaults().solver;
  o.kind = "cg_gmg";
  o.rtol = 1e-10;
  auto given = flow::make_linear_solver(o, system.n_free(), flow::make_prolongations(h, system));
  auto own = flow::make_linear_solver(o, system.n_free(), flow::make_prolongations(h, system));
  ASSERT_TRUE(given->wants_single_copy());
  given->update(a, true, copy);
  own->update(a, true);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(a.rows()), y = x;
  const flow::SolveStats sx = given->solve(system.rhs(), x);
  const flow::SolveStats sy = own->solve(system.rhs(), y);
  // Assert: bitwise the same iterates (same operations on the same numbers), and A exactly
  // symmetric, as the fused forward sweep needs.
  EXPECT_EQ(sx.iterations, sy.iterations);
  EXPECT_EQ((x - y).lpNorm<Eigen::Infinity>(), 0.0);
  const flow::SparseMatrix at = a.transpose();
  EXPECT_EQ((a - at).norm(), 0.0);
  // A copy that does not fit A is refused, not read out of bounds.
  const std::vector<float> short_values(3, 1.0f);
  EXPECT_THROW(given->update(a, false, flow::SingleCopy{&short_values, copy.inverse_diagonal}),
               std::invalid_argument);
}
