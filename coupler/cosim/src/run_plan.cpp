// cosim's plan of a run (what the case decides, resolved before anything starts) and
// `cosim check` (the plan, then each participant's own --check).
#include "coupler/cosim/run_plan.hpp"

#include "coupler/codec.hpp"
#include "coupler/cosim/child_process.hpp"
#include "coupler/curve_keys.hpp"
#include "coupler/transport.hpp"

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>

namespace coupler::cosim {

namespace fs = std::filesystem;

namespace {

std::string opt_string(const Case& c, const std::string& key, const std::string& fallback) {
  return c.has(key) ? c.get_string(key) : fallback;
}

std::string fluid_program_for(const std::string& model) {
  if (model == "fenicsx") {
    return "flow_fenicsx";
  }
  if (model == "cpp" || model == "darcy_transient") {
    return "flow_solver"; // both are flow_solver models
  }
  throw std::runtime_error("fluid model '" + model +
                           "': expected one of cpp, fenicsx, darcy_transient");
}

std::string default_fluid_program(const Case& c) {
  return fluid_program_for(opt_string(c, "flow.model", "cpp"));
}

/// The arguments that make a fluid program run `model` whatever flow.model says.
std::vector<std::string> fluid_model_args(const std::string& model) {
  if (model == "fenicsx") {
    return {};
  }
  return {"--model", model};
}

} // namespace

RunPlan make_plan(const Case& c, const RunOptions& o) {
  RunPlan p;
  const std::string file = c.path().string();
  p.case_file = fs::absolute(c.path()).lexically_normal();
  p.case_name = c.get_string("case.name");
  if (c.is_string("coupling.exchange_every")) { // "auto" (the schema allows no other word)
    RunPlan::AutoInterval a;
    if (!c.has("coupling.auto.steps")) {
      throw std::runtime_error(file + ": key 'coupling.auto.steps' is required with "
                                      "coupling.exchange_every = \"auto\" (the run's DEM steps)");
    }
    a.steps = c.get_i64("coupling.auto.steps");
    a.min = c.get_i64("coupling.auto.min");
    a.max = c.get_i64("coupling.auto.max");
    a.displacement = c.get_f64("coupling.auto.displacement");
    a.force = c.get_f64("coupling.auto.force");
    if (a.max < a.min) {
      throw std::runtime_error(file + ": key 'coupling.auto.max' = " + std::to_string(a.max) +
                               " is below coupling.auto.min = " + std::to_string(a.min));
    }
    if (c.has("coupling.windows") || o.windows) {
      throw std::runtime_error(file + ": coupling.windows (or --windows) with coupling."
                                      "exchange_every = \"auto\": the DEM chooses the windows; "
                                      "give the run's length as coupling.auto.steps");
    }
    if (c.has("flow.model") && c.get_string("flow.model") == "darcy_transient") {
      throw std::runtime_error(file +
                               ": coupling.exchange_every = \"auto\" with flow.model = "
                               "\"darcy_transient\": the transient model steps a fixed window; "
                               "give coupling.exchange_every an integer");
    }
    // An upper bound: every window at least auto.min steps, plus the final state.
    p.windows = (a.steps + a.min - 1) / a.min;
    p.exchange_every = 0;
    p.auto_interval = a;
  } else {
    p.windows = o.windows ? *o.windows : c.get_i64("coupling.windows");
    if (p.windows < 1) {
      throw std::runtime_error("--windows: expected an integer >= 1, got " +
                               std::to_string(p.windows));
    }
    p.exchange_every = c.has("coupling.exchange_every") ? c.get_i64("coupling.exchange_every") : 10;
  }
  p.scheme = opt_string(c, "coupling.scheme", "staggered");
  if (c.has("coupling.heartbeat_interval")) {
    p.heartbeat_interval = c.get_f64("coupling.heartbeat_interval");
  }
  if (c.has("coupling.peer_timeout")) {
    p.peer_timeout = c.get_f64("coupling.peer_timeout");
  }
  if (c.has("coupling.startup_timeout")) {
    p.startup_timeout = c.get_f64("coupling.startup_timeout");
  }
  if (c.has("coupling.attach_timeout")) {
    p.attach_timeout = c.get_f64("coupling.attach_timeout");
  }
  if (c.has("coupling.checkpoint_every")) {
    p.checkpoint_every = c.get_i64("coupling.checkpoint_every");
  }
  if (o.restart) {
    p.restart = fs::absolute(*o.restart).lexically_normal();
    if (p.restart.filename().empty()) { // a trailing slash
      p.restart = p.restart.parent_path();
    }
    p.first_window = checkpoint_window(p.restart) + 1;
    if (p.first_window > p.windows) {
      throw std::runtime_error("--restart " + p.restart.string() + ": the checkpoint is after " +
                               "window " + std::to_string(p.first_window - 1) + " of a run of " +
                               std::to_string(p.windows) + " windows: nothing is left to run");
    }
  }
  if ((p.checkpoint_every > 0 || o.restart) && p.auto_interval) {
    throw std::runtime_error(file + ": checkpoints need a fixed coupling.exchange_every (the "
                                    "\"auto\" schedule is not kept in a checkpoint)");
  }
  if ((p.checkpoint_every > 0 || o.restart) && p.scheme == "pipelined") {
    throw std::runtime_error(file + ": checkpoints need coupling.scheme = \"staggered\" (a "
                                    "pipelined DEM has a window in flight at every boundary)");
  }

  if (o.out_dir) {
    p.out_dir = fs::absolute(*o.out_dir);
  } else {
    const std::string dir = opt_string(c, "output.dir", "");
    // The default follows the Makefile (out/<case> below where cosim runs); a dir the case
    // names is, like every path in a case, relative to the case file.
    p.out_dir = dir.empty() ? fs::absolute(fs::path("out") / p.case_name) : c.resolve(dir);
  }
  p.out_dir = p.out_dir.lexically_normal();
  if (!p.restart.empty() && p.out_dir == p.restart.parent_path().parent_path()) {
    throw std::runtime_error("--restart " + p.restart.string() + " into its own run folder " +
                             p.out_dir.string() +
                             " would overwrite that run's records: give a "
                             "new --out");
  }

  const std::string transport = opt_string(c, "coupling.transport", "ipc");
  if (transport == "tcp") {
    const std::string address = opt_string(c, "coupling.address", "127.0.0.1");
    const std::int64_t port = c.has("coupling.port") ? c.get_i64("coupling.port") : 0;
    p.endpoint = "tcp://" + address + ":" + std::to_string(port);
    const bool loopback = address == "localhost" || address == "::1" || address == "[::1]" ||
                          address.rfind("127.", 0) == 0;
    if (!loopback && !c.has("coupling.keys")) {
      throw std::runtime_error(
          file + ": key 'coupling.address' = \"" + address +
          "\": a tcp port beyond loopback lets anyone who reaches it join or stop the run; " +
          "make keys with `cosim keys DIR` and set coupling.keys = \"DIR\"");
    }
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
  if (shadow) {
    roles.push_back({"shadow", "fluid", ""});
  }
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
    if (r.name == "dem" && o.dem_model) {
      pp.program_text = *o.dem_model == "lammps" ? "lammps_dem" : "dem_solver";
    } else if (model) {
      try {
        pp.program_text = fluid_program_for(*model);
      } catch (const std::exception& e) {
        throw std::runtime_error(std::string(r.name == "fluid" ? "--fluid" : "--shadow") + ": " +
                                 e.what());
      }
      pp.args = fluid_model_args(*model);
    } else {
      pp.program_text = opt_string(c, base + "program", r.fallback);
      if (pp.program_text.empty()) {
        throw std::runtime_error(file + ": key '" + base + "program': a shadow fluid model must " +
                                 "name its program");
      }
      if (c.has(base + "args")) {
        pp.args = c.get_string_array(base + "args");
      }
    }
    pp.attach = o.attach_all || (c.has(base + "attach") && c.get_bool(base + "attach"));
    pp.ranks = c.has(base + "ranks") ? static_cast<int>(c.get_i64(base + "ranks")) : 1;
    try {
      pp.program = resolve_program(pp.program_text, c.dir(), self_dir);
    } catch (const std::exception& e) {
      if (!pp.attach) { // a participant started by hand may live elsewhere
        throw std::runtime_error(file + ": key '" + base + "program': " + e.what());
      }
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
      for (const auto& [key, name] : hub.accepted) {
        found = found || name == pp.name;
      }
      if (!found) {
        throw std::runtime_error(where + "no " + pp.name + ".pub in " + p.keys.string() +
                                 " for participant '" + pp.name + "' (make it with `cosim keys " +
                                 "DIR --names dem,fluid," + pp.name + "`)");
      }
    }
  }
  return p;
}

std::vector<std::string> participant_command(const ParticipantPlan& p, const RunPlan& plan,
                                             const std::string& endpoint) {
  std::vector<std::string> argv;
  if (p.ranks > 1) {
    // Open MPI's launcher: no binding (two participants' rank 0s would share core 0), more
    // ranks than cores allowed, and root allowed (containers, CI).
    argv = {"mpirun", "-n", std::to_string(p.ranks), "--bind-to", "none", "--oversubscribe"};
    if (geteuid() == 0) {
      argv.emplace_back("--allow-run-as-root");
    }
    try {
      argv[0] = resolve_program("mpirun", plan.case_file.parent_path(), self_exe_dir()).string();
    } catch (const std::exception&) {
      // an attached participant's command is printed as is
    }
  }
  argv.push_back(p.program.empty() ? p.program_text : p.program.string());
  argv.insert(argv.end(), p.args.begin(), p.args.end());
  for (const std::string& s :
       {std::string("--cosim"), endpoint, std::string("--name"), p.name, std::string("--case"),
        plan.case_file.string(), std::string("--out"), plan.out_dir.string()}) {
    argv.push_back(s);
  }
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
  if (!fs::is_directory(dir)) {
    throw std::runtime_error("--restart " + dir.string() + ": no such checkpoint folder");
  }
  if (!fs::exists(dir / "complete")) {
    throw std::runtime_error("--restart " + dir.string() +
                             ": the checkpoint is incomplete (no "
                             "'complete' marker: the run stopped while it was written)");
  }
  const Message m = read_message_file((dir / "cosim_porosity.msg").string());
  return m.window;
}

namespace {

std::string shell_quoted(const std::string& s) {
  std::string out = "'";
  for (char ch : s) {
    out += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  }
  return out + "'";
}

/// Runs `program --check CASE` (the project's participants build what a run would start from,
/// without a step) and returns its exit status, its output in `said`.
int participant_check(const fs::path& program, const fs::path& case_file, std::string& said) {
  const std::string cmd =
      shell_quoted(program.string()) + " --check " + shell_quoted(case_file.string()) + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (pipe == nullptr) {
    return -1;
  }
  char buf[4096];
  while (std::fgets(buf, sizeof buf, pipe) != nullptr) {
    said += buf;
  }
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
      if (p.attach || p.program.empty() ||
          (base != "dem_solver" && base != "flow_solver" && base != "lammps_dem")) {
        verdicts.push_back("  " + p.name + ": not checked (" +
                           (p.attach ? std::string("attached") : base + " has no --check") + ")");
        continue;
      }
      std::string said;
      const int rc = participant_check(p.program, plan.case_file, said);
      while (!said.empty() && said.back() == '\n') {
        said.pop_back();
      }
      if (rc != 0) {
        failed = true;
        std::fprintf(stderr, "cosim: %s refuses the case:\n%s\n", p.name.c_str(), said.c_str());
      } else {
        verdicts.push_back("  " + p.name + ": " + said.substr(said.rfind('\n') + 1));
      }
    }
    if (failed) {
      return kExitCaseError;
    }
    if (plan.auto_interval) {
      std::printf("%s: OK (case '%s', %lld steps in windows of %lld to %lld steps chosen by "
                  "the DEM)\n",
                  case_file.c_str(), plan.case_name.c_str(),
                  static_cast<long long>(plan.auto_interval->steps),
                  static_cast<long long>(plan.auto_interval->min),
                  static_cast<long long>(plan.auto_interval->max));
    } else {
      std::printf("%s: OK (case '%s', %lld windows of %lld steps)\n", case_file.c_str(),
                  plan.case_name.c_str(), static_cast<long long>(plan.windows),
                  static_cast<long long>(plan.exchange_every));
    }
    for (const auto& p : plan.participants) {
      std::printf("  %-6s %s%s\n", p.name.c_str(),
                  p.program.empty() ? p.program_text.c_str() : p.program.c_str(),
                  p.attach ? " (attach)" : "");
    }
    for (const std::string& v : verdicts) {
      std::printf("%s\n", v.c_str());
    }
    return kExitOk;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cosim: %s\n", e.what());
    return kExitCaseError;
  }
}

} // namespace coupler::cosim
