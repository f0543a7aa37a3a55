// The exchange windows of a run (DESIGN.md §2): each window's POROSITY forwarded to the fluid
// model(s), their PRESSURE to the DEM, the conservation checks, the record and the cost of
// coupling.
#include "coupling_run_internal.hpp"

#include "coupler/clock.hpp"
#include "coupler/cosim/interval_guide.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>

namespace coupler::cosim {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string cost_summary(const RunSummary& s, bool dem_timed, bool fluid_timed) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "fluid: %lld solves, %lld skipped (reused the last solution)\n",
                static_cast<long long>(s.fluid_solves), static_cast<long long>(s.fluid_skipped));
  std::string out = buf;
  const WindowTiming& t = s.seconds;
  if (s.timed_windows == 0 || !(t.wall > 0.0)) {
    return out + "cost of coupling: no timed window";
  }
  const auto pct = [&](double v, bool known) {
    if (!known) {
      return std::string("n/a");
    }
    char b[32];
    std::snprintf(b, sizeof b, "%.1f %%", 100.0 * v / t.wall);
    return std::string(b);
  };
  if (s.scheme == "pipelined") {
    // The map, transport and fluid run beside the DEM: what they cost the run is the DEM's
    // hand-over and its wait; their own seconds are shown as shares of the wall for scale.
    std::snprintf(buf, sizeof buf,
                  "cost of coupling (pipelined, %lld windows, wall %.3f s): DEM %s, hand-over %s, "
                  "waiting for the force %s; beside the DEM: mapping %s, fluid %s, transport "
                  "%s%s",
                  static_cast<long long>(s.timed_windows), t.wall, pct(t.dem, dem_timed).c_str(),
                  pct(t.handoff, dem_timed).c_str(), pct(t.wait, dem_timed).c_str(),
                  pct(t.map, dem_timed).c_str(), pct(t.fluid, fluid_timed).c_str(),
                  pct(t.transport, dem_timed && fluid_timed).c_str(),
                  dem_timed && fluid_timed ? "" : " (a participant did not report its seconds)");
    out += buf;
    // Waiting most of the time means the windows are shorter than an exchange: the thread's
    // hand-over then only adds to what staggered costs.
    if (dem_timed && t.wait > 0.25 * t.wall) {
      out += "\nthe DEM waited for its exchanges for most of the run: a window is shorter than "
             "an exchange (map, transport, fluid and any shadow), so staggered or a "
             "longer window (coupling.exchange_every) costs less here";
    }
    return out;
  }
  std::snprintf(buf, sizeof buf,
                "cost of coupling (%lld windows, wall %.3f s): DEM %s, fluid %s, mapping %s, "
                "transport %s%s",
                static_cast<long long>(s.timed_windows), t.wall, pct(t.dem, dem_timed).c_str(),
                pct(t.fluid, fluid_timed).c_str(), pct(t.map, dem_timed).c_str(),
                pct(t.transport, dem_timed && fluid_timed).c_str(),
                dem_timed && fluid_timed ? "" : " (a participant did not report its seconds)");
  out += buf;
  // The DEM waited through every exchange: when those are a large share of the run and shorter
  // than the DEM's own windows, pipelining would run them beside the steps (bench/coupling_cost:
  // 28 % of a 1e4-grain run at exchange_every = 10, 1.7 % pipelined).
  const double exchange = t.map + t.transport + t.fluid;
  if (dem_timed && fluid_timed && exchange > 0.2 * t.wall && exchange < t.dem) {
    std::snprintf(buf, sizeof buf,
                  "\nthe DEM waited %.0f %% of the run for its exchanges, each shorter than a DEM "
                  "window: coupling.scheme = \"pipelined\" runs them beside the steps, on a core "
                  "the DEM leaves free (its fluid force then lags one more window, "
                  "docs/COUPLING.md)",
                  100.0 * exchange / t.wall);
    out += buf;
  }
  return out;
}

