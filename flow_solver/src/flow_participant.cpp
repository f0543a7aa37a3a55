#include "flow/flow_participant.hpp"

#include "coupler/coupling_mesh.hpp"
#include "coupler/participant.hpp"
#include "flow/darcy_model.hpp"
#include "flow/flow_output.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>

namespace flow {
namespace {

std::map<std::string, double> stats_fields(const DarcySolveReport& st) {
  return {{"iterations", static_cast<double>(st.solve.iterations)},
          {"residual", st.solve.residual},
          {"solve_seconds", st.solve.setup_seconds + st.solve.solve_seconds},
          {"refresh_seconds", st.refresh_seconds},
          {"total_seconds", st.total_seconds},
          {"mass_balance", st.mass_balance},
          {"n_floored", static_cast<double>(st.permeability.n_floored)},
          {"n_capped", static_cast<double>(st.permeability.n_capped)},
          {"setup_reused", st.solve.setup_reused ? 1.0 : 0.0}};
}

} // namespace

int run_participant(const coupler::ParticipantArgs& args, const FlowConfig& config) {
  // 1. make_grid, before connecting: a bad mesh is reported on stderr, not as a half-started run.
  DarcyModel model(build_mesh_hierarchy(config, args.out_dir), config);
  const std::size_t n_tri = model.mesh().n_triangles();
  clear_flow_output(args.out_dir); // flow.h5 is this run's, written at its clean end

  coupler::Participant coupling(args, "fluid",
                                {{"steady", "1"}, {"flux", "1"}, {"checkpoint", "1"}});
  coupling.publish_mesh(model.mesh());

  std::vector<double> solved_porosity;
  coupler::PressureData last;
  DarcySolveReport last_stats;
  bool solved = false;
  std::int64_t solved_window = -1; // the window whose porosity the model's fields answer
  // The state between exchanges is the last solve: the porosity it solved for and its answer
  // (for `once` and `on_change`, and as the warm start). A checkpoint keeps both as messages.
  const std::string state_file = args.name + "_solved_porosity.msg",
                    answer_file = args.name + "_pressure.msg";
  if (!args.restart.empty()) {
    const coupler::Message sp = coupler::read_message_file((args.restart / state_file).string());
    const coupler::Message pa = coupler::read_message_file((args.restart / answer_file).string());
    solved_porosity = coupler::read_porosity_message(sp, n_tri).porosity;
    last = coupler::read_pressure_message(pa, model.mesh().n_nodes(), model.mesh().n_tags());
    model.restore(solved_porosity, last.pressure, last.flux);
    solved = true;
    solved_window = sp.window;
    std::cerr << args.name << ": resumed from " << args.restart.string() << " (window " << sp.window
              << ")\n";
  }
  while (std::optional<coupler::PorosityWindow> w = coupling.receive_porosity(n_tri)) {
    const coupler::Message& m = w->message;
    const coupler::PorosityData& in = w->data;
    try {
      // 2. Policy: `once` keeps the first solution; `on_change` re-solves only when some
      //    triangle's porosity moved more than the tolerance since the last solve.
      bool resolve = !solved || config.update == "every_window";
      if (solved && config.update == "on_change") {
        double change = 0.0;
        for (std::size_t e = 0; e < n_tri; ++e) {
          change = std::max(change, std::abs(in.porosity[e] - solved_porosity[e]));
        }
        resolve = change > config.update_tolerance;
      }
      if (resolve) {
        model.set_porosity(in.porosity);
        last_stats = model.solve();
        solved_porosity = in.porosity;
        last.pressure = model.pressure();
        last.flux = model.fluxes();
        last.stats = stats_fields(last_stats);
        last.stats.erase("reused_solution");
        solved = true;
        solved_window = m.window;
      } else {
        last.stats = stats_fields(last_stats);
        last.stats["iterations"] = 0.0;
        last.stats["solve_seconds"] = 0.0;
        last.stats["reused_solution"] = 1.0;
      }
    } catch (const PorosityError& e) {
      coupling.refuse("out_of_range", e.what(),
                      {{"triangle", static_cast<std::int64_t>(e.triangle())}});
      continue;
    } catch (const SolverError& e) {
      coupling.refuse("solver_failed", e.what());
      continue;
    }
    if (m.has("checkpoint")) { // this exchange's state, before the answer (cosim relies on it)
      const std::filesystem::path dir = m.get("checkpoint");
      coupler::PorosityData sp;
      sp.porosity = solved_porosity;
      coupler::write_message_file((dir / state_file).string(),
                                  coupler::make_porosity_message(sp, m.window, m.time, args.name));
      coupler::write_message_file(
          (dir / answer_file).string(),
          coupler::make_pressure_message(last, m.window, m.time, args.name));
    }
    // The drawdown's share at this window (RampConfig): the full solution scaled.
    const double share = config.ramp.share(m.time);
    if (share < 1.0) {
      coupler::PressureData ramped = last;
      for (double& p : ramped.pressure) {
        p = config.ramp.reference + share * (p - config.ramp.reference);
      }
      for (auto& q : ramped.flux) {
        q *= share;
      }
      ramped.stats["ramp"] = share;
      coupling.send_pressure(ramped);
      continue;
    }
    if (config.ramp.duration > 0.0) {
      last.stats["ramp"] = 1.0;
    }
    coupling.send_pressure(last);
  }

  if (solved) {
    FlowFields f{model.porosity(), model.permeability(), model.pressure(), model.darcy_velocity(),
                 model.fluxes(),   last.stats,           solved_window,    coupling.end_reason()};
    write_flow_output(args.out_dir, model.mesh(), f);
  }
  return 0;
}

} // namespace flow
