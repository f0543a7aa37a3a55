#pragma once
/// One cosim run: start the participants, shake hands, run the staggered exchange windows of
/// DESIGN.md §2 with the conservation checks and the record, and shut everything down, cleanly or
/// not. The phases, in order (run() calls them):
///   start_participants -> handshake -> exchange_windows -> shut_down
/// coupling_run.cpp holds the process control, the dialog and the shut-down,
/// exchange_windows.cpp the windows; the plan they follow is run_plan.hpp

#include "coupler/case_file.hpp"
#include "coupler/cosim/child_process.hpp"
#include "coupler/cosim/conservation_checks.hpp"
#include "coupler/cosim/progress.hpp"
#include "coupler/cosim/recorder.hpp"
#include "coupler/cosim/run_plan.hpp"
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
  void report_memory(); ///< prints and records each participant's peak resident memory

  // The windows (exchange_windows.cpp), each one:
  //   take_porosity -> time_window -> collect_pressures -> count_fluid_solve ->
  //   check_and_record -> end_window
  struct WindowLoop; // what the windows carry from one to the next
  struct Exchange;   // one window's exchange as it goes
  WindowLoop start_windows();
  bool checkpoint_due(std::int64_t k);
  void take_porosity(WindowLoop& loop, Exchange& x);
  void time_window(WindowLoop& loop, const Exchange& x);
  void collect_pressures(WindowLoop& loop, Exchange& x);
  void count_fluid_solve(WindowLoop& loop, Exchange& x);
  void check_and_record(WindowLoop& loop, const Exchange& x);
  void end_window(WindowLoop& loop, Exchange& x);

  /// Hub::receive, with a poll interrupted by a signal (EINTR) taken as "nothing yet".
  std::optional<Hub::Incoming> receive(int milliseconds);
  /// The next message that needs an answer (HELLO and ERROR are dealt with inside); with
  /// `take_pending`, one put aside earlier comes first.
  Hub::Incoming next_message(bool take_pending = true);
  void check_health();
  /// Says each participant's new warning lines (from its log) on cosim's stderr; with
  /// `now` false at most every quarter second (the log is read from where it was left).
  void relay_warnings(bool now);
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
  ConservationChecks checks_;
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
  std::chrono::steady_clock::time_point last_relay_{};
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

} // namespace coupler::cosim