/// What the windows carry from one to the next.
struct CouplingRun::WindowLoop {
  bool has_shadow = false;
  std::size_t n_tri = 0, n_nodes = 0, n_tags = 0;
  /// The last exchange's fields (action_reaction compares the force with them).
  std::optional<PorosityData> prev_porosity;
  std::optional<PressureData> prev_pressure;
  /// A checkpoint after exchange k: its folder, marked complete once the DEM's next POROSITY
  /// shows it has written its state (the fluid wrote before answering).
  fs::path checkpoint_pending;
  /// Cost of coupling: window k runs from taking POROSITY(k) to POROSITY(k+1) arriving (one
  /// put aside while a shadow answers keeps its arrival time).
  std::map<std::int64_t, Clock::time_point> arrived_early;
  Clock::time_point window_start = Clock::now();
  double fluid_seconds = 0.0; ///< s, the primary's compute for the window being exchanged
  /// cosim's side of the window being exchanged (the split of transport, PROTOCOL.md Appendix A),
  /// s: its work before forwarding, the fluid's round trip less its compute, when PRESSURE went to
  /// the DEM (steady clock) and the checks and record after that.
  double cosim_before = 0.0, fluid_round = WindowTiming::nan(), cosim_after = 0.0;
  Clock::time_point pressure_forwarded{};
  RunSummary summary;
  bool pipelined = false;
  bool dem_timed = true, fluid_timed = true; ///< every window reported its seconds
  IntervalGuide guide{0};
};

/// One window's exchange as it goes.
struct CouplingRun::Exchange {
  std::int64_t k = 0;
  Hub::Incoming in; ///< the DEM's POROSITY(k), as forwarded
  Clock::time_point arrived, porosity_forwarded{};
  double last_cosim_before = 0.0; ///< window k-1's, timed once POROSITY(k) is here
  fs::path checkpoint_now;        ///< a checkpoint after this exchange, if one is due
  PorosityData porosity;
  std::map<std::string, double> dem_stats; ///< stats.* of the DEM (its compute seconds)
  std::optional<PressureData> pressure, shadow;
  int fluid_solved = -1; ///< 1 solved, 0 reused the last solution, -1 no PRESSURE
};

// 3. The staggered windows: POROSITY(k) -> fluid(s) -> PRESSURE(k) -> DEM, then the final
//    POROSITY(N). Each window: take_porosity -> time_window -> collect_pressures ->
//    count_fluid_solve -> check_and_record -> end_window.
void CouplingRun::exchange_windows() {
  WindowLoop loop = start_windows();
  for (std::int64_t k = plan_.first_window; k <= plan_.windows; ++k) {
    window_ = k;
    Exchange x;
    x.k = k;
    take_porosity(loop, x);
    time_window(loop, x);
    if (k < plan_.windows) {
      collect_pressures(loop, x);
    }
    count_fluid_solve(loop, x);
    check_and_record(loop, x);
    end_window(loop, x);
  }
  progress_->clear();
  relay_warnings(true); // before the summary, which ends the run's lines
  recorder_->write_summary(loop.summary);
  // On stderr with cosim's other messages: stdout holds the window lines only.
  std::string lines = cost_summary(loop.summary, loop.dem_timed, loop.fluid_timed);
  for (std::size_t pos = 0; pos < lines.size();) {
    const std::size_t end = std::min(lines.find('\n', pos), lines.size());
    say(lines.substr(pos, end - pos));
    pos = end + 1;
  }
}

