#include "coupler/cosim/coupling_run.hpp"
#include "coupler/cosim/interval_guide.hpp"

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <zmq.hpp>

namespace coupler::cosim {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}

std::string opt_string(const Case& c, const std::string& key, const std::string& fallback) {
  return c.has(key) ? c.get_string(key) : fallback;
}

std::string fluid_program_for(const std::string& model) {
  if (model == "fenicsx")
    return "flow_fenicsx";
  if (model == "cpp" || model == "darcy_transient")
    return "flow_solver"; // both are flow_solver models
  throw std::runtime_error("fluid model '" + model +
                           "': expected one of cpp, fenicsx, darcy_transient");
}

std::string default_fluid_program(const Case& c) {
  return fluid_program_for(opt_string(c, "flow.model", "cpp"));
}

/// The arguments that make a fluid program run `model` whatever flow.model says.
std::vector<std::string> fluid_model_args(const std::string& model) {
  if (model == "fenicsx")
    return {};
  return {"--model", model};
}

std::string make_run_id() {
  std::random_device rd;
  const std::uint64_t v = (std::uint64_t{rd()} << 32) ^ rd();
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string join_command(const std::vector<std::string>& argv) {
  std::string s;
  for (const auto& a : argv) {
    if (!s.empty())
      s += ' ';
    const bool plain = !a.empty() && a.find_first_of(" \t'\"\\$`*?;&|<>()") == std::string::npos;
    if (plain) {
      s += a;
    } else {
      s += '\'';
      for (char ch : a)
        s += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
      s += '\'';
    }
  }
  return s;
}

Message control(MessageType t, const std::string& key, const std::string& value) {
  Message m(t, "cosim");
  m.set(key, value);
  return m;
}

Message error_to(const std::string& code, const std::string& text, std::int64_t window) {
  Message m(MessageType::Error, "cosim");
  m.set("code", code);
  std::string one_line = text;
  for (char& ch : one_line)
    if (ch == '\n')
      ch = ' ';
  m.set("text", one_line);
  m.window = window; // the header's window line; "window" is not a free field
  return m;
}

} // namespace

std::string cost_summary(const RunSummary& s, bool dem_timed, bool fluid_timed) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "fluid: %lld solves, %lld skipped (reused the last solution)\n",
                static_cast<long long>(s.fluid_solves), static_cast<long long>(s.fluid_skipped));
  std::string out = buf;
  const WindowTiming& t = s.seconds;
  if (s.timed_windows == 0 || !(t.wall > 0.0))
    return out + "cost of coupling: no timed window";
  const auto pct = [&](double v, bool known) {
    if (!known)
      return std::string("n/a");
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
    if (dem_timed && t.wait > 0.25 * t.wall)
      out += "\nthe DEM waited for its exchanges for most of the run: a window is shorter than "
             "an exchange (map, transport, fluid and any shadow), so staggered or a "
             "longer window (coupling.exchange_every) costs less here";
    return out;
  }
  std::snprintf(buf, sizeof buf,
                "cost of coupling (%lld windows, wall %.3f s): DEM %s, fluid %s, mapping %s, "
                "transport %s%s",
                static_cast<long long>(s.timed_windows), t.wall, pct(t.dem, dem_timed).c_str(),
                pct(t.fluid, fluid_timed).c_str(), pct(t.map, dem_timed).c_str(),
                pct(t.transport, dem_timed && fluid_timed).c_str(),
                dem_timed && fluid_timed ? "" : " (a participant did not report its seconds)");
  return out + buf;
}

struct CouplingRun::Stop {
  int code;
  std::string message;
  std::string bye_reason; ///< error | interrupted
};

struct CouplingRun::Peer {
  ParticipantPlan plan;
  std::unique_ptr<ChildProcess> child;
  bool welcomed = false;
  bool said_bye = false;
  std::int64_t pid = 0; ///< from HELLO
  std::string capabilities;
  std::string fluid_force; ///< HELLO's capability.fluid_force (the DEM's force model), if any
  /// HELLO's capability.seepage_porosity_limit (the seepage factor's limit), if any
  std::optional<double> seepage_porosity_limit;
};

