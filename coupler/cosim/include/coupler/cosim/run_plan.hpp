#pragma once
/// cosim's plan of a run: everything the case decides (the windows, the scheme, the timeouts,
/// who plays each role and how cosim starts it), resolved and checked before anything starts,
/// and `cosim check`, which makes the plan and runs each participant's own --check.

#include "coupler/case_file.hpp"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace coupler::cosim {

/// cosim's exit codes (docs/OUTPUT.md lists them too).
enum ExitCode : int {
  kExitOk = 0,
  kExitCaseError = 1,          ///< bad case file, bad command line, program not found
  kExitParticipantFailure = 2, ///< a participant crashed, exited, hung, sent ERROR or garbage
  kExitCheckFailure = 3,       ///< a conservation check with action = "fail" failed
  kExitInternalError = 4,      ///< cosim itself could not go on (output folder, HDF5, ...)
  kExitInterrupted = 130,      ///< SIGINT
  kExitTerminated = 143,       ///< SIGTERM
};

struct RunOptions {
  std::filesystem::path case_file;
  std::optional<std::filesystem::path> out_dir; ///< overrides output.dir
  bool attach_all = false;                      ///< start nothing, wait for every participant
  std::optional<std::int64_t> windows;          ///< overrides coupling.windows
  /// --fluid: the primary fluid model (cpp | fenicsx | darcy_transient), overriding flow.model
  /// and participants.fluid.program/args.
  std::optional<std::string> fluid_model;
  /// --dem: the DEM engine (cpp = dem_solver | lammps = lammps_dem), overriding
  /// participants.dem.program/args.
  std::optional<std::string> dem_model;
  /// --shadow: adds (or replaces) the shadow participant with this fluid model.
  std::optional<std::string> shadow_model;
  bool quiet = false;           ///< no per-window lines (WARN/FAIL still shown)
  std::optional<bool> progress; ///< default: stderr is a terminal
  double grace = 2.0;           ///< s a participant gets to exit after BYE, and again after SIGTERM
  /// --restart: continue from this checkpoint folder (out/checkpoint/NNNNNN of a run)
  std::optional<std::filesystem::path> restart;
};

/// Who plays one role and how cosim starts it.
struct ParticipantPlan {
  std::string name;              ///< "dem", "fluid", "shadow"
  std::string role;              ///< "dem" or "fluid"
  std::string program_text;      ///< as the case writes it
  std::filesystem::path program; ///< resolved (empty for an attached one that is not found)
  std::vector<std::string> args; ///< the case's args, before the standard participant args
  bool attach = false;
  int ranks = 1; ///< participants.NAME.ranks: above 1 the program runs under mpirun -n ranks
};

/// Everything the case decides, resolved: tested without starting anything.
struct RunPlan {
  std::string case_name;
  std::filesystem::path case_file; ///< absolute
  std::filesystem::path out_dir;   ///< absolute
  std::string endpoint;            ///< to bind (tcp port may be 0)
  std::filesystem::path keys;      ///< coupling.keys, absolute; empty: no CURVE
  std::int64_t windows = 0;        ///< with auto_interval: the most the DEM may take
  std::int64_t exchange_every = 0; ///< 0 with auto_interval
  /// coupling.exchange_every = "auto": the DEM chooses each window's length ([coupling.auto]).
  struct AutoInterval {
    std::int64_t steps = 0, min = 1, max = 1000;
    double displacement = 0.05, force = 0.05;
  };
  std::optional<AutoInterval> auto_interval;
  std::string scheme = "staggered"; ///< coupling.scheme: staggered | pipelined
  double heartbeat_interval = 0.5, peer_timeout = 30.0, startup_timeout = 60.0; ///< s
  double attach_timeout = 600.0; ///< s, for attached participants to say HELLO; 0 = no limit
  std::vector<ParticipantPlan> participants; ///< dem, fluid, then shadow if any
  std::int64_t checkpoint_every = 0;         ///< coupling.checkpoint_every, windows; 0 = never
  std::filesystem::path restart;             ///< absolute checkpoint folder, or empty
  std::int64_t first_window = 0;             ///< the checkpoint's window + 1 on a restart
};

/// A checkpoint folder holds the participants' states after exchange k and cosim's, with a
/// `complete` marker once all are written (docs/OUTPUT.md "Checkpoints").
std::filesystem::path checkpoint_dir(const std::filesystem::path& out_dir, std::int64_t window);
/// The window of a complete checkpoint folder; throws std::runtime_error naming what is wrong.
std::int64_t checkpoint_window(const std::filesystem::path& dir);

/// Reads the run settings from a loaded case. Throws std::runtime_error naming the file, the
/// key and the value for what the schema cannot catch (a program that does not exist).
RunPlan make_plan(const Case& c, const RunOptions& o);
/// The command line a participant is started with (program first).
std::vector<std::string> participant_command(const ParticipantPlan& p, const RunPlan& plan,
                                             const std::string& endpoint);

/// `cosim check`: validate the case and resolve the programs; 0 or kExitCaseError.
int check_case(const std::filesystem::path& case_file);

} // namespace coupler::cosim