CouplingRun::WindowLoop CouplingRun::start_windows() {
  WindowLoop loop;
  loop.has_shadow = peers_.count("shadow") != 0;
  loop.n_tri = mesh_->n_triangles();
  loop.n_nodes = mesh_->n_nodes();
  loop.n_tags = mesh_->n_tags();
  if (!plan_.restart.empty()) { // the checkpoint's exchange, for action_reaction at its next
    try {
      loop.prev_porosity = read_porosity_message(
          read_message_file((plan_.restart / "cosim_porosity.msg").string()), loop.n_tri);
      loop.prev_pressure =
          read_pressure_message(read_message_file((plan_.restart / "cosim_pressure.msg").string()),
                                loop.n_nodes, loop.n_tags);
    } catch (const std::exception& e) {
      throw Stop{kExitInternalError, "--restart " + plan_.restart.string() + ": " + e.what(),
                 "error"};
    }
    say("restarting from " + plan_.restart.string() + " at window " +
        std::to_string(plan_.first_window));
  }
  loop.pipelined = plan_.scheme == "pipelined";
  loop.summary.scheme = plan_.scheme;
  auto& s = loop.summary.seconds;
  if (loop.pipelined) {
    s.handoff = s.wait = 0.0;
  }
  s.dem_io = s.cosim_before = s.fluid_outside = 0.0;
  s.hop_to_dem = s.hop_from_dem = s.rest = 0.0;
  s.cosim_after = 0.0;
  loop.guide = IntervalGuide(plan_.auto_interval ? 0 : plan_.exchange_every);
  return loop;
}

bool CouplingRun::checkpoint_due(std::int64_t k) {
  if (k >= plan_.windows || k <= plan_.first_window) {
    return false;
  }
  const bool scheduled = plan_.checkpoint_every > 0 && k % plan_.checkpoint_every == 0;
  const bool asked = signals_ && signals_->take_checkpoint_request();
  return scheduled || asked;
}

// POROSITY(k) from the DEM: checked for its place in the run, forwarded to the fluid model(s)
// first and decoded after (the fluid computes while cosim checks; a bad POROSITY still ends the
// run before cosim reads any answer to it).
void CouplingRun::take_porosity(WindowLoop& loop, Exchange& x) {
  const std::int64_t k = x.k;
  x.in = next_message();
  const auto early = loop.arrived_early.find(k);
  x.arrived = early != loop.arrived_early.end() ? early->second : Clock::now();
  Message& m = x.in.message;
  if (x.in.peer != "dem" || m.type != MessageType::Porosity || m.window != k) {
    unexpected(x.in, "POROSITY(" + std::to_string(k) + ") from 'dem'");
  }
  // The run's last state says so (final=1). With exchange_every = "auto" it is the one way
  // cosim learns the number of windows; with a fixed interval it must be window N.
  const bool final_state = m.has("final") && m.get("final") == "1";
  if (plan_.auto_interval) {
    if (final_state) {
      plan_.windows = k;
    } else if (k >= plan_.windows) {
      throw Stop{kExitParticipantFailure,
                 label("dem") + " sent POROSITY(" + std::to_string(k) + ") without final=1: " +
                     "more windows than coupling.auto.steps / coupling.auto.min allow",
                 "error"};
    }
  } else if (final_state && k != plan_.windows) {
    throw Stop{kExitParticipantFailure,
               label("dem") + " sent its final state at window " + std::to_string(k) + " of " +
                   std::to_string(plan_.windows),
               "error"};
  }
  x.last_cosim_before = loop.cosim_before;
  if (!loop.checkpoint_pending.empty()) { // the DEM wrote its state before this POROSITY
    std::ofstream(loop.checkpoint_pending / "complete") << "window " << (k - 1) << "\n";
    say("checkpoint after window " + std::to_string(k - 1) + " in " +
        loop.checkpoint_pending.string());
    loop.checkpoint_pending.clear();
  }
  if (checkpoint_due(k)) {
    x.checkpoint_now = checkpoint_dir(plan_.out_dir, k);
    fs::create_directories(x.checkpoint_now);
    m.set("checkpoint", x.checkpoint_now.string());
  }
  // The forwarding times are taken as the sends start: a receiver may stamp its arrival before
  // the send returns here.
  if (k < plan_.windows) {
    x.porosity_forwarded = Clock::now();
    loop.cosim_before = std::chrono::duration<double>(x.porosity_forwarded - x.arrived).count();
    hub_->send("fluid", m);
    if (loop.has_shadow) {
      hub_->send("shadow", m);
    }
  }
  try {
    x.porosity = read_porosity_message(m, loop.n_tri);
  } catch (const ProtocolError& e) {
    reject(x.in, e, "POROSITY");
  }
  for (const std::string& line : loop.guide.porosity(m)) {
    say(line);
  }
  for (const auto& [key, text] : m.fields) {
    if (key.rfind("stats.", 0) == 0) {
      try {
        const double v = m.get_f64(key);
        if (std::isfinite(v)) {
          x.dem_stats[key] = v;
        }
      } catch (const std::exception&) {
      }
    }
  }
}