RunPlan make_plan(const Case& c, const RunOptions& o) {
  RunPlan p;
  const std::string file = c.path().string();
  p.case_file = fs::absolute(c.path()).lexically_normal();
  p.case_name = c.get_string("case.name");
  if (c.is_string("coupling.exchange_every")) { // "auto" (the schema allows no other word)
    RunPlan::AutoInterval a;
    if (!c.has("coupling.auto.steps"))
      throw std::runtime_error(file + ": key 'coupling.auto.steps' is required with "
                                      "coupling.exchange_every = \"auto\" (the run's DEM steps)");
    a.steps = c.get_i64("coupling.auto.steps");
    a.min = c.get_i64("coupling.auto.min");
    a.max = c.get_i64("coupling.auto.max");
    a.displacement = c.get_f64("coupling.auto.displacement");
    a.force = c.get_f64("coupling.auto.force");
    if (a.max < a.min)
      throw std::runtime_error(file + ": key 'coupling.auto.max' = " + std::to_string(a.max) +
                               " is below coupling.auto.min = " + std::to_string(a.min));
    if (c.has("coupling.windows") || o.windows)
      throw std::runtime_error(file + ": coupling.windows (or --windows) with coupling."
                                      "exchange_every = \"auto\": the DEM chooses the windows; "
                                      "give the run's length as coupling.auto.steps");
    if (c.has("flow.model") && c.get_string("flow.model") == "darcy_transient")
      throw std::runtime_error(file +
                               ": coupling.exchange_every = \"auto\" with flow.model = "
                               "\"darcy_transient\": the transient model steps a fixed window; "
                               "give coupling.exchange_every an integer");
    // An upper bound: every window at least auto.min steps, plus the final state.
    p.windows = (a.steps + a.min - 1) / a.min;
    p.exchange_every = 0;
    p.auto_interval = a;
  } else {
    p.windows = o.windows ? *o.windows : c.get_i64("coupling.windows");
    if (p.windows < 1)
      throw std::runtime_error("--windows: expected an integer >= 1, got " +
                               std::to_string(p.windows));
    p.exchange_every = c.has("coupling.exchange_every") ? c.get_i64("coupling.exchange_every") : 10;
  }
  p.scheme = opt_string(c, "coupling.scheme", "staggered");
  if (c.has("coupling.heartbeat_interval"))
    p.heartbeat_interval = c.get_f64("coupling.heartbeat_interval");
  if (c.has("coupling.peer_timeout"))
    p.peer_timeout = c.get_f64("coupling.peer_timeout");
  if (c.has("coupling.startup_timeout"))
    p.startup_timeout = c.get_f64("coupling.startup_timeout");
  if (c.has("coupling.attach_timeout"))
    p.attach_timeout = c.get_f64("coupling.attach_timeout");
  if (c.has("coupling.checkpoint_every"))
    p.checkpoint_every = c.get_i64("coupling.checkpoint_every");
  if (o.restart) {
    p.restart = fs::absolute(*o.restart).lexically_normal();
    if (p.restart.filename().empty()) // a trailing slash
      p.restart = p.restart.parent_path();
    p.first_window = checkpoint_window(p.restart) + 1;
    if (p.first_window > p.windows)
      throw std::runtime_error("--restart " + p.restart.string() + ": the checkpoint is after " +
                               "window " + std::to_string(p.first_window - 1) + " of a run of " +
                               std::to_string(p.windows) + " windows: nothing is left to run");
  }
  if ((p.checkpoint_every > 0 || o.restart) && p.auto_interval)
    throw std::runtime_error(file + ": checkpoints need a fixed coupling.exchange_every (the "
                                    "\"auto\" schedule is not kept in a checkpoint)");
  if ((p.checkpoint_every > 0 || o.restart) && p.scheme == "pipelined")
    throw std::runtime_error(file + ": checkpoints need coupling.scheme = \"staggered\" (a "
                                    "pipelined DEM has a window in flight at every boundary)");

  if (o.out_dir) {
    p.out_dir = fs::absolute(*o.out_dir);
  } else {
    const std::string dir = opt_string(c, "output.dir", "");
    // The default follows the Makefile (out/<case> below where cosim runs); a dir the case
    // names is, like every path in a case, relative to the case file.
    p.out_dir = dir.empty() ? fs::absolute(fs::path("out") / p.case_name) : c.resolve(dir);
  }
  p.out_dir = p.out_dir.lexically_normal();
  if (!p.restart.empty() && p.out_dir == p.restart.parent_path().parent_path())
    throw std::runtime_error("--restart " + p.restart.string() + " into its own run folder " +
                             p.out_dir.string() +
                             " would overwrite that run's records: give a "
                             "new --out");

  const std::string transport = opt_string(c, "coupling.transport", "ipc");
  if (transport == "tcp") {
    const std::string address = opt_string(c, "coupling.address", "127.0.0.1");
    const std::int64_t port = c.has("coupling.port") ? c.get_i64("coupling.port") : 0;
    p.endpoint = "tcp://" + address + ":" + std::to_string(port);
    const bool loopback = address == "localhost" || address == "::1" || address == "[::1]" ||
                          address.rfind("127.", 0) == 0;
    if (!loopback && !c.has("coupling.keys"))
      throw std::runtime_error(
          file + ": key 'coupling.address' = \"" + address +
          "\": a tcp port beyond loopback lets anyone who reaches it join or stop the run; " +
          "make keys with `cosim keys DIR` and set coupling.keys = \"DIR\"");
  } else {
    p.endpoint = ipc_endpoint_in(p.out_dir);
  }
  if (c.has("coupling.keys")) {
    p.keys = c.resolve(c.get_string("coupling.keys"));
  }

  const fs::path self_dir = self_exe_dir();
  struct Role {
    std::string name, role, fallback;
  };
  std::vector<Role> roles = {{"dem", "dem", "dem_solver"},
                             {"fluid", "fluid", default_fluid_program(c)}};
  const bool shadow = o.shadow_model || c.has("participants.shadow") ||
                      c.has("participants.shadow.program") || c.has("participants.shadow.args") ||
                      c.has("participants.shadow.attach");
  if (shadow)
    roles.push_back({"shadow", "fluid", ""});
  for (const auto& r : roles) {
    ParticipantPlan pp;
    pp.name = r.name;
    pp.role = r.role;
    const std::string base = "participants." + r.name + ".";
    // --fluid / --shadow name a model: its program and the switch that selects it replace
    // whatever the case gives that participant.
    const std::optional<std::string>& model = r.name == "fluid"    ? o.fluid_model
                                              : r.name == "shadow" ? o.shadow_model
                                                                   : std::nullopt;
    if (model) {
      try {
        pp.program_text = fluid_program_for(*model);
      } catch (const std::exception& e) {
        throw std::runtime_error(std::string(r.name == "fluid" ? "--fluid" : "--shadow") + ": " +
                                 e.what());
      }
      pp.args = fluid_model_args(*model);
    } else {
      pp.program_text = opt_string(c, base + "program", r.fallback);
      if (pp.program_text.empty())
        throw std::runtime_error(file + ": key '" + base + "program': a shadow fluid model must " +
                                 "name its program");
      if (c.has(base + "args"))
        pp.args = c.get_string_array(base + "args");
    }
    pp.attach = o.attach_all || (c.has(base + "attach") && c.get_bool(base + "attach"));
    try {
      pp.program = resolve_program(pp.program_text, c.dir(), self_dir);
    } catch (const std::exception& e) {
      if (!pp.attach) // a participant started by hand may live elsewhere
        throw std::runtime_error(file + ": key '" + base + "program': " + e.what());
    }
    p.participants.push_back(std::move(pp));
  }
  if (!p.keys.empty()) { // every participant must be able to join: its NAME.pub is there
    const std::string where =
        file + ": key 'coupling.keys' = \"" + c.get_string("coupling.keys") + "\": ";
    CurveSettings hub;
    try {
      hub = hub_curve_settings(p.keys);
    } catch (const std::exception& e) {
      throw std::runtime_error(where + e.what());
    }
    for (const auto& pp : p.participants) {
      bool found = false;
      for (const auto& [key, name] : hub.accepted)
        found = found || name == pp.name;
      if (!found)
        throw std::runtime_error(where + "no " + pp.name + ".pub in " + p.keys.string() +
                                 " for participant '" + pp.name + "' (make it with `cosim keys " +
                                 "DIR --names dem,fluid," + pp.name + "`)");
    }
  }
  return p;
}

std::vector<std::string> participant_command(const ParticipantPlan& p, const RunPlan& plan,
                                             const std::string& endpoint) {
  std::vector<std::string> argv{p.program.empty() ? p.program_text : p.program.string()};
  argv.insert(argv.end(), p.args.begin(), p.args.end());
  for (const std::string& s :
       {std::string("--cosim"), endpoint, std::string("--name"), p.name, std::string("--case"),
        plan.case_file.string(), std::string("--out"), plan.out_dir.string()})
    argv.push_back(s);
  if (!plan.restart.empty()) {
    argv.push_back("--restart");
    argv.push_back(plan.restart.string());
  }
  if (!plan.keys.empty()) { // the participant reads its own NAME.key and cosim.pub there
    argv.push_back("--keys");
    argv.push_back(plan.keys.string());
  }
  return argv;
}

