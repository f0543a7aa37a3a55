#include "flow/darcy_model.hpp"

#include "coupler/clock.hpp"
#include <algorithm>

#include <chrono>
#include <cmath>

namespace flow {
namespace {
using coupler::Clock;
using coupler::seconds_since;
} // namespace

DarcyModel::DarcyModel(coupler::CouplingMesh mesh, const FlowConfig& config)
    : DarcyModel(MeshHierarchy{{std::move(mesh)}, {{}}}, config) {}

DarcyModel::DarcyModel(MeshHierarchy hierarchy, const FlowConfig& config)
    : mesh_(std::move(hierarchy.levels.back())),
      system_(mesh_, config.dirichlet_tags(), config.thickness), law_(config.permeability),
      solver_options_(config.solver), viscosity_(config.viscosity) {
  for (const auto& [tag, p] : config.boundary_pressure) {
    system_.set_boundary_pressure(tag, p);
  }
  std::vector<Prolongation> transfers;
  if (hierarchy.levels.size() > 1) {
    transfers = make_prolongations(hierarchy, system_);
  } else if (solver_options_.kind == "cg_gmg") { // asked for without nested levels: coarsened
    transfers = make_coarsened_prolongations(mesh_, system_); // ("auto" picks cg_sa here)
  }
  solver_ = make_linear_solver(solver_options_, system_.n_free(), std::move(transfers));
  system_.keep_single_copy(solver_->wants_single_copy());
  x_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(system_.n_free()));
  // A warm start from the mean boundary pressure beats zero on the first solve.
  double mean = 0.0;
  for (const auto& [tag, p] : config.boundary_pressure) {
    mean += p / static_cast<double>(config.boundary_pressure.size());
  }
  x_.setConstant(mean);
}

void DarcyModel::set_porosity(std::span<const double> porosity) {
  if (porosity.size() != mesh_.n_triangles()) {
    throw PorosityError(porosity.size(), 0.0,
                        "porosity has " + std::to_string(porosity.size()) + " values for " +
                            std::to_string(mesh_.n_triangles()) + " triangles");
  }
  last_report_ = evaluate(law_, porosity, k_next_); // throws before touching the model's state
  porosity_.assign(porosity.begin(), porosity.end());
  k_.swap(k_next_);
}

DarcySolveReport DarcyModel::solve() {
  if (k_.size() != mesh_.n_triangles()) {
    throw std::logic_error("DarcyModel::solve() before set_porosity()");
  }
  DarcySolveReport st;
  st.permeability = last_report_;
  const auto t0 = Clock::now();
  const double max_log_k_change = assemble_system();
  st.refresh_seconds = seconds_since(t0);
  st.max_log_k_change = max_log_k_change;
  solve_linear(st);
  compute_fluxes(st);
  st.total_seconds = seconds_since(t0);
  return st;
}

double DarcyModel::assemble_system() {
  // Values only (the pattern is built once). The same pass over k measures how far it moved
  // from the k the solver's hierarchy was built for.
  mobility_.resize(k_.size());
  const double inv_mu = 1.0 / viscosity_;
  double r_min = 1.0, r_max = 1.0; // of k / k_setup
  if (have_setup_) {
    for (std::size_t e = 0; e < k_.size(); ++e) {
      mobility_[e] = k_[e] * inv_mu;
      const double r = k_[e] * inv_k_setup_[e];
      r_min = std::min(r_min, r);
      r_max = std::max(r_max, r);
    }
  } else {
    for (std::size_t e = 0; e < k_.size(); ++e) {
      mobility_[e] = k_[e] * inv_mu;
    }
  }
  system_.assemble_system(mobility_);
  // max |ln r| = max(ln max r, -ln min r): two logarithms instead of one per triangle.
  return have_setup_ ? std::max(std::log(r_max), -std::log(r_min)) : 0.0;
}

void DarcyModel::solve_linear(DarcySolveReport& st) {
  // The multigrid hierarchy is rebuilt only when k moved far from the k it was built for; a
  // log measure because k spans orders of magnitude.
  const bool rebuild = !have_setup_ || st.max_log_k_change > solver_options_.amg_rebuild_tolerance;
  if (rebuild) {
    inv_k_setup_.resize(k_.size());
    for (std::size_t e = 0; e < k_.size(); ++e) {
      inv_k_setup_[e] = 1.0 / k_[e];
    }
  }
  if (solver_->wants_single_copy()) {
    solver_->update(system_.matrix(), rebuild, system_.single_copy());
  } else {
    solver_->update(system_.matrix(), rebuild);
  }
  have_setup_ = true;
  if (!solver_options_.warm_start) {
    x_.setZero();
  }
  // The imbalance of the boundary fluxes is -t sum_i r_i over the free rows (K 1 = 0): the
  // project's own CG keeps that sum at zero (deflation by the constant vector), so
  // compute_fluxes finds them balanced without a tighter solve; it still checks.
  solver_->set_balanced(solver_options_.flux_balance > 0.0);
  st.solve = solver_->solve(system_.rhs(), x_);
  system_.expand(x_, pressure_);
}

double DarcyModel::flux_balance() {
  fluxes_ = system_.boundary_fluxes(pressure_);
  double sum = -system_.total_source(), inflow = 0.0, outflow = 0.0;
  for (double q : fluxes_) {
    sum += q;
    (q < 0.0 ? inflow : outflow) += std::abs(q);
  }
  const double scale = std::max({inflow, outflow, std::abs(system_.total_source())});
  return scale > 0.0 ? std::abs(sum) / scale : 0.0;
}

void DarcyModel::compute_fluxes(DarcySolveReport& st) {
  // Reactions; their sum equals the free-row residual, so it measures how well the solver
  // closed the mass balance.
  st.mass_balance = flux_balance();
  // A relative residual of rtol does not bound the flux where k spans many orders (a 1e8
  // contrast left 4e-4 of the flux unbalanced at rtol 1e-10): where the CG was not deflated
  // (hypre's cg_amg) or round-off is left, an iterative solve goes on, from where it stopped, with
  // a 100x tighter residual until the boundary fluxes balance to SolverOptions::flux_balance or
  // round-off stops it.
  const double balance = solver_options_.flux_balance;
  if (!solver_->iterative() || !(balance > 0.0) || st.mass_balance <= balance) {
    return;
  }
  double rtol = solver_options_.rtol;
  while (st.mass_balance > balance && rtol > 1e-15) {
    rtol = std::max(rtol * 1e-2, 1e-15);
    solver_->set_rtol(rtol);
    SolveStats more;
    try {
      more = solver_->solve(system_.rhs(), x_);
    } catch (const std::exception&) {
      break; // round-off: the tighter residual is out of reach; keep the solution we have
    }
    st.solve.iterations += more.iterations;
    st.solve.residual = more.residual;
    st.solve.solve_seconds += more.solve_seconds;
    system_.expand(x_, pressure_);
    st.mass_balance = flux_balance();
    ++st.tightened;
  }
  solver_->set_rtol(solver_options_.rtol);
}

std::vector<double> DarcyModel::darcy_velocity() const {
  return system_.darcy_velocity(pressure_, mobility_);
}

void DarcyModel::restore(std::span<const double> porosity, std::vector<double> pressure,
                         std::vector<double> fluxes) {
  set_porosity(porosity);
  pressure_ = std::move(pressure);
  fluxes_ = std::move(fluxes);
  x_ = system_.restrict_to_free(pressure_); // the warm start of the next solve
  have_setup_ = false;                      // the solver is set up afresh
}

} // namespace flow
