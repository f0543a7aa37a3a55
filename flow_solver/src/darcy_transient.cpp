#include "flow/darcy_transient.hpp"

#include "coupler/case_file.hpp"

#include "coupler/clock.hpp"
#include <algorithm>

#include <chrono>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>

namespace flow {
namespace {
using coupler::Clock;
using coupler::seconds_since;

/// flow.transient.* of a validated case (the schema's ranges and defaults) and the window.
TransientConfig read_transient(const coupler::Case& c) {
  TransientConfig t;
  t.storage = c.get_f64("flow.transient.storage");
  t.initial = c.get_string("flow.transient.initial");
  t.initial_pressure = c.get_f64("flow.transient.initial_pressure");
  t.steps = static_cast<int>(c.get_i64("flow.transient.steps"));
  // The window length: explicit, or the DEM's step times the exchange interval (the DEM's
  // dt_crit-based default cannot be known here, so it must then be given).
  if (c.has("flow.transient.window")) {
    t.window = c.get_f64("flow.transient.window");
  } else if (c.has("dem.time.dt")) {
    const bool fixed = c.has("coupling.exchange_every") && !c.is_string("coupling.exchange_every");
    t.window = static_cast<double>(fixed ? c.get_i64("coupling.exchange_every") : 1) *
               c.get_f64("dem.time.dt");
  }
  return t;
}

} // namespace

TransientConfig parse_transient_config(const std::string& text, const std::string& name) {
  try {
    return read_transient(coupler::Case::parse(text, name));
  } catch (const coupler::CaseError& e) {
    throw ConfigError(e.what());
  }
}

TransientConfig read_transient_config(const std::filesystem::path& case_file) {
  try {
    return read_transient(coupler::Case::load(case_file));
  } catch (const coupler::CaseError& e) {
    throw ConfigError(e.what());
  }
}

DarcyTransientModel::DarcyTransientModel(coupler::CouplingMesh mesh, const FlowConfig& config,
                                         const TransientConfig& transient)
    : mesh_(std::move(mesh)), system_(mesh_, config.dirichlet_tags(), config.thickness),
      law_(config.permeability), solver_options_(config.solver), transient_(transient),
      viscosity_(config.viscosity), thickness_(config.thickness) {
  for (const auto& [tag, p] : config.boundary_pressure) {
    system_.set_boundary_pressure(tag, p);
  }
  solver_ = make_linear_solver(solver_options_, system_.n_free());
  mass_.assign(mesh_.n_nodes(), 0.0);
  for (std::size_t e = 0; e < mesh_.n_triangles(); ++e) {
    const std::int32_t* t = &mesh_.triangles[3 * e];
    const double* xy = mesh_.xy.data();
    const double area =
        0.5 * std::abs((xy[2 * t[1]] - xy[2 * t[0]]) * (xy[2 * t[2] + 1] - xy[2 * t[0] + 1]) -
                       (xy[2 * t[2]] - xy[2 * t[0]]) * (xy[2 * t[1] + 1] - xy[2 * t[0] + 1]));
    for (int i = 0; i < 3; ++i) {
      mass_[t[i]] += area / 3.0;
    }
  }
  pressure_.assign(mesh_.n_nodes(), transient_.initial_pressure);
}

void DarcyTransientModel::set_porosity(std::span<const double> porosity) {
  if (porosity.size() != mesh_.n_triangles()) {
    throw PorosityError(porosity.size(), 0.0,
                        "porosity has " + std::to_string(porosity.size()) + " values for " +
                            std::to_string(mesh_.n_triangles()) + " triangles");
  }
  std::vector<double> k;
  last_report_ = evaluate(law_, porosity, k); // throws before touching the model's state
  porosity_.assign(porosity.begin(), porosity.end());
  k_changed_ = k != k_;
  k_ = std::move(k);
}

void DarcyTransientModel::set_pressure(std::span<const double> nodal_pressure) {
  pressure_.assign(nodal_pressure.begin(), nodal_pressure.end());
  initialised_ = true;
}

void DarcyTransientModel::initialise() {
  if (transient_.initial == "steady") {
    // The steady solution for the first k: the run starts in equilibrium and only changes of
    // k or of the boundary pressures make it move.
    mobility_.resize(k_.size());
    for (std::size_t e = 0; e < k_.size(); ++e) {
      mobility_[e] = k_[e] / viscosity_;
    }
    system_.assemble_system(mobility_);
    auto steady = make_linear_solver(solver_options_, system_.n_free());
    steady->update(system_.matrix(), true);
    Eigen::VectorXd x = system_.restrict_to_free(pressure_);
    steady->solve(system_.rhs(), x);
    system_.expand(x, pressure_);
  }
  initialised_ = true;
}

TransientStats DarcyTransientModel::step(double dt) {
  if (k_.size() != mesh_.n_triangles()) {
    throw std::logic_error("DarcyTransientModel::step() before set_porosity()");
  }
  if (!(dt > 0.0)) {
    throw std::invalid_argument("DarcyTransientModel::step(): dt = " + std::to_string(dt) +
                                " s must be > 0");
  }
  if (!initialised_) {
    initialise();
  }
  TransientStats st;
  st.dt = dt;
  st.solve.permeability = last_report_;
  const auto t0 = Clock::now();
  const std::size_t nf = system_.n_free();

  // 1. Values: K and the Dirichlet lift from the mobility, then S M/dt on A's diagonal. When
  //    neither k nor dt moved, the matrix (and the solver's factor) are kept as they are.
  const bool refresh = !have_setup_ || k_changed_ || dt != dt_setup_;
  if (refresh) {
    mobility_.resize(k_.size());
    for (std::size_t e = 0; e < k_.size(); ++e) {
      mobility_[e] = k_[e] / viscosity_;
    }
    system_.assemble_system(mobility_);
    if (diagonal_.empty() && nf > 0) {
      a_ = system_.matrix();
      diagonal_.resize(nf);
      for (Eigen::Index r = 0; r < static_cast<Eigen::Index>(nf); ++r) {
        const int* begin = a_.innerIndexPtr() + a_.outerIndexPtr()[r];
        const int* end = a_.innerIndexPtr() + a_.outerIndexPtr()[r + 1];
        diagonal_[r] = std::lower_bound(begin, end, static_cast<int>(r)) - a_.innerIndexPtr();
      }
    }
    const SparseMatrix& a = system_.matrix();
    std::copy(a.valuePtr(), a.valuePtr() + a.nonZeros(), a_.valuePtr());
  }
  Eigen::VectorXd b = system_.rhs();
  Eigen::VectorXd p_old(static_cast<Eigen::Index>(nf));
  for (std::size_t i = 0; i < mesh_.n_nodes(); ++i) {
    const std::int32_t f = system_.free_index(i);
    if (f >= 0) {
      p_old[f] = pressure_[i];
      b[f] += transient_.storage * mass_[i] / dt * pressure_[i];
      if (refresh) {
        a_.valuePtr()[diagonal_[f]] += transient_.storage * mass_[i] / dt;
      }
    }
  }
  st.solve.refresh_seconds = seconds_since(t0);

  // 2. Solve, warm-started from p^n; the AMG hierarchy is rebuilt as for the steady model, and
  //    also when dt changes (it scales the diagonal).
  if (refresh) {
    bool rebuild = !have_setup_ || dt != dt_setup_;
    if (!rebuild) {
      for (std::size_t e = 0; e < k_.size(); ++e) {
        st.solve.max_log_k_change =
            std::max(st.solve.max_log_k_change, std::abs(std::log(k_[e] / k_setup_[e])));
      }
      rebuild = st.solve.max_log_k_change > solver_options_.amg_rebuild_tolerance;
    }
    if (rebuild) {
      k_setup_ = k_;
    }
    solver_->update(a_, rebuild);
    have_setup_ = true;
    dt_setup_ = dt;
    k_changed_ = false;
  }
  x_ = p_old;
  st.solve.solve = solver_->solve(b, x_);
  system_.expand(x_, pressure_);
  time_ += dt;

  // 3. Fluxes are the reactions of K alone; the storage term lives on the free rows, so the
  //    reactions sum to minus the stored-volume rate there.
  fluxes_ = system_.boundary_fluxes(pressure_);
  double stored = 0.0;
  for (std::size_t i = 0; i < mesh_.n_nodes(); ++i) {
    const std::int32_t f = system_.free_index(i);
    if (f >= 0) {
      stored += mass_[i] * (x_[f] - p_old[f]);
    }
  }
  st.storage_change = thickness_ * transient_.storage * stored / dt;
  double sum = st.storage_change, inflow = 0.0, outflow = 0.0;
  for (double q : fluxes_) {
    sum += q;
    (q < 0.0 ? inflow : outflow) += std::abs(q);
  }
  const double scale = std::max({inflow, outflow, std::abs(st.storage_change)});
  st.balance = scale > 0.0 ? std::abs(sum) / scale : 0.0;
  st.solve.mass_balance = st.balance;
  st.solve.total_seconds = seconds_since(t0);
  return st;
}

std::vector<double> DarcyTransientModel::darcy_velocity() const {
  return system_.darcy_velocity(pressure_, mobility_);
}

} // namespace flow
