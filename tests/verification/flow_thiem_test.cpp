// Thiem radial flow to a well, p(r) = p_w + (p_e - p_w) ln(r/r_w) / ln(r_e/r_w),
// Q = 2 pi k t (p_e - p_w) / (mu ln(r_e/r_w)), on the structured log-graded annulus (nodal
// values at round-off) and on graded gmsh perforation meshes (L2 and flux rates 2).

#include "flow/darcy_model.hpp"
#include "flow/flow_config.hpp"
#include "flow/mesh_builder.hpp"
#include "flow_test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace {

constexpr double kRw = 0.01, kRe = 0.1;                // m
constexpr double kPw = 0.0, kPe = 1.0e6;               // Pa
constexpr double kK = 2.0e-12, kMu = 1.0e-3, kT = 0.5; // m^2, Pa s, m

flow::FlowConfig thiem_config(const std::string& solver) {
  flow::FlowConfig c = flow::schema_defaults();
  c.thickness = kT;
  c.viscosity = kMu;
  c.boundary_pressure = {{"outer", kPe}, {"well", kPw}};
  c.permeability.kind = flow::PermeabilityKind::Constant;
  c.permeability.value = kK;
  c.solver.kind = solver;
  c.solver.rtol = 1e-12;
  return c;
}

double thiem(double x, double y) {
  return kPw + (kPe - kPw) * std::log(std::hypot(x, y) / kRw) / std::log(kRe / kRw);
}
double thiem_q() {
  return 2.0 * std::numbers::pi * kK * kT * (kPe - kPw) / (kMu * std::log(kRe / kRw));
}

struct ThiemRun {
  double n_nodes, l2, flux_error, balance;
};

ThiemRun solve(coupler::CouplingMesh mesh, const std::string& solver) {
  flow::DarcyModel model(std::move(mesh), thiem_config(solver));
  model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
  const auto st = model.solve();
  const double well = model.fluxes()[flow::find_tag(model.mesh(), "well")];
  return {static_cast<double>(model.mesh().n_nodes()),
          flow_test::l2_error(model.mesh(), model.pressure(), thiem),
          std::abs(well - thiem_q()) / thiem_q(), st.mass_balance};
}

TEST(FlowThiem, LogGradedRingsReproduceNodalValuesToRoundOff) {
  // Arrange: each ring layer is a scaled copy of the one inside it, so P1 conductances between
  // rings are equal and the discrete pressure is linear in ln r: exact at the nodes.
  flow::DarcyModel model(flow::make_ring_mesh(kRw, kRe, 24, 64), thiem_config("direct"));
  model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
  // Act
  model.solve();
  // Assert
  double worst = 0.0;
  const auto& xy = model.mesh().xy;
  for (std::size_t i = 0; i < model.mesh().n_nodes(); ++i) {
    worst = std::max(worst, std::abs(model.pressure()[i] - thiem(xy[2 * i], xy[2 * i + 1])));
  }
  // Round-off of a Cholesky solve with ~1500 unknowns and a 1e6 Pa scale: 1e-11 relative
  // leaves three digits of room while any discretisation error would be >= 1e-4.
  EXPECT_LT(worst / (kPe - kPw), 1e-11);
}

TEST(FlowThiem, GmshMeshesConvergeAtRateTwoInL2AndFlux) {
  std::vector<ThiemRun> runs;
  for (double f : {1.0, 0.5, 0.25, 0.125}) {
    flow::PerforationSpec s = flow::schema_defaults().mesh.perforation;
    s.outer_radius = kRe;
    s.well_radius = kRw;
    s.size_well = 0.002 * f;
    s.size_outer = 0.02 * f;
    runs.push_back(solve(flow::generate_perforation_mesh(s), "direct"));
    std::printf("n_nodes %8.0f  L2 %.4e Pa m  flux error %.4e  balance %.2e\n", runs.back().n_nodes,
                runs.back().l2, runs.back().flux_error, runs.back().balance);
  }
  for (std::size_t i = 1; i < runs.size(); ++i) {
    const double r_l2 =
        flow_test::rate(runs[i - 1].l2, runs[i].l2, runs[i - 1].n_nodes, runs[i].n_nodes);
    const double r_q = flow_test::rate(runs[i - 1].flux_error, runs[i].flux_error,
                                       runs[i - 1].n_nodes, runs[i].n_nodes);
    std::printf("refinement %zu: L2 rate %.3f, flux rate %.3f\n", i, r_l2, r_q);
    // Unstructured meshes do not halve h exactly; +-0.25 around 2 absorbs that while still
    // failing a first-order method (or a geometric error that stalls).
    EXPECT_NEAR(r_l2, 2.0, 0.25) << "refinement " << i;
    EXPECT_NEAR(r_q, 2.0, 0.25) << "refinement " << i;
  }
  for (const ThiemRun& r : runs) {
    // Direct solve: the reactions balance to round-off.
    EXPECT_LT(r.balance, 1e-10);
  }
}

} // namespace
