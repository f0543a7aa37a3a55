#include "coupling_run_internal.hpp"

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
#include <sys/resource.h>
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
    if (!s.empty()) {
      s += ' ';
    }
    const bool plain = !a.empty() && a.find_first_of(" \t'\"\\$`*?;&|<>()") == std::string::npos;
    if (plain) {
      s += a;
    } else {
      s += '\'';
      for (char ch : a) {
        s += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
      }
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
  for (char& ch : one_line) {
    if (ch == '\n') {
      ch = ' ';
    }
  }
  m.set("text", one_line);
  m.window = window; // the header's window line; "window" is not a free field
  return m;
}

} // namespace

CouplingRun::CouplingRun(const Case& c, RunPlan plan, RunOptions options)
    : case_(c), plan_(std::move(plan)), options_(std::move(options)),
      checks_(ConservationChecks::from_case(c)) {}

CouplingRun::~CouplingRun() = default;

std::string CouplingRun::phase() const {
  if (shutting_down_) {
    return "during shutdown";
  }
  if (window_ < 0) {
    return "during startup";
  }
  if (window_ >= plan_.windows) {
    return "in the final state (window " + std::to_string(window_) + ")";
  }
  return "during window " + std::to_string(window_);
}

std::string CouplingRun::label(const std::string& name) const {
  const auto it = peers_.find(name);
  if (it == peers_.end()) {
    return "peer '" + name + "'";
  }
  const Peer& p = *it->second;
  if (p.child) {
    return p.child->label();
  }
  return "participant '" + name + "' (attached" +
         (p.pid > 0 ? ", pid " + std::to_string(p.pid) : std::string()) + ")";
}

void CouplingRun::say(const std::string& line) const {
  if (progress_) {
    progress_->clear();
  }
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
    relay_warnings(true); // what the participants said as they ended
  } catch (const Stop& s) {
    say(s.message);
    if (code == kExitOk) {
      code = s.code;
    }
  } catch (const std::exception& e) {
    say(std::string("during shutdown: ") + e.what());
    if (code == kExitOk) {
      code = kExitInternalError;
    }
  }
  report_memory();
  if (recorder_) {
    try {
      recorder_->close();
    } catch (const std::exception& e) {
      say(e.what());
      if (code == kExitOk) {
        code = kExitInternalError;
      }
    }
  }
  if (code == kExitOk) {
    say("done: " + std::to_string(plan_.windows) + " windows, record in " +
        (plan_.out_dir / "coupling.h5").string());
  }
  if (endpoint_.rfind("ipc://", 0) == 0) {
    std::error_code ec;
    fs::remove(endpoint_.substr(6), ec);
  }
  return code;
}

// Each started participant's peak resident memory (and cosim's own), printed and recorded, so a
// run that grows says where its memory went.
void CouplingRun::report_memory() {
  std::map<std::string, double> mib;
  std::string line;
  const auto add = [&](const std::string& who, long kib) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s %.0f MiB", who.c_str(), static_cast<double>(kib) / 1024.0);
    line += (line.empty() ? "" : ", ") + std::string(buf);
  };
  for (const auto& [name, p] : peers_) {
    if (p->child && p->child->peak_rss_kib()) {
      const long kib = *p->child->peak_rss_kib();
      mib[name] = static_cast<double>(kib) / 1024.0;
      add(name + " (" + p->child->program().filename().string() + ")", kib);
    }
  }
  struct rusage self {};
  if (::getrusage(RUSAGE_SELF, &self) == 0) {
    add("cosim", self.ru_maxrss);
  }
  if (!mib.empty()) {
    say("peak resident memory: " + line);
  }
  if (recorder_) {
    try {
      recorder_->write_peak_memory(mib);
    } catch (const std::exception& e) {
      say(e.what());
    }
  }
}