fs::path checkpoint_dir(const fs::path& out_dir, std::int64_t window) {
  char name[32];
  std::snprintf(name, sizeof name, "%06lld", static_cast<long long>(window));
  return out_dir / "checkpoint" / name;
}

std::int64_t checkpoint_window(const fs::path& dir) {
  if (!fs::is_directory(dir))
    throw std::runtime_error("--restart " + dir.string() + ": no such checkpoint folder");
  if (!fs::exists(dir / "complete"))
    throw std::runtime_error("--restart " + dir.string() +
                             ": the checkpoint is incomplete (no "
                             "'complete' marker: the run stopped while it was written)");
  const Message m = read_message_file((dir / "cosim_porosity.msg").string());
  return m.window;
}

CouplingRun::CouplingRun(const Case& c, RunPlan plan, RunOptions options)
    : case_(c), plan_(std::move(plan)), options_(std::move(options)),
      ledger_(Ledger::from_case(c)) {}

CouplingRun::~CouplingRun() = default;

std::string CouplingRun::phase() const {
  if (shutting_down_)
    return "during shutdown";
  if (window_ < 0)
    return "during startup";
  if (window_ >= plan_.windows)
    return "in the final state (window " + std::to_string(window_) + ")";
  return "during window " + std::to_string(window_);
}

std::string CouplingRun::label(const std::string& name) const {
  const auto it = peers_.find(name);
  if (it == peers_.end())
    return "peer '" + name + "'";
  const Peer& p = *it->second;
  if (p.child)
    return p.child->label();
  return "participant '" + name + "' (attached" +
         (p.pid > 0 ? ", pid " + std::to_string(p.pid) : std::string()) + ")";
}

void CouplingRun::say(const std::string& line) const {
  if (progress_)
    progress_->clear();
  std::fprintf(stderr, "cosim: %s\n", line.c_str());
  std::fflush(stderr);
}

int CouplingRun::run() {
  int code = kExitOk;
  std::string reason = "done";
  try {
    signals_ = std::make_unique<SignalPipe>();
    start_participants();
    handshake();
    exchange_windows();
  } catch (const Stop& s) {
    say(s.message);
    code = s.code;
    reason = s.bye_reason;
  } catch (const std::exception& e) {
    say(std::string("internal error ") + phase() + ": " + e.what());
    code = kExitInternalError;
    reason = "error";
  }
  try {
    shut_down(reason, code != kExitOk);
  } catch (const Stop& s) {
    say(s.message);
    if (code == kExitOk)
      code = s.code;
  } catch (const std::exception& e) {
    say(std::string("during shutdown: ") + e.what());
    if (code == kExitOk)
      code = kExitInternalError;
  }
  if (recorder_) {
    try {
      recorder_->close();
    } catch (const std::exception& e) {
      say(e.what());
      if (code == kExitOk)
        code = kExitInternalError;
    }
  }
  if (code == kExitOk)
    say("done: " + std::to_string(plan_.windows) + " windows, record in " +
        (plan_.out_dir / "coupling.h5").string());
  if (endpoint_.rfind("ipc://", 0) == 0) {
    std::error_code ec;
    fs::remove(endpoint_.substr(6), ec);
  }
  return code;
}

// 1. Bind the hub, then start (or wait for) each participant.
void CouplingRun::start_participants() {
  std::error_code ec;
  fs::create_directories(plan_.out_dir, ec);
  if (ec)
    throw Stop{kExitInternalError,
               "cannot create the output folder " + plan_.out_dir.string() + ": " + ec.message(),
               "error"};
  TransportOptions t;
  t.heartbeat_interval = plan_.heartbeat_interval;
  t.peer_timeout = plan_.peer_timeout;
  try {
    if (!plan_.keys.empty())
      t.curve = hub_curve_settings(plan_.keys);
    hub_ = std::make_unique<Hub>(plan_.endpoint, t);
  } catch (const std::exception& e) {
    throw Stop{kExitInternalError, std::string("cannot listen: ") + e.what(), "error"};
  }
  endpoint_ = hub_->endpoint();
  run_id_ = make_run_id();

  bool any_attached = false;
  for (const auto& pp : plan_.participants) {
    auto peer = std::make_unique<Peer>();
    peer->plan = pp;
    const auto argv = participant_command(pp, plan_, endpoint_);
    if (pp.attach) {
      any_attached = true;
      say("waiting for participant '" + pp.name + "' at " + endpoint_ +
          (plan_.attach_timeout > 0.0
               ? " for up to " + seconds_text(plan_.attach_timeout) + " (coupling.attach_timeout)"
               : std::string(" (coupling.attach_timeout = 0: no limit)")) +
          "; start it with:\n  " + join_command(argv));
    } else {
      const std::vector<std::string> args(argv.begin() + 1, argv.end());
      try {
        peer->child = std::make_unique<ChildProcess>(pp.name, pp.program, args,
                                                     plan_.out_dir / (pp.name + ".log"));
      } catch (const std::exception& e) {
        throw Stop{kExitCaseError, e.what(), "error"};
      }
    }
    peers_[pp.name] = std::move(peer);
  }
  if (!any_attached) {
    startup_deadline_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(plan_.startup_timeout));
    startup_deadline_set_ = true;
  } else if (plan_.attach_timeout > 0.0) {
    // startup_timeout starts once everyone is here; until then this bounds the wait.
    attach_deadline_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(plan_.attach_timeout));
  }
}

// Everything that can end a run while cosim waits: a signal, a dead or silent participant,
// the startup deadline.
void CouplingRun::check_health() {
  if (const int sig = signals_->take()) {
    const bool term = sig == SIGTERM;
    throw Stop{term ? kExitTerminated : kExitInterrupted,
               std::string("interrupted by ") + (term ? "SIGTERM" : "SIGINT") + " " + phase(),
               "interrupted"};
  }
  for (auto& [name, p] : peers_) {
    if (p->child) {
      if (auto s = p->child->poll()) {
        std::string msg = p->child->label() + " " + s->describe() + " " + phase();
        // What it said before it went (an ERROR explains the exit) is likely still queued.
        while (auto in = receive(0))
          if (in->peer == name && in->message.type == MessageType::Error) {
            const Message& m = in->message;
            msg += " after sending ERROR " + (m.has("code") ? m.get("code") : "?") + ": " +
                   (m.has("text") ? m.get("text") : "");
            break;
          }
        const auto tail = p->child->log_tail(10);
        if (!tail.empty()) {
          msg += "\n  last lines of " + p->child->log_file().string() + ":";
          for (const auto& l : tail)
            msg += "\n    " + l;
        }
        throw Stop{kExitParticipantFailure, msg, "error"};
      }
    }
    if (p->welcomed) {
      const double quiet = hub_->silence(name);
      if (quiet > plan_.peer_timeout)
        throw Stop{kExitParticipantFailure,
                   label(name) + " sent nothing for " + seconds_text(quiet) + " (peer_timeout " +
                       seconds_text(plan_.peer_timeout) + ") " + phase(),
                   "error"};
    }
  }
  if (attach_deadline_ && !startup_deadline_set_ && Clock::now() > *attach_deadline_) {
    std::string missing;
    for (const auto& [name, p] : peers_)
      if (!p->welcomed)
        missing += (missing.empty() ? "" : ", ") + ("'" + name + "'");
    throw Stop{kExitParticipantFailure,
               "no HELLO from " + missing + " within " + seconds_text(plan_.attach_timeout) +
                   " (coupling.attach_timeout): start the attached participants with the "
                   "commands printed above, or raise coupling.attach_timeout (0 waits forever)",
               "error"};
  }
  if (startup_deadline_set_ && window_ < 0 && Clock::now() > startup_deadline_) {
    std::string missing;
    for (const auto& [name, p] : peers_)
      if (!p->welcomed)
        missing += (missing.empty() ? "" : ", ") + ("'" + name + "'");
    throw Stop{
        kExitParticipantFailure,
        "startup did not finish within " + seconds_text(plan_.startup_timeout) +
            " (startup_timeout): " +
            (missing.empty() ? std::string("no MESH / READY yet") : "no HELLO from " + missing),
        "error"};
  }
}

