#pragma once
/// The steady Darcy model as one object: porosity in, pressure and boundary fluxes out. Its
/// phases, in the order solve() runs them (deal.II step-20 style):
///   set_porosity  -> permeability per triangle (law, floor, cap)
///   assemble_system -> refresh matrix values and rhs (pattern built once)
///   solve_linear  -> the configured solver, warm-started from the previous pressure
///   compute_fluxes  -> reactions per boundary tag, mass balance

#include "coupler/coupling_mesh.hpp"
#include "flow/darcy_system.hpp"
#include "flow/flow_config.hpp"
#include "flow/linear_solver.hpp"
#include "flow/mesh_hierarchy.hpp"
#include "flow/permeability_law.hpp"

#include <memory>
#include <span>
#include <vector>

namespace flow {

/// What one DarcyModel::solve() did: the permeability law's report, the linear solve, the
/// times and the flux balance. (One solve; an exchange window may reuse the last one.)
struct DarcySolveReport {
  PermeabilityReport permeability;
  SolveStats solve;
  double refresh_seconds = 0.0;  ///< permeability + value refresh of A and b
  double total_seconds = 0.0;    ///< refresh + setup + solve + fluxes
  double mass_balance = 0.0;     ///< |sum of fluxes - sources| / inflow
  double max_log_k_change = 0.0; ///< max |ln k/k_setup| against the AMG setup's k
  int tightened = 0;             ///< times the residual target was tightened for the mass balance
};

class DarcyModel {
public:
  DarcyModel(coupler::CouplingMesh mesh, const FlowConfig& config);
  /// Solves on hierarchy.finest(); the coarser levels feed the cg_gmg preconditioner (and
  /// "auto" above its threshold).
  DarcyModel(MeshHierarchy hierarchy, const FlowConfig& config);

  const coupler::CouplingMesh& mesh() const { return mesh_; }
  const DarcySystem& system() const { return system_; }

  /// Computes k per triangle; throws PorosityError naming a bad triangle (the state is kept).
  void set_porosity(std::span<const double> porosity);
  /// assemble_system -> solve_linear -> compute_fluxes. Needs set_porosity() first.
  DarcySolveReport solve();
  /// Continues from a checkpoint: the porosity of the last solve, its pressure and fluxes (the
  /// next solve warm-starts from that pressure and sets its solver up afresh).
  void restore(std::span<const double> porosity, std::vector<double> pressure,
               std::vector<double> fluxes);

  const std::vector<double>& porosity() const { return porosity_; }
  const std::vector<double>& permeability() const { return k_; }    ///< m^2 per triangle
  const std::vector<double>& pressure() const { return pressure_; } ///< Pa per node
  const std::vector<double>& fluxes() const { return fluxes_; }     ///< m^3/s per tag, out > 0
  std::vector<double> darcy_velocity() const;                       ///< m/s, 2 per triangle
  double viscosity() const { return viscosity_; }

private:
  // The phases of solve(), in order (the header's list).
  double assemble_system(); ///< values of A and b; returns max |ln k/k_setup| (0 before setup)
  void solve_linear(DarcySolveReport& st);   ///< set up (or reuse) the solver, solve, expand
  void compute_fluxes(DarcySolveReport& st); ///< reactions; tighten the solve until they balance
  double flux_balance();                     ///< fluxes_ from pressure_; |sum| / the larger side

  coupler::CouplingMesh mesh_;
  DarcySystem system_;
  PermeabilityLaw law_;
  SolverOptions solver_options_;
  std::unique_ptr<LinearSolver> solver_;
  double viscosity_;

  std::vector<double> porosity_, k_, mobility_, pressure_, fluxes_;
  std::vector<double> inv_k_setup_; // 1/(m^2), 1 / k of the last solver set-up
  // set_porosity evaluates k here and swaps it with k_: no allocation (and page faults) per
  // exchange, and k_ is untouched if the law throws.
  std::vector<double> k_next_;
  PermeabilityReport last_report_;
  Eigen::VectorXd x_;
  bool have_setup_ = false;
};

} // namespace flow
