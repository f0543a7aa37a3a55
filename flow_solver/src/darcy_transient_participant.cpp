#include "coupler/coupling_mesh.hpp"
#include "coupler/participant.hpp"
#include "coupler/transport.hpp"
#include "flow/darcy_transient.hpp"
#include "flow/flow_output.hpp"

#include "coupler/case_file.hpp"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <limits>
#include <vector>

namespace flow {
namespace {

std::map<std::string, double> stats_fields(const TransientStats& st, double time) {
  return {{"iterations", static_cast<double>(st.solve.solve.iterations)},
          {"residual", st.solve.solve.residual},
          {"solve_seconds", st.solve.solve.setup_seconds + st.solve.solve.solve_seconds},
          {"refresh_seconds", st.solve.refresh_seconds},
          {"total_seconds", st.solve.total_seconds},
          {"mass_balance", st.balance},
          {"storage_change", st.storage_change},
          {"dt", st.dt},
          {"fluid_time", time},
          {"n_floored", static_cast<double>(st.solve.permeability.n_floored)},
          {"n_capped", static_cast<double>(st.solve.permeability.n_capped)},
          {"setup_reused", st.solve.solve.setup_reused ? 1.0 : 0.0}};
}

double checked_window(const TransientConfig& t, const std::filesystem::path& case_file) {
  if (!(t.window > 0.0)) {
    throw ConfigError(case_file.string() +
                      ": flow.model = \"darcy_transient\" needs the window length: give "
                      "flow.transient.window (s) or dem.time.dt (s) with coupling.exchange_every");
  }
  return t.window;
}

} // namespace

std::string read_flow_model(const std::filesystem::path& case_file) {
  try {
    return coupler::Case::load(case_file).get_string("flow.model");
  } catch (const coupler::CaseError& e) {
    throw ConfigError(e.what());
  }
}

int run_transient_participant(const coupler::ParticipantArgs& args, const FlowConfig& config,
                              const TransientConfig& transient) {
  const double dt = checked_window(transient, args.case_file);
  if (config.ramp.duration > 0.0) { // a transient field is not the scaled full solution
    throw ConfigError(args.case_file.string() +
                      ": flow.ramp is for the steady model; flow.model = \"darcy_transient\" "
                      "does not ramp its boundary pressures");
  }
  DarcyTransientModel model(build_mesh(config, args.out_dir), config, transient);
  const std::size_t n_tri = model.mesh().n_triangles();
  clear_flow_output(args.out_dir); // flow.h5 is this run's, written at its clean end

  coupler::Participant coupling(args, "fluid", {{"steady", "0"}, {"flux", "1"}, {"storage", "1"}});
  coupling.publish_mesh(model.mesh());

  coupler::PressureData last;
  bool solved = false;
  std::int64_t solved_window = -1; // the window of the last step
  while (std::optional<coupler::PorosityWindow> w = coupling.receive_porosity(n_tri)) {
    try {
      model.set_porosity(w->data.porosity);
      const TransientStats st = model.step(dt);
      last.pressure = model.pressure();
      last.flux = model.fluxes();
      last.stats = stats_fields(st, model.time());
      solved = true;
      solved_window = w->window;
    } catch (const PorosityError& e) {
      coupling.refuse("out_of_range", e.what(),
                      {{"triangle", static_cast<std::int64_t>(e.triangle())}});
      continue;
    } catch (const SolverError& e) {
      coupling.refuse("solver_failed", e.what());
      continue;
    }
    // The time scales of cosim's coupling-interval guide: how long the pressure takes to
    // diffuse over the domain (its largest side, the median k) and over the smallest triangle.
    {
      const auto& k = model.permeability();
      const auto& xy = model.mesh().xy;
      double x0 = xy[0], x1 = xy[0], y0 = xy[1], y1 = xy[1];
      for (std::size_t i = 0; i + 1 < xy.size(); i += 2) {
        x0 = std::min(x0, xy[i]), x1 = std::max(x1, xy[i]);
        y0 = std::min(y0, xy[i + 1]), y1 = std::max(y1, xy[i + 1]);
      }
      std::vector<double> sorted(k.begin(), k.end());
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      const double L = std::max(x1 - x0, y1 - y0), k_median = sorted[sorted.size() / 2];
      const double s_mu = transient.storage * config.viscosity;
      const std::vector<double> areas = model.mesh().triangle_areas();
      double element = std::numeric_limits<double>::infinity();
      for (std::size_t e = 0; e < areas.size(); ++e) {
        element = std::min(element, areas[e] * s_mu / k[e]); // h^2 ~ the area
      }
      coupling.send_pressure(last, {{"scale.diffusion_time", L * L * s_mu / k_median},
                                    {"scale.element_diffusion_time", element}});
    }
  }
  if (solved) {
    FlowFields f{model.porosity(), model.permeability(), model.pressure(), model.darcy_velocity(),
                 model.fluxes(),   last.stats,           solved_window,    coupling.end_reason()};
    write_flow_output(args.out_dir, model.mesh(), f);
  }
  return 0;
}

int run_transient_standalone(const std::filesystem::path& case_file,
                             const std::filesystem::path& out) {
  const FlowConfig config = read_flow_config(case_file);
  const TransientConfig transient = read_transient_config(case_file);
  const double dt = checked_window(transient, case_file);
  DarcyTransientModel model(build_mesh(config, out), config, transient);
  model.set_porosity(initial_porosity(config, model.mesh()));
  TransientStats st;
  double worst = 0.0;
  for (int s = 0; s < transient.steps; ++s) {
    st = model.step(dt);
    worst = std::max(worst, st.balance);
  }
  FlowFields f{model.porosity(),
               model.permeability(),
               model.pressure(),
               model.darcy_velocity(),
               model.fluxes(),
               stats_fields(st, model.time()),
               -1,
               {}}; // standalone: no window, no BYE
  write_flow_output(out, model.mesh(), f);
  const auto& mesh = model.mesh();
  std::printf("flow_solver (darcy_transient): %s\n", case_file.string().c_str());
  std::printf("  mesh        %zu nodes, %zu triangles, %zu unknowns\n", mesh.n_nodes(),
              mesh.n_triangles(), model.system().n_free());
  std::printf("  time        %d backward Euler steps of %.4g s, t = %.4g s\n", transient.steps, dt,
              model.time());
  for (std::size_t t = 0; t < mesh.n_tags(); ++t) {
    std::printf("  flux %-8s %+.10e m^3/s (positive out of the domain)\n",
                mesh.tag_names[t].c_str(), model.fluxes()[t]);
  }
  std::printf("  storage     %+.10e m^3/s (d/dt of stored volume, last step)\n", st.storage_change);
  std::printf("  balance     max |sum of fluxes + storage| / inflow = %.3g\n", worst);
  std::printf("  wrote       %s\n", (out / "flow.h5").string().c_str());
  return 0;
}

} // namespace flow