std::optional<Hub::Incoming> CouplingRun::receive(int milliseconds) {
  try {
    return hub_->receive(std::chrono::milliseconds(milliseconds));
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) // a signal arrived while polling: the caller looks at it next
      return std::nullopt;
    throw;
  }
}

Hub::Incoming CouplingRun::next_message(bool take_pending) {
  if (take_pending && !pending_.empty()) {
    auto in = std::move(pending_.front());
    pending_.pop_front();
    return in;
  }
  while (true) {
    check_health();
    auto in = receive(50);
    for (const std::string& r : hub_->take_refusals())
      say(r);
    if (!in) {
      if (recorder_) // the record stays at most a flush interval behind, even in a long wait
        recorder_->flush_if_due();
      continue;
    }
    if (in->message.type == MessageType::Hello) {
      on_hello(*in);
      continue;
    }
    const bool ours = peers_.count(in->peer) && peers_.at(in->peer)->welcomed;
    if (in->message.type == MessageType::Error) {
      // Garbage from a stranger (a connection that never said HELLO) must not end the run.
      if (!ours)
        continue;
      fail_peer_error(*in);
    }
    if (in->message.type == MessageType::Bye && ours)
      throw Stop{kExitParticipantFailure,
                 label(in->peer) + " said BYE" +
                     (in->message.has("reason") ? " (" + in->message.get("reason") + ")" : "") +
                     " " + phase(),
                 "error"};
    if (!ours) {
      // Not one of ours (or not introduced): refuse and carry on with the run. A BYE from a
      // connection that never said HELLO is refused like anything else: any local process
      // could otherwise end someone's run.
      try {
        hub_->send(in->peer, error_to("unexpected", "say HELLO first", -1));
      } catch (const std::exception&) {
      }
      continue;
    }
    return std::move(*in);
  }
}

void CouplingRun::fail_peer_error(const Hub::Incoming& in) {
  const Message& m = in.message;
  const std::string code = m.has("code") ? m.get("code") : "unknown";
  const std::string text = m.has("text") ? m.get("text") : "";
  const bool from_hub = m.has("source") && m.get("source") == "hub";
  std::string msg =
      label(in.peer) + (from_hub ? " sent a malformed message (" + code + ": " + text + ")"
                                 : " sent ERROR " + code + ": " + text);
  if (!from_hub && m.window >= 0)
    msg += " (its window " + std::to_string(m.window) + ")";
  throw Stop{kExitParticipantFailure, msg + " " + phase(), "error"};
}

void CouplingRun::unexpected(const Hub::Incoming& in, const std::string& waiting_for) {
  const std::string what =
      std::string(to_string(in.message.type)) + "(" + std::to_string(in.message.window) + ")";
  try {
    hub_->send(in.peer,
               error_to("unexpected", what + " while cosim waited for " + waiting_for, window_));
  } catch (const std::exception&) {
  }
  throw Stop{kExitParticipantFailure,
             label(in.peer) + " sent " + what + " while cosim waited for " + waiting_for + " " +
                 phase(),
             "error"};
}

void CouplingRun::reject(const Hub::Incoming& in, const ProtocolError& e, const std::string& what) {
  try {
    hub_->send(in.peer, error_to(e.code(), e.what(), window_));
  } catch (const std::exception&) {
  }
  throw Stop{kExitParticipantFailure,
             label(in.peer) + " sent a bad " + what + " (" + e.code() + ": " + e.what() + ") " +
                 phase(),
             "error"};
}

