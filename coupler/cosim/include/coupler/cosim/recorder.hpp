#pragma once
/// The coupling record: coupling.h5 (HDF5, SWMR) and coupling.xdmf beside it. Every dataset is
/// created when the mesh is known, before the first window, then the file switches to SWMR
/// writing and is flushed after each window, so a run killed at any point (cosim included)
/// leaves a file that opens with every completed window. docs/OUTPUT.md has the layout.

#include "coupler/cosim/conservation_checks.hpp"
#include "coupler/coupling_mesh.hpp"

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace coupler::cosim {

/// One participant as the record describes it.
struct ParticipantInfo {
  std::string name; ///< "dem", "fluid", "shadow"
  std::string role; ///< "dem" or "fluid"
  std::string program;
  std::int64_t pid = 0;
  std::string capabilities;
};

/// Run-level facts stored as attributes of the root group.
struct RunInfo {
  std::string case_name;
  std::string case_file;
  std::string run_id;
  std::int64_t windows = 0; ///< N: rows 0..N-1 are exchange windows, row N the final state
  std::int64_t exchange_every = 0;
  std::string scheme = "staggered"; ///< coupling.scheme
  std::string endpoint;             ///< where cosim listened (tcp with its real port)
  bool curve = false;               ///< CURVE keys (coupling.keys) on
  std::vector<ParticipantInfo> participants;
};

/// What one row of the record holds. pressure/shadow are null for the final state N.
struct WindowRecord {
  std::int64_t window = 0;
  double time = 0.0; ///< s
  const PorosityData* porosity = nullptr;
  const PressureData* pressure = nullptr;
  const PressureData* shadow = nullptr;
  std::map<std::string, std::map<std::string, double>> fields; ///< participant -> key -> figure
  const std::vector<CheckResult>* checks = nullptr;
  /// The primary fluid: 1 solved this window, 0 reused its last solution (stats.reused_solution,
  /// flow.update = once | on_change), -1 no PRESSURE (the final state).
  int fluid_solved = -1;
};

/// Where the wall time of one window went, s: window k runs from cosim taking POROSITY(k) to
/// POROSITY(k+1) arriving. dem, fluid and map are the participants' own compute seconds (POROSITY
/// stats.dem_seconds, stats.map_seconds; PRESSURE stats.total_seconds, 0 for a reused solution);
/// transport is the rest: messages, copies, cosim's checks when they hold anything up.
struct WindowTiming {
  double wall = 0.0, dem = 0.0, fluid = 0.0, map = 0.0, transport = 0.0;
  /// The split of transport (PROTOCOL.md Appendix A), s; NaN when a participant did not report the
  /// figure it needs. dem_io: the DEM's PRESSURE decode, per-window figures and message build;
  /// cosim_before: cosim's work between taking a message and forwarding it (POROSITY and
  /// PRESSURE); fluid_outside: PRESSURE arrived - POROSITY forwarded - the fluid's
  /// total_seconds (its decode/encode and the two hops through it); hop_to_dem: PRESSURE
  /// forwarded to it coming out of the DEM's Link; hop_from_dem: POROSITY(k+1) sent to cosim
  /// taking it; rest: transport less all of these (the DEM's untimed work). cosim_after (checks
  /// and record, beside the DEM's window) is not part of transport unless it holds up the next
  /// POROSITY, which then shows in hop_from_dem.
  double dem_io = nan(), cosim_before = nan(), fluid_outside = nan(), hop_to_dem = nan(),
         hop_from_dem = nan(), rest = nan(), cosim_after = nan();
  /// coupling.scheme = "pipelined" only (NaN staggered), the DEM's own path, s: handoff = its
  /// side of the hand-over (the state copied for the map, the force put in place); wait = time
  /// it waited for a force not yet there (the part of map + transport + fluid it could not
  /// hide). dem + handoff + wait is the window's wall time less the DEM's untimed loop work.
  double handoff = nan(), wait = nan();
  static double nan() { return std::numeric_limits<double>::quiet_NaN(); }
  /// Adds every figure (a NaN stays NaN: a total that misses a window says so).
  WindowTiming& operator+=(const WindowTiming& t) {
    wall += t.wall, dem += t.dem, fluid += t.fluid, map += t.map, transport += t.transport;
    dem_io += t.dem_io, cosim_before += t.cosim_before, fluid_outside += t.fluid_outside;
    hop_to_dem += t.hop_to_dem, hop_from_dem += t.hop_from_dem, rest += t.rest;
    cosim_after += t.cosim_after;
    handoff += t.handoff, wait += t.wait;
    return *this;
  }
};

/// Run totals written when the record closes.
struct RunSummary {
  std::int64_t fluid_solves = 0, fluid_skipped = 0; ///< primary fluid, windows 0..N-1
  WindowTiming seconds;                             ///< summed over the timed windows
  std::int64_t timed_windows = 0;
  std::string scheme = "staggered"; ///< coupling.scheme
};

class Recorder {
public:
  /// Most named figures (totals.* / stats.*) one participant can add; more are dropped with a
  /// warning, because SWMR allows no new datasets once the windows are being written.
  static constexpr std::size_t kMaxFields = 64;

  /// Creates `h5_file` (truncating) and writes the mesh; the XDMF goes beside it with the
  /// same stem and suffix .xdmf. `shadow` adds the shadow pressure/flux datasets.
  Recorder(const std::filesystem::path& h5_file, const CouplingMesh& mesh, const RunInfo& info,
           const ConservationChecks& checks, bool shadow);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Appends one row to every dataset and flushes (with a flush interval: queues it, flushing
  /// once the interval has passed since the last flush); rewrites the XDMF (temp + rename) at a
  /// flush when 0.5 s have passed since the last rewrite (and at close()).
  /// Windows must come in order 0, 1, ...
  void record(const WindowRecord& w);
  /// Seconds between flushes of queued rows; 0 (the default) writes and flushes every row.
  /// cosim uses 1 s: one HDF5 write per dataset per second instead of per window, and a file
  /// at most a second behind the run; close() (every way a run ends) writes the rest.
  void set_flush_interval(double seconds) { flush_interval_ = seconds; }
  /// Writes the queued rows and flushes the file now / when the interval has passed.
  void flush();
  void flush_if_due();
  /// Appends the timing of window `window` (0, 1, ... in order; known once POROSITY(k+1) came).
  void record_timing(std::int64_t window, const WindowTiming& t);
  /// Writes /summary (solve counts, summed seconds and shares); once, before close().
  void write_summary(const RunSummary& s);
  /// Writes /summary/peak_memory: each participant's peak resident memory, MiB, in the order of
  /// RunInfo::participants (its "columns"); NaN for one not given (an attached participant).
  void write_peak_memory(const std::map<std::string, double>& mib);
  /// Flushes and closes the file (the destructor does it too); later record() calls throw.
  void close();

  std::int64_t n_rows() const { return static_cast<std::int64_t>(times_.size()); }
  const std::filesystem::path& h5_file() const { return h5_file_; }
  const std::filesystem::path& xdmf_file() const { return xdmf_file_; }
  /// Warnings to print (dropped figures), emptied by the call.
  std::vector<std::string> take_warnings();

private:
  struct Impl;
  void write_xdmf() const;

  std::filesystem::path h5_file_, xdmf_file_;
  std::size_t n_nodes_, n_triangles_, n_tags_;
  bool shadow_;
  std::vector<double> times_;
  std::vector<bool> has_pressure_;
  std::chrono::steady_clock::time_point xdmf_time_;    ///< last XDMF rewrite during the run
  std::chrono::steady_clock::duration xdmf_seconds_{}; ///< how long that rewrite took
  bool xdmf_written_ = false;
  double flush_interval_ = 0.0;                      ///< s
  std::chrono::steady_clock::time_point flush_time_; ///< last flush
  /// No flush yet: the first row is written at once. Not `flush_time_` at its epoch: the steady
  /// clock counts from the boot, so that would hold only on a machine up for longer than the
  /// interval.
  bool never_flushed_ = true;
  std::size_t flushed_rows_ = 0;                     ///< window rows the file holds
  std::size_t timing_rows_ = 0, timing_flushed_ = 0; ///< /timing rows queued, written
  std::unique_ptr<Impl> impl_;
};

} // namespace coupler::cosim
