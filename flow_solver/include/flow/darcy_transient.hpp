#pragma once
/// Transient Darcy flow, S dp/dt - div( k/mu grad p ) = 0, on the same P1 mesh, maps,
/// boundaries and linear solvers as the steady model (flow::DarcyModel).
///
/// Time discretisation: backward Euler, one step per exchange window of length
/// dt = coupling.exchange_every * dem.time.dt (or flow.transient.window). Each step solves
///   ( S M / dt + K ) p^{n+1} = S M / dt p^n          on the free nodes,
/// with the Dirichlet values eliminated exactly as in DarcySystem. M is the LUMPED P1 mass matrix
/// (row sums, A_e/3 per vertex): it keeps the system an M-matrix, so a sudden drawdown gives no
/// under/overshoot (a consistent mass matrix oscillates near the jump for dt < h^2 S mu/k), it
/// adds to A's diagonal only (same pattern, same solvers) and it keeps the fluid_mass check exact:
/// the boundary reactions of K sum to minus the free nodes' storage change to solver accuracy.

#include "coupler/coupling_mesh.hpp"
#include "flow/darcy_model.hpp"
#include "flow/darcy_system.hpp"
#include "flow/flow_config.hpp"
#include "flow/linear_solver.hpp"
#include "flow/permeability_law.hpp"

#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace flow {

/// The [flow.transient] keys (coupler/case/schema/flow.toml documents them).
struct TransientConfig {
  double storage = 1e-9;          ///< 1/Pa, storage coefficient S = phi c_f + c_pore
  std::string initial = "steady"; ///< uniform | steady (the steady solution of the first k)
  double initial_pressure = 0.0;  ///< Pa, initial = uniform
  double window = 0.0;            ///< s, backward Euler step; 0 = not known (standalone)
  int steps = 1;                  ///< standalone: steps of length `window`
};

/// Reads flow.transient.* and the window length: flow.transient.window if given, else
/// coupling.exchange_every * dem.time.dt. Throws ConfigError "FILE: key 'K' = V: why".
TransientConfig read_transient_config(const std::filesystem::path& case_file);
/// As above, from text (tests).
TransientConfig parse_transient_config(const std::string& text, const std::string& name);

struct TransientStats {
  DarcySolveReport solve;      ///< refresh / solve / flux figures as for the steady model
  double dt = 0.0;             ///< s, the step just taken
  double storage_change = 0.0; ///< m^3/s, d/dt of stored fluid volume t*S*sum m_i p_i
  double balance = 0.0;        ///< |sum of fluxes + storage_change| / inflow
};

class DarcyTransientModel {
public:
  DarcyTransientModel(coupler::CouplingMesh mesh, const FlowConfig& config,
                      const TransientConfig& transient);

  const coupler::CouplingMesh& mesh() const { return mesh_; }
  const DarcySystem& system() const { return system_; }

  /// k per triangle; throws PorosityError naming a bad triangle (the state is kept).
  void set_porosity(std::span<const double> porosity);
  /// One backward Euler step of length dt (s). The first call sets the initial pressure
  /// (uniform, or the steady solution for the current k) before stepping.
  TransientStats step(double dt);
  /// The initial pressure now (so tests can start from a given field); counts as initialised.
  void set_pressure(std::span<const double> nodal_pressure);

  double time() const { return time_; } ///< s, sum of the steps taken
  const std::vector<double>& porosity() const { return porosity_; }
  const std::vector<double>& permeability() const { return k_; }    ///< m^2 per triangle
  const std::vector<double>& pressure() const { return pressure_; } ///< Pa per node
  const std::vector<double>& fluxes() const { return fluxes_; }     ///< m^3/s per tag, out > 0
  const std::vector<double>& lumped_mass() const { return mass_; }  ///< m^2 per node
  std::vector<double> darcy_velocity() const;                       ///< m/s, 2 per triangle

private:
  void initialise();

  coupler::CouplingMesh mesh_;
  DarcySystem system_;
  PermeabilityLaw law_;
  SolverOptions solver_options_;
  TransientConfig transient_;
  std::unique_ptr<LinearSolver> solver_;
  double viscosity_, thickness_;

  std::vector<double> porosity_, k_, k_setup_, mobility_, pressure_, fluxes_, mass_;
  PermeabilityReport last_report_;
  SparseMatrix a_;                     // A + S M_ff / dt
  std::vector<Eigen::Index> diagonal_; // free dof -> index of its diagonal in a_'s values
  Eigen::VectorXd x_;
  double time_ = 0.0, dt_setup_ = 0.0;
  bool initialised_ = false, have_setup_ = false, k_changed_ = true;
};

} // namespace flow

namespace coupler {
struct ParticipantArgs;
}

namespace flow {

/// flow.model from the case ("cpp" when absent).
std::string read_flow_model(const std::filesystem::path& case_file);

/// The flow_solver participant loop for flow.model = "darcy_transient": one backward Euler step
/// of length TransientConfig::window per POROSITY, whatever flow.update says (time moves on even
/// when the porosity does not). PRESSURE's stats carry storage_change (m^3/s) for the fluid_mass
/// check.
int run_transient_participant(const coupler::ParticipantArgs& args, const FlowConfig& config,
                              const TransientConfig& transient);

/// Standalone: `steps` steps of length `window` from the case's initial pressure on the case's
/// standalone porosity; writes out/flow.h5 and prints the last step's figures.
int run_transient_standalone(const std::filesystem::path& case_file,
                             const std::filesystem::path& out);

} // namespace flow