void CouplingRun::on_hello(const Hub::Incoming& in) {
  const Message& m = in.message;
  const std::string& name = in.peer;
  auto answer = [&](const std::string& code, const std::string& text) {
    try {
      hub_->send(name, error_to(code, text, -1));
    } catch (const std::exception&) {
    }
  };
  if (!name.empty() && name[0] == '#') { // the Hub could not bind a name already taken
    const std::string claimed = m.has("name") ? m.get("name") : m.sender;
    answer("duplicate_participant", "participant '" + claimed + "' is already connected");
    say("refused a second participant calling itself '" + claimed + "'");
    return;
  }
  const std::string version = m.has("protocol") ? m.get("protocol") : "?";
  const auto it = peers_.find(name);
  if (it == peers_.end()) {
    answer("unknown_participant", "this run has no participant named '" + name + "'");
    say("refused unknown participant '" + name + "'");
    hub_->forget(name);
    return;
  }
  Peer& p = *it->second;
  if (version != std::to_string(kProtocolVersion)) {
    answer("bad_version",
           "cosim speaks protocol " + std::to_string(kProtocolVersion) + ", HELLO says " + version);
    throw Stop{kExitParticipantFailure,
               label(name) + " speaks protocol version " + version + ", cosim speaks " +
                   std::to_string(kProtocolVersion),
               "error"};
  }
  const std::string role = m.has("role") ? m.get("role") : "";
  if (role != p.plan.role) {
    answer("unknown_participant", "participant '" + name + "' must have role '" + p.plan.role +
                                      "', HELLO says '" + role + "'");
    throw Stop{kExitParticipantFailure,
               label(name) + " said HELLO with role '" + role + "', expected '" + p.plan.role + "'",
               "error"};
  }
  if (p.welcomed) {
    answer("duplicate_participant", "participant '" + name + "' already said HELLO");
    return;
  }
  p.welcomed = true;
  if (m.has("pid")) {
    try {
      p.pid = m.get_i64("pid");
    } catch (const std::exception&) {
    }
  }
  p.capabilities = m.has("capabilities") ? m.get("capabilities") : "";
  p.fluid_force = m.has("capability.fluid_force") ? m.get("capability.fluid_force") : "";
  if (m.has("capability.seepage_porosity_limit"))
    p.seepage_porosity_limit = m.get_f64("capability.seepage_porosity_limit");
  if (plan_.checkpoint_every > 0 || !plan_.restart.empty()) {
    const std::string caps = "," + p.capabilities + ",";
    if (caps.find(",checkpoint,") == std::string::npos)
      throw Stop{kExitParticipantFailure,
                 label(name) + " cannot write or read checkpoints (no 'checkpoint' capability in "
                               "its HELLO): run without coupling.checkpoint_every and --restart",
                 "error"};
  }
  Message w(MessageType::Welcome, "cosim");
  if (!plan_.restart.empty())
    w.set("start_window", plan_.first_window);
  w.set("run_id", run_id_);
  w.set("windows", plan_.windows);
  if (plan_.auto_interval) {
    const RunPlan::AutoInterval& a = *plan_.auto_interval;
    w.set("exchange_every", std::string("auto"));
    w.set("auto.steps", a.steps);
    w.set("auto.min", a.min);
    w.set("auto.max", a.max);
    w.set("auto.displacement", a.displacement);
    w.set("auto.force", a.force);
  } else {
    w.set("exchange_every", plan_.exchange_every);
  }
  w.set("scheme", plan_.scheme);
  w.set("heartbeat_interval", plan_.heartbeat_interval);
  w.set("peer_timeout", plan_.peer_timeout);
  hub_->send(name, w);
  if (p.plan.attach)
    say(label(name) + " attached");
  if (name == "dem" && mesh_message_)
    hub_->send("dem", *mesh_message_);

  if (!startup_deadline_set_) {
    bool all = true;
    for (const auto& [n, q] : peers_)
      all = all && q->welcomed;
    if (all) { // with attached participants the clock starts once everyone is here
      startup_deadline_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(plan_.startup_timeout));
      startup_deadline_set_ = true;
    }
  }
}

// 2. HELLO/WELCOME with everyone, MESH from the fluid model(s), READY from the DEM.
void CouplingRun::handshake() {
  const bool has_shadow = peers_.count("shadow") != 0;
  std::optional<std::string> shadow_hash;
  bool ready = false;
  std::deque<Hub::Incoming> early; // POROSITY(0) may come before the shadow's MESH
  while (!ready || (has_shadow && !shadow_hash)) {
    auto in = next_message();
    const Message& m = in.message;
    if (m.type == MessageType::Mesh && (in.peer == "fluid" || in.peer == "shadow")) {
      CouplingMesh mesh;
      try {
        mesh = read_mesh_message(m);
      } catch (const ProtocolError& e) {
        reject(in, e, "MESH");
      }
      const std::string hash = mesh_hash_hex(mesh);
      if (in.peer == "fluid") {
        if (mesh_)
          unexpected(in, "READY from 'dem' (MESH was already received)");
        mesh_ = std::move(mesh);
        mesh_message_ = m;
        areas_ = mesh_->triangle_areas();
        if (peers_.at("dem")->welcomed)
          hub_->send("dem", *mesh_message_);
      } else {
        shadow_hash = hash;
      }
      if (mesh_ && shadow_hash && *shadow_hash != mesh_hash_hex(*mesh_)) {
        const std::string text = "the shadow's mesh hash " + *shadow_hash +
                                 " differs from the fluid's " + mesh_hash_hex(*mesh_);
        try {
          hub_->send("shadow", error_to("mesh_mismatch", text, -1));
        } catch (const std::exception&) {
        }
        throw Stop{kExitParticipantFailure, label("shadow") + ": " + text, "error"};
      }
    } else if (m.type == MessageType::Ready && in.peer == "dem" && mesh_ && !ready) {
      const std::string expected = mesh_hash_hex(*mesh_);
      const std::string got = m.has("hash") ? m.get("hash") : "(none)";
      if (got != expected) {
        const std::string text = "READY hash " + got + " does not match the mesh hash " + expected;
        try {
          hub_->send("dem", error_to("mesh_mismatch", text, -1));
        } catch (const std::exception&) {
        }
        throw Stop{kExitParticipantFailure, label("dem") + " refused: " + text, "error"};
      }
      ready = true;
    } else if (m.type == MessageType::Porosity && in.peer == "dem" && ready) {
      early.push_back(std::move(in));
    } else {
      unexpected(in, ready   ? "MESH from 'shadow'"
                     : mesh_ ? "READY from 'dem'"
                             : "MESH from 'fluid'");
    }
  }

  for (auto& in : early)
    pending_.push_back(std::move(in));

  RunInfo info;
  info.case_name = plan_.case_name;
  info.case_file = plan_.case_file.string();
  info.run_id = run_id_;
  info.windows = plan_.windows;
  info.exchange_every = plan_.exchange_every;
  info.scheme = plan_.scheme;
  info.endpoint = endpoint_;
  info.curve = !plan_.keys.empty();
  for (const auto& [name, p] : peers_)
    info.participants.push_back(
        {name, p->plan.role,
         p->plan.program.empty() ? p->plan.program_text : p->plan.program.string(),
         p->child ? p->child->pid() : p->pid, p->capabilities});
  try {
    recorder_ = std::make_unique<Recorder>(plan_.out_dir / "coupling.h5", *mesh_, info, ledger_,
                                           has_shadow);
    recorder_->set_flush_interval(1.0); // s: one HDF5 write per dataset a second, not a window
  } catch (const std::exception& e) {
    throw Stop{kExitInternalError, e.what(), "error"};
  }
  const bool show = options_.progress ? *options_.progress : Progress::stderr_is_terminal();
  progress_ = plan_.auto_interval
                  ? std::make_unique<Progress>(show, plan_.auto_interval->steps, stderr, "step")
                  : std::make_unique<Progress>(show, plan_.windows);
}

