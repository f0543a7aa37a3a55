// flow_solver: steady Darcy flow on linear triangles, the default fluid participant of cosim;
// with flow.model = "darcy_transient" the transient model (flow/darcy_transient.hpp).
//
// Sample runs (tests/verification/flow_program.cmake runs them):
//   flow_solver --standalone cases/radial_well/case.toml --out out/radial_well_flow
//   flow_solver --standalone cases/layered/case.toml --out out/layered_flow
//   flow_solver --cosim ipc:///tmp/x.ipc --name fluid --case /abs/case.toml --out /abs/out
//
// 1. parse the command line   2. read [flow] from the case   3. build and check the mesh
// 4. porosity -> permeability -> assemble -> solve -> fluxes   5. write flow.h5 + flow.xdmf

#include "coupler/case_file.hpp"
#include "coupler/participant.hpp"
#include "flow/darcy_model.hpp"
#include "flow/darcy_transient.hpp"
#include "flow/flow_config.hpp"
#include "flow/flow_output.hpp"
#include "flow/flow_participant.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

namespace {

int run_standalone(const std::filesystem::path& case_file, const std::filesystem::path& out) {
  const flow::FlowConfig config = flow::read_flow_config(case_file);
  flow::DarcyModel model(flow::build_mesh_hierarchy(config, out), config);
  model.set_porosity(flow::initial_porosity(config, model.mesh()));
  const flow::DarcySolveReport st = model.solve();

  std::map<std::string, double> stats = {
      {"iterations", st.solve.iterations},
      {"residual", st.solve.residual},
      {"setup_seconds", st.solve.setup_seconds},
      {"solve_seconds", st.solve.solve_seconds},
      {"refresh_seconds", st.refresh_seconds},
      {"total_seconds", st.total_seconds},
      {"mass_balance", st.mass_balance},
      {"n_floored", static_cast<double>(st.permeability.n_floored)},
      {"n_capped", static_cast<double>(st.permeability.n_capped)}};
  flow::FlowFields fields{model.porosity(),
                          model.permeability(),
                          model.pressure(),
                          model.darcy_velocity(),
                          model.fluxes(),
                          stats,
                          -1,
                          {}}; // standalone: no window, no BYE
  flow::write_flow_output(out, model.mesh(), fields);

  const auto& mesh = model.mesh();
  std::printf("flow_solver: %s\n", case_file.string().c_str());
  std::printf("  mesh        %zu nodes, %zu triangles, %zu unknowns\n", mesh.n_nodes(),
              mesh.n_triangles(), model.system().n_free());
  std::printf("  k           %.4g .. %.4g m^2 (floor bit %zu, cap bit %zu triangles)\n",
              st.permeability.k_min, st.permeability.k_max, st.permeability.n_floored,
              st.permeability.n_capped);
  std::printf("  solver      %s: %d iterations, relative residual %.3g\n", st.solve.method.c_str(),
              st.solve.iterations, st.solve.residual);
  std::printf("  time        refresh %.4f s, setup %.4f s, solve %.4f s, total %.4f s\n",
              st.refresh_seconds, st.solve.setup_seconds, st.solve.solve_seconds, st.total_seconds);
  for (std::size_t t = 0; t < mesh.n_tags(); ++t) {
    std::printf("  flux %-8s %+.10e m^3/s (positive out of the domain)\n",
                mesh.tag_names[t].c_str(), model.fluxes()[t]);
  }
  std::printf("  balance     |sum of fluxes| / inflow = %.3g\n", st.mass_balance);
  std::printf("  wrote       %s\n", (out / "flow.h5").string().c_str());
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"flow_solver: steady Darcy flow (P1 FEM) for sandcosim"};
  std::string standalone, endpoint, name = "fluid", case_file, out = "out/flow", model, restart;
  std::string check, keys;
  app.add_option("--standalone", standalone, "Solve the case's [flow] alone (CASE.toml)");
  app.add_option("--check", check,
                 "Build the case's mesh and fields without solving (what cosim check runs)");
  app.add_option("--cosim", endpoint, "Join a cosim run at this endpoint");
  app.add_option("--name", name, "Participant name (cosim mode)");
  app.add_option("--case", case_file, "Case file (cosim mode)");
  app.add_option("--out", out, "Output folder");
  app.add_option("--restart", restart, "Continue from a checkpoint folder (cosim passes it)");
  app.add_option("--keys", keys, "CURVE key folder: NAME.key and cosim.pub (cosim passes it)");
  app.add_option("--model", model, "cpp | darcy_transient (overrides flow.model; cosim --fluid)")
      ->check(CLI::IsMember({"cpp", "darcy_transient"}));

  CLI11_PARSE(app, argc, argv);

  try {
    // Every program reads a case through the same validation as cosim check: unknown keys, a
    // wrong schema version or a value out of range are refused here too, in the same words.
    const std::string& checked = !check.empty()        ? check
                                 : !standalone.empty() ? standalone
                                                       : case_file;
    if (!checked.empty()) {
      (void)coupler::Case::load(checked);
    }
    if (!check.empty()) { // the mesh (built and checked), the permeability law, the porosity
      const flow::FlowConfig config = flow::read_flow_config(check);
      const coupler::CouplingMesh mesh = flow::build_mesh(config, {});
      mesh.validate(); // what cosim and the DEM check on the MESH: folds, slivers
      const std::vector<double> phi = flow::initial_porosity(config, mesh);
      std::printf("%s: fluid OK (%zu nodes, %zu triangles, %zu boundary tags)\n", check.c_str(),
                  mesh.n_nodes(), mesh.n_triangles(), mesh.n_tags());
      (void)phi;
      return 0;
    }
    if (!standalone.empty()) {
      if ((model.empty() ? flow::read_flow_model(standalone) : model) == "darcy_transient") {
        return flow::run_transient_standalone(standalone, out);
      }
      return run_standalone(standalone, out);
    }
    if (!endpoint.empty()) {
      if (case_file.empty()) {
        std::cerr << "flow_solver: --cosim needs --case CASE.toml\n";
        return 2;
      }
      coupler::ParticipantArgs args{endpoint, name, case_file, out, restart, keys};
      if ((model.empty() ? flow::read_flow_model(case_file) : model) == "darcy_transient") {
        return flow::run_transient_participant(args, flow::read_flow_config(case_file),
                                               flow::read_transient_config(case_file));
      }
      return flow::run_participant(args, flow::read_flow_config(case_file));
    }
    std::cerr << "flow_solver: give --standalone CASE.toml or --cosim ENDPOINT (see --help)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "flow_solver: error: " << e.what() << "\n";
    return 1;
  }
}