// 1. Bind the hub, then start (or wait for) each participant.
void CouplingRun::start_participants() {
  std::error_code ec;
  fs::create_directories(plan_.out_dir, ec);
  if (ec) {
    throw Stop{kExitInternalError,
               "cannot create the output folder " + plan_.out_dir.string() + ": " + ec.message(),
               "error"};
  }
  TransportOptions t;
  t.heartbeat_interval = plan_.heartbeat_interval;
  t.peer_timeout = plan_.peer_timeout;
  try {
    if (!plan_.keys.empty()) {
      t.curve = hub_curve_settings(plan_.keys);
    }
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
        peer->child = std::make_unique<ChildProcess>(pp.name, argv[0], args,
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

// A participant's warnings (dem_solver's h/d of the mesh, its cores, a flow setting) land in
// its log, which nobody reads while the run goes well: cosim says them as they come, the first
// kMaxRelayedWarnings of each participant, so a warning that repeats does not bury the run.
constexpr int kMaxRelayedWarnings = 20;

void CouplingRun::relay_warnings(bool now) {
  const auto t = Clock::now();
  if (!now && t - last_relay_ < std::chrono::milliseconds(250)) {
    return;
  }
  last_relay_ = t;
  for (auto& [name, p] : peers_) {
    if (!p->child || p->warnings_said > kMaxRelayedWarnings) {
      continue;
    }
    for (const std::string& line : p->child->new_log_lines()) {
      if (line.find("warning:") == std::string::npos) {
        continue;
      }
      if (++p->warnings_said > kMaxRelayedWarnings) {
        say(name + ": more warnings in " + p->child->log_file().string());
        break;
      }
      say(name + ": " + line);
    }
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
        while (auto in = receive(0)) {
          if (in->peer == name && in->message.type == MessageType::Error) {
            const Message& m = in->message;
            msg += " after sending ERROR " + (m.has("code") ? m.get("code") : "?") + ": " +
                   (m.has("text") ? m.get("text") : "");
            break;
          }
        }
        const auto tail = p->child->log_tail(10);
        if (!tail.empty()) {
          msg += "\n  last lines of " + p->child->log_file().string() + ":";
          for (const auto& l : tail) {
            msg += "\n    " + l;
          }
        }
        throw Stop{kExitParticipantFailure, msg, "error"};
      }
    }
    if (p->welcomed) {
      const double quiet = hub_->silence(name);
      if (quiet > plan_.peer_timeout) {
        throw Stop{kExitParticipantFailure,
                   label(name) + " sent nothing for " + seconds_text(quiet) + " (peer_timeout " +
                       seconds_text(plan_.peer_timeout) + ") " + phase(),
                   "error"};
      }
    }
  }
  if (attach_deadline_ && !startup_deadline_set_ && Clock::now() > *attach_deadline_) {
    std::string missing;
    for (const auto& [name, p] : peers_) {
      if (!p->welcomed) {
        missing += (missing.empty() ? "" : ", ") + ("'" + name + "'");
      }
    }
    throw Stop{kExitParticipantFailure,
               "no HELLO from " + missing + " within " + seconds_text(plan_.attach_timeout) +
                   " (coupling.attach_timeout): start the attached participants with the "
                   "commands printed above, or raise coupling.attach_timeout (0 waits forever)",
               "error"};
  }
  if (startup_deadline_set_ && window_ < 0 && Clock::now() > startup_deadline_) {
    std::string missing;
    for (const auto& [name, p] : peers_) {
      if (!p->welcomed) {
        missing += (missing.empty() ? "" : ", ") + ("'" + name + "'");
      }
    }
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
    if (e.num() == EINTR) { // a signal arrived while polling: the caller looks at it next
      return std::nullopt;
    }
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
    relay_warnings(false);
    auto in = receive(50);
    for (const std::string& r : hub_->take_refusals()) {
      say(r);
    }
    if (!in) {
      if (recorder_) { // the record stays at most a flush interval behind, even in a long wait
        recorder_->flush_if_due();
      }
      continue;
    }
    if (in->message.type == MessageType::Hello) {
      on_hello(*in);
      continue;
    }
    const bool ours = peers_.count(in->peer) && peers_.at(in->peer)->welcomed;
    if (in->message.type == MessageType::Error) {
      // Garbage from a stranger (a connection that never said HELLO) must not end the run.
      if (!ours) {
        continue;
      }
      fail_peer_error(*in);
    }
    if (in->message.type == MessageType::Bye && ours) {
      throw Stop{kExitParticipantFailure,
                 label(in->peer) + " said BYE" +
                     (in->message.has("reason") ? " (" + in->message.get("reason") + ")" : "") +
                     " " + phase(),
                 "error"};
    }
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
  if (!from_hub && m.window >= 0) {
    msg += " (its window " + std::to_string(m.window) + ")";
  }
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
  if (m.has("capability.seepage_porosity_limit")) {
    p.seepage_porosity_limit = m.get_f64("capability.seepage_porosity_limit");
  }
  if (plan_.checkpoint_every > 0 || !plan_.restart.empty()) {
    const std::string caps = "," + p.capabilities + ",";
    if (caps.find(",checkpoint,") == std::string::npos) {
      throw Stop{kExitParticipantFailure,
                 label(name) + " cannot write or read checkpoints (no 'checkpoint' capability in "
                               "its HELLO): run without coupling.checkpoint_every and --restart",
                 "error"};
    }
  }
  Message w(MessageType::Welcome, "cosim");
  if (!plan_.restart.empty()) {
    w.set("start_window", plan_.first_window);
  }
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
  if (p.plan.attach) {
    say(label(name) + " attached");
  }
  if (name == "dem" && mesh_message_) {
    hub_->send("dem", *mesh_message_);
  }

  if (!startup_deadline_set_) {
    bool all = true;
    for (const auto& [n, q] : peers_) {
      all = all && q->welcomed;
    }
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
        if (mesh_) {
          unexpected(in, "READY from 'dem' (MESH was already received)");
        }
        mesh_ = std::move(mesh);
        mesh_message_ = m;
        areas_ = mesh_->triangle_areas();
        if (peers_.at("dem")->welcomed) {
          hub_->send("dem", *mesh_message_);
        }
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

  for (auto& in : early) {
    pending_.push_back(std::move(in));
  }

  RunInfo info;
  info.case_name = plan_.case_name;
  info.case_file = plan_.case_file.string();
  info.run_id = run_id_;
  info.windows = plan_.windows;
  info.exchange_every = plan_.exchange_every;
  info.scheme = plan_.scheme;
  info.endpoint = endpoint_;
  info.curve = !plan_.keys.empty();
  for (const auto& [name, p] : peers_) {
    info.participants.push_back(
        {name, p->plan.role,
         p->plan.program.empty() ? p->plan.program_text : p->plan.program.string(),
         p->child ? p->child->pid() : p->pid, p->capabilities});
  }
  try {
    recorder_ = std::make_unique<Recorder>(plan_.out_dir / "coupling.h5", *mesh_, info, checks_,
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

// 4. BYE to everyone; children get `grace` to exit, then SIGTERM, then SIGKILL.
void CouplingRun::shut_down(const std::string& reason, bool failed) {
  shutting_down_ = true;
  if (progress_) {
    progress_->clear();
  }
  if (!hub_) {
    return;
  }
  for (auto& [name, p] : peers_) {
    if (!p->welcomed || (p->child && p->child->poll())) {
      continue;
    }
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
        if (p->child) {
          all = all && p->child->poll().has_value();
        } else if (p->welcomed) {
          all = all && p->said_bye;
        }
      }
      if (all) {
        return;
      }
      if (signals_ && signals_->take()) { // a second Ctrl-C: no more waiting
        return;
      }
      while (auto in = receive(0)) {
        if (in->message.type == MessageType::Bye && peers_.count(in->peer)) {
          peers_.at(in->peer)->said_bye = true;
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  wait_all(options_.grace);
  bool forced = false;
  for (auto& [name, p] : peers_) {
    if (p->child && !p->child->poll()) {
      p->child->send_signal(SIGTERM);
      p->child->send_signal(SIGCONT); // a stopped child acts on SIGTERM only once continued
      forced = true;
    }
  }
  if (forced) {
    wait_all(options_.grace);
  }
  std::string late;
  for (auto& [name, p] : peers_) {
    if (!p->child) {
      continue;
    }
    if (!p->child->poll()) {
      p->child->send_signal(SIGKILL);
      say(p->child->label() + " did not stop after BYE and SIGTERM: killed");
    }
    const ExitStatus s = p->child->stop(0.0);
    if (!failed && !s.success()) {
      late += (late.empty() ? "" : "; ") + p->child->label() + " " + s.describe() + " after BYE";
    }
  }
  if (!late.empty()) {
    throw Stop{kExitParticipantFailure, late, "error"};
  }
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

} // namespace coupler::cosim