// 3. The staggered windows: POROSITY(k) -> fluid(s) -> PRESSURE(k) -> DEM, then the final
//    POROSITY(N).
void CouplingRun::exchange_windows() {
  const bool has_shadow = peers_.count("shadow") != 0;
  const std::size_t n_tri = mesh_->n_triangles(), n_nodes = mesh_->n_nodes(),
                    n_tags = mesh_->n_tags();
  std::optional<PorosityData> prev_porosity;
  std::optional<PressureData> prev_pressure;
  if (!plan_.restart.empty()) { // the checkpoint's exchange, for action_reaction at its next
    try {
      prev_porosity = read_porosity_message(
          read_message_file((plan_.restart / "cosim_porosity.msg").string()), n_tri);
      prev_pressure = read_pressure_message(
          read_message_file((plan_.restart / "cosim_pressure.msg").string()), n_nodes, n_tags);
    } catch (const std::exception& e) {
      throw Stop{kExitInternalError, "--restart " + plan_.restart.string() + ": " + e.what(),
                 "error"};
    }
    say("restarting from " + plan_.restart.string() + " at window " +
        std::to_string(plan_.first_window));
  }
  // A checkpoint after exchange k: the folder, the messages to keep, and the marker once the
  // DEM's next POROSITY shows it has written its state (the fluid wrote before answering).
  fs::path checkpoint_pending;
  const auto checkpoint_due = [&](std::int64_t k) {
    if (k >= plan_.windows || k <= plan_.first_window)
      return false;
    const bool scheduled = plan_.checkpoint_every > 0 && k % plan_.checkpoint_every == 0;
    const bool asked = signals_ && signals_->take_checkpoint_request();
    return scheduled || asked;
  };
  // Cost of coupling: window k runs from taking POROSITY(k) to POROSITY(k+1) arriving (one
  // put aside while a shadow answers keeps its arrival time).
  std::map<std::int64_t, Clock::time_point> arrived_early;
  Clock::time_point window_start = Clock::now();
  double fluid_seconds = 0.0; // s, the primary's compute for the window being exchanged
  // cosim's side of the window being exchanged (the split of transport, PROTOCOL.md §6.1), s:
  // its work before forwarding, the fluid's round trip less its compute, when PRESSURE went to
  // the DEM (steady clock) and the checks and record after that.
  double cosim_before = 0.0, fluid_round = WindowTiming::nan(), cosim_after = 0.0;
  Clock::time_point pressure_forwarded{};
  RunSummary summary;
  const bool pipelined = plan_.scheme == "pipelined";
  summary.scheme = plan_.scheme;
  if (pipelined)
    summary.seconds.handoff = summary.seconds.wait = 0.0;
  summary.seconds.dem_io = summary.seconds.cosim_before = summary.seconds.fluid_outside = 0.0;
  summary.seconds.hop_to_dem = summary.seconds.hop_from_dem = summary.seconds.rest = 0.0;
  summary.seconds.cosim_after = 0.0;
  const auto clock_seconds = [](Clock::time_point t) {
    return std::chrono::duration<double>(t.time_since_epoch()).count();
  };
  bool dem_timed = true, fluid_timed = true; // every window reported its seconds
  IntervalGuide guide(plan_.auto_interval ? 0 : plan_.exchange_every);
  for (std::int64_t k = plan_.first_window; k <= plan_.windows; ++k) {
    window_ = k;
    const std::string wanted = "POROSITY(" + std::to_string(k) + ") from 'dem'";
    auto in = next_message();
    const auto early = arrived_early.find(k);
    const Clock::time_point arrived = early != arrived_early.end() ? early->second : Clock::now();
    if (in.peer != "dem" || in.message.type != MessageType::Porosity || in.message.window != k)
      unexpected(in, wanted);
    // The run's last state says so (final=1). With exchange_every = "auto" it is the one way
    // cosim learns the number of windows; with a fixed interval it must be window N.
    const bool final_state = in.message.has("final") && in.message.get("final") == "1";
    if (plan_.auto_interval) {
      if (final_state)
        plan_.windows = k;
      else if (k >= plan_.windows)
        throw Stop{kExitParticipantFailure,
                   label("dem") + " sent POROSITY(" + std::to_string(k) + ") without final=1: " +
                       "more windows than coupling.auto.steps / coupling.auto.min allow",
                   "error"};
    } else if (final_state && k != plan_.windows) {
      throw Stop{kExitParticipantFailure,
                 label("dem") + " sent its final state at window " + std::to_string(k) + " of " +
                     std::to_string(plan_.windows),
                 "error"};
    }
    // Forward first, check after: the fluid computes while cosim checks the POROSITY and records
    // the last window's timing. A bad POROSITY still ends the run (below), before cosim reads
    // any answer to it.
    // The forwarding times are taken as the sends start: a receiver may stamp its arrival
    // before the send returns here.
    Clock::time_point porosity_forwarded{};
    const double last_cosim_before = cosim_before; // window k-1's, timed below
    if (!checkpoint_pending.empty()) {             // the DEM wrote its state before this POROSITY
      std::ofstream(checkpoint_pending / "complete") << "window " << (k - 1) << "\n";
      say("checkpoint after window " + std::to_string(k - 1) + " in " +
          checkpoint_pending.string());
      checkpoint_pending.clear();
    }
    fs::path checkpoint_now;
    if (checkpoint_due(k)) {
      checkpoint_now = checkpoint_dir(plan_.out_dir, k);
      fs::create_directories(checkpoint_now);
      in.message.set("checkpoint", checkpoint_now.string());
    }
    if (k < plan_.windows) {
      porosity_forwarded = Clock::now();
      cosim_before = std::chrono::duration<double>(porosity_forwarded - arrived).count();
      hub_->send("fluid", in.message);
      if (has_shadow)
        hub_->send("shadow", in.message);
    }
    PorosityData porosity;
    try {
      porosity = read_porosity_message(in.message, n_tri);
    } catch (const ProtocolError& e) {
      reject(in, e, "POROSITY");
    }
    for (const std::string& line : guide.porosity(in.message))
      say(line);
    const double time = in.message.time;
    std::map<std::string, double> dem_stats; // stats.* of the DEM (its compute seconds)
    for (const auto& [key, text] : in.message.fields)
      if (key.rfind("stats.", 0) == 0) {
        try {
          const double v = in.message.get_f64(key);
          if (std::isfinite(v))
            dem_stats[key] = v;
        } catch (const std::exception&) {
        }
      }
    if (k == plan_.first_window) {
      window_start = arrived; // as every later window: from taking POROSITY(k)
    } else {
      WindowTiming t;
      t.wall = std::chrono::duration<double>(arrived - window_start).count();
      const auto dem_s = dem_stats.find("stats.dem_seconds");
      const auto map_s = dem_stats.find("stats.map_seconds");
      dem_timed = dem_timed && dem_s != dem_stats.end() && map_s != dem_stats.end();
      t.dem = dem_s != dem_stats.end() ? dem_s->second : 0.0;
      t.map = map_s != dem_stats.end() ? map_s->second : 0.0;
      t.fluid = fluid_seconds;
      // The split of transport. The hops compare the DEM's steady clock with cosim's: the same
      // clock on one host; a figure outside [0, wall] (another host) is not a hop and stays NaN.
      const auto stat = [&](const char* key) {
        const auto it = dem_stats.find(key);
        return it != dem_stats.end() ? it->second : WindowTiming::nan();
      };
      const auto hop = [&](double v) { return v >= 0.0 && v <= t.wall ? v : WindowTiming::nan(); };
      t.dem_io = stat("stats.decode_seconds") + stat("stats.bookkeeping_seconds");
      t.cosim_before = last_cosim_before;
      t.fluid_outside = fluid_round - fluid_seconds;
      t.hop_to_dem = hop(stat("stats.pressure_at") - clock_seconds(pressure_forwarded));
      t.hop_from_dem = hop(clock_seconds(arrived) - stat("stats.sent_at"));
      const double parts =
          t.dem_io + t.cosim_before + t.fluid_outside + t.hop_to_dem + t.hop_from_dem;
      if (pipelined) {
        // Beside the DEM: transport is what its parts add up to; the DEM's path is its steps,
        // its side of the hand-over and its wait for a force.
        t.transport = parts;
        t.handoff = stat("stats.handoff_seconds");
        t.wait = stat("stats.wait_seconds");
        dem_timed = dem_timed && std::isfinite(t.handoff) && std::isfinite(t.wait);
      } else {
        t.transport = t.wall - t.dem - t.map - t.fluid;
        t.rest = t.transport - parts;
      }
      t.cosim_after = cosim_after;
      recorder_->record_timing(k - 1, t);
      summary.seconds += t;
      ++summary.timed_windows;
      window_start = arrived;
    }

    std::optional<PressureData> pressure, shadow;
    if (k < plan_.windows) {
      while (!pressure || (has_shadow && !shadow)) {
        auto reply = next_message(false);
        if (pressure && reply.peer == "dem" && reply.message.type == MessageType::Porosity &&
            reply.message.window == k + 1) {
          arrived_early[k + 1] = Clock::now();
          pending_.push_back(std::move(reply)); // the DEM is a window ahead of the shadow
          continue;
        }
        const bool is_pressure =
            reply.message.type == MessageType::Pressure && reply.message.window == k;
        const Clock::time_point reply_arrived = Clock::now();
        auto& slot = reply.peer == "fluid" ? pressure : shadow;
        if (!is_pressure || (reply.peer != "fluid" && reply.peer != "shadow") || slot)
          unexpected(reply, "PRESSURE(" + std::to_string(k) + ") from the fluid model(s)");
        if (reply.peer == "fluid") {
          // The DEM goes on while cosim checks and records; a bad PRESSURE still ends the run
          // (below) before the DEM's next POROSITY is taken.
          pressure_forwarded = Clock::now();
          if (!checkpoint_now.empty()) {
            Message to_dem = reply.message;
            to_dem.set("checkpoint", checkpoint_now.string());
            hub_->send("dem", to_dem);
          } else {
            hub_->send("dem", reply.message);
          }
          fluid_round = std::chrono::duration<double>(reply_arrived - porosity_forwarded).count();
          cosim_before += std::chrono::duration<double>(pressure_forwarded - reply_arrived).count();
        }
        try {
          slot = read_pressure_message(reply.message, n_nodes, n_tags);
        } catch (const ProtocolError& e) {
          reject(reply, e, "PRESSURE");
        }
        if (reply.peer == "fluid")
          for (const std::string& line : guide.pressure(reply.message))
            say(line);
        if (!checkpoint_now.empty() && reply.peer == "fluid") // cosim's part: this exchange
          write_message_file((checkpoint_now / "cosim_pressure.msg").string(), reply.message);
      }
    }

    int fluid_solved = -1;
    if (pressure) {
      const auto& st = pressure->stats;
      const auto reused = st.find("reused_solution");
      fluid_solved = reused != st.end() && reused->second != 0.0 ? 0 : 1;
      (fluid_solved ? summary.fluid_solves : summary.fluid_skipped) += 1;
      // A reused solution cost nothing; its stats repeat the last solve's seconds.
      const auto total = st.find("total_seconds");
      const auto solve = st.find("solve_seconds");
      fluid_timed = fluid_timed && (total != st.end() || solve != st.end());
      fluid_seconds = fluid_solved == 0   ? 0.0
                      : total != st.end() ? total->second
                      : solve != st.end() ? solve->second
                                          : 0.0;
    }

    WindowState w;
    w.window = k;
    w.mesh = &*mesh_;
    w.areas = &areas_;
    w.porosity = &porosity;
    w.pressure = pressure ? &*pressure : nullptr;
    w.shadow = shadow ? &*shadow : nullptr;
    w.previous_porosity = prev_porosity ? &*prev_porosity : nullptr;
    w.previous_pressure = prev_pressure ? &*prev_pressure : nullptr;
    w.fluid_force = peers_.at("dem")->fluid_force;
    w.seepage_porosity_limit = peers_.at("dem")->seepage_porosity_limit;
    const auto results = ledger_.evaluate(w);

    WindowRecord rec;
    rec.window = k;
    rec.time = time;
    rec.porosity = &porosity;
    rec.pressure = w.pressure;
    rec.shadow = w.shadow;
    rec.checks = &results;
    rec.fluid_solved = fluid_solved;
    for (const auto& [key, v] : porosity.ledger)
      rec.fields["dem"]["ledger." + key] = v;
    if (porosity.steps > 0) // the length of the window this state ends
      rec.fields["dem"]["steps"] = static_cast<double>(porosity.steps);
    for (const auto& [key, v] : dem_stats)
      rec.fields["dem"][key] = v;
    if (pressure)
      for (const auto& [key, v] : pressure->stats)
        rec.fields["fluid"]["stats." + key] = v;
    if (shadow)
      for (const auto& [key, v] : shadow->stats)
        rec.fields["shadow"]["stats." + key] = v;
    recorder_->record(rec);
    for (const auto& warning : recorder_->take_warnings())
      say(warning);

    bool loud = false;
    for (const auto& r : results)
      loud = loud || r.status == CheckStatus::Warn || r.status == CheckStatus::Fail;
    if (!options_.quiet || loud) {
      if (progress_)
        progress_->clear();
      std::string line = Ledger::summary(k, time, results);
      if (fluid_solved >= 0)
        line += fluid_solved ? "  fluid solved" : "  fluid skipped";
      std::fprintf(stdout, "%s\n", line.c_str());
      std::fflush(stdout);
    }
    if (plan_.auto_interval) {
      steps_done_ += porosity.steps;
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
          ledger_.setting(r.name).action != CheckAction::Fail ||
          (k == plan_.windows && Ledger::needs_pressure(r.name)))
        continue;
      throw Stop{kExitLedgerFailure,
                 "ledger check '" + r.name + "' (action = fail) was evaluated in earlier " +
                     "windows and is n/a in window " + std::to_string(k) + ": " + r.note +
                     "; a fail check must stay meaningful (set [ledger." + r.name +
                     "] action = \"warn\" to let it lapse)",
                 "error"};
    }
    if (const CheckResult* f = Ledger::first_failure(results)) {
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "ledger check '%s' failed in window %lld: relative error %.3e > tolerance "
                    "%.3e (value %.17g, reference %.17g)",
                    f->name.c_str(), static_cast<long long>(k), f->rel_error,
                    ledger_.setting(f->name).tolerance, f->value, f->reference);
      throw Stop{kExitLedgerFailure, buf, "error"};
    }
    if (!checkpoint_now.empty()) {
      write_message_file((checkpoint_now / "cosim_porosity.msg").string(), in.message);
      fs::copy_file(plan_.case_file, checkpoint_now / "case.toml",
                    fs::copy_options::overwrite_existing);
      checkpoint_pending = checkpoint_now;
    }
    prev_porosity = std::move(porosity);
    prev_pressure = std::move(pressure);
    cosim_after = std::chrono::duration<double>(Clock::now() - pressure_forwarded).count();
  }
  progress_->clear();
  recorder_->write_summary(summary);
  // On stderr with cosim's other messages: stdout holds the window lines only.
  std::string lines = cost_summary(summary, dem_timed, fluid_timed);
  for (std::size_t pos = 0; pos < lines.size();) {
    const std::size_t end = std::min(lines.find('\n', pos), lines.size());
    say(lines.substr(pos, end - pos));
    pos = end + 1;
  }
}

