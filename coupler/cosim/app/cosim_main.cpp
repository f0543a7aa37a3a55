// cosim: the coupler program. It starts the participants a case names, runs the exchange
// windows, runs the conservation checks and writes coupling.h5 + coupling.xdmf.
//
// Sample runs (tests/integration runs these with the solver dummies):
//   cosim check cases/fake_pair/case.toml
//   cosim run cases/fake_pair/case.toml --out /tmp/fake_pair --quiet
//   cosim run cases/fake_pair/case.toml --windows 5 --attach   (then start the printed commands)
//   cosim keys run/keys   (CURVE keys for coupling.keys: participants on other hosts)
//
// Exit codes: 0 ok, 1 case or command-line error, 2 participant failure, 3 conservation check
// failure, 4 internal error, 130 SIGINT, 143 SIGTERM (docs/OUTPUT.md).

#include "coupler/cosim/coupling_run.hpp"
#include "coupler/curve_keys.hpp"

#include <CLI/CLI.hpp>

int main(int argc, char** argv) {
  using namespace coupler::cosim;
  CLI::App app{"cosim: couples the DEM and the fluid model of a sandcosim case"};
  app.require_subcommand(1);

  RunOptions options;
  std::string run_case_file, out_dir;
  std::int64_t windows = 0;
  bool no_progress = false;
  std::string fluid_model, shadow_model, dem_model, restart_dir;
  auto* run = app.add_subcommand("run", "Run a case: start the participants, couple, record");
  run->add_option("case", run_case_file, "Case file (TOML)")->required();
  run->add_option("--out", out_dir, "Output folder (overrides output.dir)");
  run->add_flag("--attach", options.attach_all,
                "Start no participant: wait for each to be started by hand");
  run->add_option("--windows", windows, "Number of windows (overrides coupling.windows)")
      ->check(CLI::PositiveNumber);
  run->add_flag("--quiet", options.quiet, "No per-window check lines (WARN/FAIL still shown)");
  run->add_flag("--no-progress", no_progress, "No progress line, even on a terminal");
  const std::vector<std::string> models = {"cpp", "fenicsx", "darcy_transient"};
  run->add_option("--fluid", fluid_model,
                  "Primary fluid model (overrides flow.model and participants.fluid)")
      ->check(CLI::IsMember(models));
  run->add_option("--dem", dem_model,
                  "DEM engine: cpp (dem_solver) or lammps (lammps_dem, unbonded discs; "
                  "dem_solver/lammps/README.md); overrides participants.dem")
      ->check(CLI::IsMember(std::vector<std::string>{"cpp", "lammps"}));
  run->add_option("--shadow", shadow_model,
                  "Add a shadow fluid model that receives every POROSITY (no case edit)")
      ->check(CLI::IsMember(models));
  run->add_option("--restart", restart_dir,
                  "Continue from a checkpoint folder (OUT/checkpoint/NNNNNN of an earlier run); "
                  "give a new --out");

  std::string check_case_file;
  auto* check = app.add_subcommand("check", "Validate a case file and find its programs");
  check->add_option("case", check_case_file, "Case file (TOML)")->required();

  std::string keys_dir;
  std::vector<std::string> key_names{"dem", "fluid", "shadow"};
  bool replace_keys = false;
  auto* keys = app.add_subcommand(
      "keys", "Make a CURVE key folder for coupling.keys: cosim's pair and one per participant");
  keys->add_option("dir", keys_dir, "Folder to create (mode 0700)")->required();
  keys->add_option("--names", key_names, "Participant names (default: dem,fluid,shadow)")
      ->delimiter(',');
  keys->add_flag("--replace", replace_keys, "Replace the keys already in the folder");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitCaseError;
  }
  if (*check) {
    return check_case(check_case_file);
  }
  if (*keys) {
    try {
      for (const auto& f : coupler::make_key_folder(keys_dir, key_names, replace_keys)) {
        std::printf("wrote %s\n", f.c_str());
      }
      std::printf("cosim needs cosim.key and every NAME.pub; participant NAME needs NAME.key and "
                  "cosim.pub. Set coupling.keys = \"%s\" in the case.\n",
                  keys_dir.c_str());
      return kExitOk;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "cosim keys: %s\n", e.what());
      return kExitCaseError;
    }
  }
  options.case_file = run_case_file;
  if (!out_dir.empty()) {
    options.out_dir = out_dir;
  }
  if (windows > 0) {
    options.windows = windows;
  }
  if (no_progress) {
    options.progress = false;
  }
  if (!fluid_model.empty()) {
    options.fluid_model = fluid_model;
  }
  if (!shadow_model.empty()) {
    options.shadow_model = shadow_model;
  }
  if (!dem_model.empty()) {
    options.dem_model = dem_model;
  }
  if (!restart_dir.empty()) {
    options.restart = restart_dir;
  }
  return run_case(options);
}