// The cost of window k-1, now that POROSITY(k) has arrived (PROTOCOL.md Appendix A).
void CouplingRun::time_window(WindowLoop& loop, const Exchange& x) {
  if (x.k == plan_.first_window) {
    loop.window_start = x.arrived; // as every later window: from taking POROSITY(k)
    return;
  }
  WindowTiming t;
  t.wall = std::chrono::duration<double>(x.arrived - loop.window_start).count();
  const auto dem_s = x.dem_stats.find("stats.dem_seconds");
  const auto map_s = x.dem_stats.find("stats.map_seconds");
  loop.dem_timed = loop.dem_timed && dem_s != x.dem_stats.end() && map_s != x.dem_stats.end();
  t.dem = dem_s != x.dem_stats.end() ? dem_s->second : 0.0;
  t.map = map_s != x.dem_stats.end() ? map_s->second : 0.0;
  t.fluid = loop.fluid_seconds;
  // The split of transport. The hops compare the DEM's steady clock with cosim's: the same
  // clock on one host; a figure outside [0, wall] (another host) is not a hop and stays NaN.
  const auto stat = [&](const char* key) {
    const auto it = x.dem_stats.find(key);
    return it != x.dem_stats.end() ? it->second : WindowTiming::nan();
  };
  const auto hop = [&](double v) { return v >= 0.0 && v <= t.wall ? v : WindowTiming::nan(); };
  t.dem_io = stat("stats.decode_seconds") + stat("stats.bookkeeping_seconds");
  t.cosim_before = x.last_cosim_before;
  t.fluid_outside = loop.fluid_round - loop.fluid_seconds;
  t.hop_to_dem = hop(stat("stats.pressure_at") - clock_seconds(loop.pressure_forwarded));
  t.hop_from_dem = hop(clock_seconds(x.arrived) - stat("stats.sent_at"));
  const double parts = t.dem_io + t.cosim_before + t.fluid_outside + t.hop_to_dem + t.hop_from_dem;
  if (loop.pipelined) {
    // Beside the DEM: transport is what its parts add up to; the DEM's path is its steps, its
    // side of the hand-over and its wait for a force.
    t.transport = parts;
    t.handoff = stat("stats.handoff_seconds");
    t.wait = stat("stats.wait_seconds");
    loop.dem_timed = loop.dem_timed && std::isfinite(t.handoff) && std::isfinite(t.wait);
  } else {
    t.transport = t.wall - t.dem - t.map - t.fluid;
    t.rest = t.transport - parts;
  }
  t.cosim_after = loop.cosim_after;
  recorder_->record_timing(x.k - 1, t);
  loop.summary.seconds += t;
  ++loop.summary.timed_windows;
  loop.window_start = x.arrived;
}