// 4. BYE to everyone; children get `grace` to exit, then SIGTERM, then SIGKILL.
void CouplingRun::shut_down(const std::string& reason, bool failed) {
  shutting_down_ = true;
  if (progress_)
    progress_->clear();
  if (!hub_)
    return;
  for (auto& [name, p] : peers_) {
    if (!p->welcomed || (p->child && p->child->poll()))
      continue;
    try {
      hub_->send(name, control(MessageType::Bye, "reason", reason));
    } catch (const std::exception&) {
    }
  }
  const auto wait_all = [&](double seconds) {
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(seconds));
    while (Clock::now() < deadline) {
      bool all = true;
      for (auto& [name, p] : peers_) {
        if (p->child)
          all = all && p->child->poll().has_value();
        else if (p->welcomed)
          all = all && p->said_bye;
      }
      if (all)
        return;
      if (signals_ && signals_->take()) // a second Ctrl-C: no more waiting
        return;
      while (auto in = receive(0))
        if (in->message.type == MessageType::Bye && peers_.count(in->peer))
          peers_.at(in->peer)->said_bye = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  wait_all(options_.grace);
  bool forced = false;
  for (auto& [name, p] : peers_)
    if (p->child && !p->child->poll()) {
      p->child->send_signal(SIGTERM);
      p->child->send_signal(SIGCONT); // a stopped child acts on SIGTERM only once continued
      forced = true;
    }
  if (forced)
    wait_all(options_.grace);
  std::string late;
  for (auto& [name, p] : peers_) {
    if (!p->child)
      continue;
    if (!p->child->poll()) {
      p->child->send_signal(SIGKILL);
      say(p->child->label() + " did not stop after BYE and SIGTERM: killed");
    }
    const ExitStatus s = p->child->stop(0.0);
    if (!failed && !s.success())
      late += (late.empty() ? "" : "; ") + p->child->label() + " " + s.describe() + " after BYE";
  }
  if (!late.empty())
    throw Stop{kExitParticipantFailure, late, "error"};
}

int run_case(const RunOptions& o) {
  std::optional<Case> c;
  RunPlan plan;
  try {
    c.emplace(Case::load(o.case_file));
    plan = make_plan(*c, o);
  } catch (const CaseError& e) {
    std::fprintf(stderr, "cosim: %s\n", e.what());
    return kExitCaseError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cosim: %s\n", e.what());
    return kExitCaseError;
  }
  CouplingRun run(*c, std::move(plan), o);
  return run.run();
}

namespace {

std::string shell_quoted(const std::string& s) {
  std::string out = "'";
  for (char ch : s)
    out += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return out + "'";
}

/// Runs `program --check CASE` (the project's participants build what a run would start from,
/// without a step) and returns its exit status, its output in `said`.
int participant_check(const fs::path& program, const fs::path& case_file, std::string& said) {
  const std::string cmd =
      shell_quoted(program.string()) + " --check " + shell_quoted(case_file.string()) + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (pipe == nullptr)
    return -1;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, pipe) != nullptr)
    said += buf;
  const int status = ::pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

} // namespace

