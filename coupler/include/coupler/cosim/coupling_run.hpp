#pragma once
/// One cosim run: start the participants, shake hands, run the staggered exchange windows of
/// DESIGN.md §2 with the ledger and the record, and shut everything down, cleanly or not.
/// The phases, in order (run() calls them):
///   start_participants -> handshake -> exchange_windows -> shut_down

#include "coupler/case_file.hpp"
#include "coupler/cosim/child_process.hpp"
#include "coupler/cosim/ledger.hpp"
#include "coupler/cosim/progress.hpp"
#include "coupler/cosim/recorder.hpp"
#include "coupler/cosim/signal_pipe.hpp"
#include "coupler/coupling_mesh.hpp"
#include "coupler/transport.hpp"

#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace coupler::cosim {

/// cosim's exit codes (docs/OUTPUT.md lists them too).
enum ExitCode : int {
  kExitOk = 0,
  kExitCaseError = 1,          ///< bad case file, bad command line, program not found
  kExitParticipantFailure = 2, ///< a participant crashed, exited, hung, sent ERROR or garbage
  kExitLedgerFailure = 3,      ///< a ledger check with action = "fail" failed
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

class CouplingRun {
public:
  CouplingRun(const Case& c, RunPlan plan, RunOptions options);
  ~CouplingRun();
  /// Runs to the end; returns an ExitCode. Messages go to stderr, window lines to stdout.
  int run();

private:
  struct Stop; // thrown to end the run: exit code, message, BYE reason
  struct Peer;

  void start_participants();
  void handshake();
  void exchange_windows();
  void shut_down(const std::string& reason, bool failed);

  /// Hub::receive, with a poll interrupted by a signal (EINTR) taken as "nothing yet".
  std::optional<Hub::Incoming> receive(int milliseconds);
  /// The next message that needs an answer (HELLO and ERROR are dealt with inside); with
  /// `take_pending`, one put aside earlier comes first.
  Hub::Incoming next_message(bool take_pending = true);
  void check_health();
  [[noreturn]] void unexpected(const Hub::Incoming& in, const std::string& waiting_for);
  [[noreturn]] void fail_peer_error(const Hub::Incoming& in);
  [[noreturn]] void reject(const Hub::Incoming& in, const ProtocolError& e,
                           const std::string& what);
  void on_hello(const Hub::Incoming& in);
  std::string label(const std::string& name) const;
  std::string phase() const;
  void say(const std::string& line) const;

  const Case& case_;
  RunPlan plan_;
  RunOptions options_;
  Ledger ledger_;
  std::set<std::string> evaluated_checks_; ///< checks that have had a value (ok, warn, fail)
  std::unique_ptr<SignalPipe> signals_;
  std::unique_ptr<Hub> hub_;
  std::string endpoint_, run_id_;
  std::map<std::string, std::unique_ptr<Peer>> peers_;
  std::deque<Hub::Incoming> pending_;
  std::optional<CouplingMesh> mesh_;
  std::optional<Message> mesh_message_;
  std::vector<double> areas_;
  std::unique_ptr<Recorder> recorder_;
  std::unique_ptr<Progress> progress_;
  std::int64_t window_ = -1;    ///< window being exchanged; -1 during startup
  std::int64_t steps_done_ = 0; ///< DEM steps of the windows so far (exchange_every = "auto")
  bool shutting_down_ = false;
  std::chrono::steady_clock::time_point startup_deadline_;
  bool startup_deadline_set_ = false;
  std::optional<std::chrono::steady_clock::time_point>
      attach_deadline_; ///< attached participants' HELLO by then
};

/// The end-of-run lines (cosim prints them on stderr): fluid solves and skipped solves, then
/// the shares of the wall time of the timed windows in the DEM, the fluid, mapping and
/// transport (n/a where a participant did not report its seconds). Pipelined: the DEM, its
/// hand-over and its wait, then map, fluid and transport beside it, and a hint when the DEM
/// waited for more than a quarter of the wall time.
std::string cost_summary(const RunSummary& s, bool dem_timed, bool fluid_timed);

/// `cosim run`: load the case, run it, return the exit code.
int run_case(const RunOptions& o);
/// `cosim check`: validate the case and resolve the programs; 0 or kExitCaseError.
int check_case(const std::filesystem::path& case_file);

} // namespace coupler::cosim