// PRESSURE(k) from the fluid (forwarded to the DEM at once) and from the shadow, if any; a DEM
// a window ahead of the shadow has its next POROSITY put aside.
void CouplingRun::collect_pressures(WindowLoop& loop, Exchange& x) {
  const std::int64_t k = x.k;
  while (!x.pressure || (loop.has_shadow && !x.shadow)) {
    auto reply = next_message(false);
    if (x.pressure && reply.peer == "dem" && reply.message.type == MessageType::Porosity &&
        reply.message.window == k + 1) {
      loop.arrived_early[k + 1] = Clock::now();
      pending_.push_back(std::move(reply));
      continue;
    }
    const bool is_pressure =
        reply.message.type == MessageType::Pressure && reply.message.window == k;
    const Clock::time_point reply_arrived = Clock::now();
    auto& slot = reply.peer == "fluid" ? x.pressure : x.shadow;
    if (!is_pressure || (reply.peer != "fluid" && reply.peer != "shadow") || slot) {
      unexpected(reply, "PRESSURE(" + std::to_string(k) + ") from the fluid model(s)");
    }
    if (reply.peer == "fluid") {
      // The DEM goes on while cosim checks and records; a bad PRESSURE still ends the run
      // (below) before the DEM's next POROSITY is taken.
      loop.pressure_forwarded = Clock::now();
      if (!x.checkpoint_now.empty()) {
        Message to_dem = reply.message;
        to_dem.set("checkpoint", x.checkpoint_now.string());
        hub_->send("dem", to_dem);
      } else {
        hub_->send("dem", reply.message);
      }
      loop.fluid_round =
          std::chrono::duration<double>(reply_arrived - x.porosity_forwarded).count();
      loop.cosim_before +=
          std::chrono::duration<double>(loop.pressure_forwarded - reply_arrived).count();
    }
    try {
      slot = read_pressure_message(reply.message, loop.n_nodes, loop.n_tags);
    } catch (const ProtocolError& e) {
      reject(reply, e, "PRESSURE");
    }
    if (reply.peer == "fluid") {
      for (const std::string& line : loop.guide.pressure(reply.message)) {
        say(line);
      }
    }
    if (!x.checkpoint_now.empty() && reply.peer == "fluid") { // cosim's part: this exchange
      write_message_file((x.checkpoint_now / "cosim_pressure.msg").string(), reply.message);
    }
  }
}

// Whether the fluid solved or reused its last solution, and what its compute cost.
void CouplingRun::count_fluid_solve(WindowLoop& loop, Exchange& x) {
  if (!x.pressure) {
    return;
  }
  const auto& st = x.pressure->stats;
  const auto reused = st.find("reused_solution");
  x.fluid_solved = reused != st.end() && reused->second != 0.0 ? 0 : 1;
  (x.fluid_solved ? loop.summary.fluid_solves : loop.summary.fluid_skipped) += 1;
  // A reused solution cost nothing; its stats repeat the last solve's seconds.
  const auto total = st.find("total_seconds");
  const auto solve = st.find("solve_seconds");
  loop.fluid_timed = loop.fluid_timed && (total != st.end() || solve != st.end());
  loop.fluid_seconds = x.fluid_solved == 0 ? 0.0
                       : total != st.end() ? total->second
                       : solve != st.end() ? solve->second
                                           : 0.0;
}

