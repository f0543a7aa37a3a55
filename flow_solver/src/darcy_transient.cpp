#include "flow/darcy_transient.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>

namespace flow {
namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

[[noreturn]] void fail(const std::string& file, const std::string& key, const toml::node* node,
                       const std::string& why) {
  std::ostringstream os;
  os << file;
  if (node != nullptr && node->source().begin.line > 0) {
    os << ":" << node->source().begin.line;
  }
  os << ": key '" << key << "'";
  if (node != nullptr) {
    node->visit([&os](const auto& v) {
      if constexpr (toml::is_value<decltype(v)>) {
        os << " = " << v;
      }
    });
  }
  os << ": " << why;
  throw ConfigError(os.str());
}

/// A number (integer or float) at `key`, or nullopt when absent.
std::optional<double> number(const toml::table& root, const std::string& file,
                             const std::string& key) {
  const toml::node* n = root.at_path(key).node();
  if (n == nullptr) {
    return std::nullopt;
  }
  if (const auto v = n->value<double>()) {
    return *v;
  }
  fail(file, key, n, "must be a number");
}

} // namespace

TransientConfig parse_transient_config(const std::string& text, const std::string& name) {
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    throw ConfigError(name + ": " + std::string(e.description()));
  }
  TransientConfig c;
  if (const toml::table* t = root.at_path("flow.transient").as_table()) {
    for (const auto& [k, v] : *t) {
      const std::string key(k.str());
      if (key != "storage" && key != "initial" && key != "initial_pressure" && key != "window" &&
          key != "steps") {
        fail(name, "flow.transient." + key, &v,
             "unknown key (storage, initial, initial_pressure, window, steps)");
      }
    }
  }
  if (const auto s = number(root, name, "flow.transient.storage")) {
    if (!(*s > 0.0)) {
      fail(name, "flow.transient.storage", root.at_path("flow.transient.storage").node(),
           "must be > 0 (1/Pa)");
    }
    c.storage = *s;
  }
  if (const toml::node* n = root.at_path("flow.transient.initial").node()) {
    const auto v = n->value<std::string>();
    if (!v || (*v != "uniform" && *v != "steady")) {
      fail(name, "flow.transient.initial", n, "must be \"uniform\" or \"steady\"");
    }
    c.initial = *v;
  }
  c.initial_pressure = number(root, name, "flow.transient.initial_pressure").value_or(0.0);
  if (const auto s = number(root, name, "flow.transient.steps")) {
    if (!(*s >= 1.0) || std::floor(*s) != *s) {
      fail(name, "flow.transient.steps", root.at_path("flow.transient.steps").node(),
           "must be an integer >= 1");
    }
    c.steps = static_cast<int>(*s);
  }
  // The window length: explicit, or the DEM's step times the exchange interval (the DEM's
  // dt_crit-based default cannot be known here, so it must then be given).
  if (const auto w = number(root, name, "flow.transient.window")) {
    if (!(*w > 0.0)) {
      fail(name, "flow.transient.window", root.at_path("flow.transient.window").node(),
           "must be > 0 (s)");
    }
    c.window = *w;
  } else {
    const auto dt = number(root, name, "dem.time.dt");
    const double every = number(root, name, "coupling.exchange_every").value_or(1.0);
    if (dt && *dt > 0.0) {
      c.window = every * *dt;
    }
  }
  return c;
}

TransientConfig read_transient_config(const std::filesystem::path& case_file) {
  std::ifstream in(case_file);
  if (!in) {
    throw ConfigError(case_file.string() + ": cannot read the case file");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_transient_config(ss.str(), case_file.string());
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
  st.exchange.permeability = last_report_;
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
  st.exchange.refresh_seconds = seconds_since(t0);

  // 2. Solve, warm-started from p^n; the AMG hierarchy is rebuilt as for the steady model, and
  //    also when dt changes (it scales the diagonal).
  if (refresh) {
    bool rebuild = !have_setup_ || dt != dt_setup_;
    if (!rebuild) {
      for (std::size_t e = 0; e < k_.size(); ++e) {
        st.exchange.max_log_k_change =
            std::max(st.exchange.max_log_k_change, std::abs(std::log(k_[e] / k_setup_[e])));
      }
      rebuild = st.exchange.max_log_k_change > solver_options_.amg_rebuild_tolerance;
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
  st.exchange.solve = solver_->solve(b, x_);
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
  st.exchange.mass_balance = st.balance;
  st.exchange.total_seconds = seconds_since(t0);
  return st;
}

std::vector<double> DarcyTransientModel::darcy_velocity() const {
  return system_.darcy_velocity(pressure_, mobility_);
}

} // namespace flow