int check_case(const fs::path& case_file) {
  try {
    const Case c = Case::load(case_file);
    RunOptions o;
    o.case_file = case_file;
    const RunPlan plan = make_plan(c, o);
    // Each participant of the project's own checks what it would refuse at start-up (its
    // mesh, particles, groups, time step), so check and run give the same verdict.
    bool failed = false;
    std::vector<std::string> verdicts;
    for (const auto& p : plan.participants) {
      const std::string base = p.program.filename().string();
      if (p.attach || p.program.empty() || (base != "dem_solver" && base != "flow_solver")) {
        verdicts.push_back("  " + p.name + ": not checked (" +
                           (p.attach ? std::string("attached") : base + " has no --check") + ")");
        continue;
      }
      std::string said;
      const int rc = participant_check(p.program, plan.case_file, said);
      while (!said.empty() && said.back() == '\n')
        said.pop_back();
      if (rc != 0) {
        failed = true;
        std::fprintf(stderr, "cosim: %s refuses the case:\n%s\n", p.name.c_str(), said.c_str());
      } else {
        verdicts.push_back("  " + p.name + ": " + said.substr(said.rfind('\n') + 1));
      }
    }
    if (failed)
      return kExitCaseError;
    if (plan.auto_interval)
      std::printf("%s: OK (case '%s', %lld steps in windows of %lld to %lld steps chosen by "
                  "the DEM)\n",
                  case_file.c_str(), plan.case_name.c_str(),
                  static_cast<long long>(plan.auto_interval->steps),
                  static_cast<long long>(plan.auto_interval->min),
                  static_cast<long long>(plan.auto_interval->max));
    else
      std::printf("%s: OK (case '%s', %lld windows of %lld steps)\n", case_file.c_str(),
                  plan.case_name.c_str(), static_cast<long long>(plan.windows),
                  static_cast<long long>(plan.exchange_every));
    for (const auto& p : plan.participants)
      std::printf("  %-6s %s%s\n", p.name.c_str(),
                  p.program.empty() ? p.program_text.c_str() : p.program.c_str(),
                  p.attach ? " (attach)" : "");
    for (const std::string& v : verdicts)
      std::printf("%s\n", v.c_str());
    return kExitOk;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cosim: %s\n", e.what());
    return kExitCaseError;
  }
}

} // namespace coupler::cosim