// The conservation checks of the window, its row of the record, its line and the progress; a
// failed fail-check (or one that lapsed) ends the run.
void CouplingRun::check_and_record(WindowLoop& loop, const Exchange& x) {
  const std::int64_t k = x.k;
  const double time = x.in.message.time;
  WindowState w;
  w.window = k;
  w.mesh = &*mesh_;
  w.areas = &areas_;
  w.porosity = &x.porosity;
  w.pressure = x.pressure ? &*x.pressure : nullptr;
  w.shadow = x.shadow ? &*x.shadow : nullptr;
  w.previous_porosity = loop.prev_porosity ? &*loop.prev_porosity : nullptr;
  w.previous_pressure = loop.prev_pressure ? &*loop.prev_pressure : nullptr;
  w.fluid_force = peers_.at("dem")->fluid_force;
  w.seepage_porosity_limit = peers_.at("dem")->seepage_porosity_limit;
  const auto results = checks_.evaluate(w);

  WindowRecord rec;
  rec.window = k;
  rec.time = time;
  rec.porosity = &x.porosity;
  rec.pressure = w.pressure;
  rec.shadow = w.shadow;
  rec.checks = &results;
  rec.fluid_solved = x.fluid_solved;
  for (const auto& [key, v] : x.porosity.totals) {
    rec.fields["dem"]["totals." + key] = v;
  }
  if (x.porosity.steps > 0) { // the length of the window this state ends
    rec.fields["dem"]["steps"] = static_cast<double>(x.porosity.steps);
  }
  for (const auto& [key, v] : x.dem_stats) {
    rec.fields["dem"][key] = v;
  }
  if (x.pressure) {
    for (const auto& [key, v] : x.pressure->stats) {
      rec.fields["fluid"]["stats." + key] = v;
    }
  }
  if (x.shadow) {
    for (const auto& [key, v] : x.shadow->stats) {
      rec.fields["shadow"]["stats." + key] = v;
    }
  }
  recorder_->record(rec);
  for (const auto& warning : recorder_->take_warnings()) {
    say(warning);
  }

  bool loud = false;
  for (const auto& r : results) {
    loud = loud || r.status == CheckStatus::Warn || r.status == CheckStatus::Fail;
  }
  if (!options_.quiet || loud) {
    if (progress_) {
      progress_->clear();
    }
    std::string line = ConservationChecks::summary(k, time, results);
    if (x.fluid_solved >= 0) {
      line += x.fluid_solved ? "  fluid solved" : "  fluid skipped";
    }
    std::fprintf(stdout, "%s\n", line.c_str());
    std::fflush(stdout);
  }
  if (plan_.auto_interval) {
    steps_done_ += x.porosity.steps;
    progress_->update(std::min(steps_done_, plan_.auto_interval->steps), time);
  } else {
    progress_->update(std::min(k + 1, plan_.windows), time);
  }
  // A fail check that was evaluated and now cannot be is an error, not a silent pass (the
  // final window has no PRESSURE: the checks that need one are n/a there by design).
  for (const auto& r : results) {
    if (r.status == CheckStatus::Ok || r.status == CheckStatus::Warn ||
        r.status == CheckStatus::Fail) {
      evaluated_checks_.insert(r.name);
      continue;
    }
    if (r.status != CheckStatus::NotAvailable || !evaluated_checks_.count(r.name) ||
        checks_.setting(r.name).action != CheckAction::Fail ||
        (k == plan_.windows && ConservationChecks::needs_pressure(r.name))) {
      continue;
    }
    throw Stop{kExitCheckFailure,
               "conservation check '" + r.name + "' (action = fail) was evaluated in earlier " +
                   "windows and is n/a in window " + std::to_string(k) + ": " + r.note +
                   "; a fail check must stay meaningful (set [checks." + r.name +
                   "] action = \"warn\" to let it lapse)",
               "error"};
  }
  if (const CheckResult* f = ConservationChecks::first_failure(results)) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "conservation check '%s' failed in window %lld: relative error %.3e > tolerance "
                  "%.3e (value %.17g, reference %.17g)",
                  f->name.c_str(), static_cast<long long>(k), f->rel_error,
                  checks_.setting(f->name).tolerance, f->value, f->reference);
    throw Stop{kExitCheckFailure, buf, "error"};
  }
}

// cosim's part of a checkpoint, and this exchange kept for the next window's checks.
void CouplingRun::end_window(WindowLoop& loop, Exchange& x) {
  if (!x.checkpoint_now.empty()) {
    write_message_file((x.checkpoint_now / "cosim_porosity.msg").string(), x.in.message);
    fs::copy_file(plan_.case_file, x.checkpoint_now / "case.toml",
                  fs::copy_options::overwrite_existing);
    loop.checkpoint_pending = x.checkpoint_now;
  }
  loop.prev_porosity = std::move(x.porosity);
  loop.prev_pressure = std::move(x.pressure);
  loop.cosim_after = seconds_since(loop.pressure_forwarded);
}

} // namespace coupler::cosim
