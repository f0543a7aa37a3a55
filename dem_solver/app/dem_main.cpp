// dem_solver: the 2-D DEM, alone or as the "dem" participant of cosim.
//
// Sample runs (the tests run these):
//   dem_solver --standalone cases/dem_settle/case.toml --out out/dem_settle
//   dem_solver --standalone bench/dem_vs_lammps/case.toml --out /tmp/b --warmup-steps 500
//   cosim run cases/dem_coupled/case.toml  (cosim starts:
//     dem_solver --cosim ipc://... --name dem --case /abs/case.toml --out /abs/out)
//
// 1. read the case ([dem], schema coupler/schema/dem.toml); 2. generate the packing if asked;
// 3. set up the System (dt, kernel, neighbour list) and print dt/dt_crit; 4. run, writing
// dem.h5 + dem.xdmf; 5. print the energy ledger and the speed.

#include "coupler/case_file.hpp"
#include "coupler/coupling_mesh.hpp"
#include "coupler/transport.hpp"
#include "dem/coupling/porosity_map.hpp"
#include "dem/dem_case.hpp"
#include "dem/packing.hpp"
#include "dem/snapshot_file.hpp"
#include "dem/system.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <string>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

struct Options {
  std::string standalone, endpoint, name = "dem", case_file, out = ".";
  long long warmup = -1; // steps excluded from the timing (benchmarks)
  long long steps = -1;  // overrides dem.time.steps
  int threads = -1;      // overrides dem.threads
};

void usage() {
  std::cerr << "usage: dem_solver --standalone CASE.toml --out DIR [--steps N] [--threads N]"
               " [--warmup-steps N]\n"
               "       dem_solver --cosim ENDPOINT --name NAME --case CASE.toml --out DIR\n";
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        usage();
        throw std::invalid_argument("option " + a + " needs a value");
      }
      return argv[++i];
    };
    if (a == "--standalone")
      o.standalone = value();
    else if (a == "--cosim")
      o.endpoint = value();
    else if (a == "--name")
      o.name = value();
    else if (a == "--case")
      o.case_file = value();
    else if (a == "--out")
      o.out = value();
    else if (a == "--warmup-steps")
      o.warmup = std::stoll(value());
    else if (a == "--steps")
      o.steps = std::stoll(value());
    else if (a == "--threads")
      o.threads = std::stoi(value());
    else if (a == "--help" || a == "-h") {
      usage();
      std::exit(0);
    } else {
      usage();
      throw std::invalid_argument("unknown option " + a);
    }
  }
  return o;
}

// Turns the case into a ready System (generating and saving the packing first if asked).
dem::System build(dem::DemCase& d, const fs::path& out) {
  if (d.packing) {
    const auto t0 = std::chrono::steady_clock::now();
    dem::PackingResult pr =
        dem::make_packing(*d.packing, d.law, d.settings, d.domain, d.walls, d.density);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    d.particles = std::move(pr.particles);
    d.walls = std::move(pr.walls);
    std::fprintf(stderr,
                 "dem_solver: packing of %zu discs settled in %lld steps (%.1f s), solid "
                 "fraction %.3f, kinetic energy per disc %.3g J\n",
                 d.particles.size(), static_cast<long long>(pr.steps), secs, pr.solid_fraction,
                 pr.kinetic_per_particle);
    dem::System tmp(d.particles, d.walls, d.domain, d.law, d.settings);
    tmp.setup();
    const fs::path file = out / d.packing_output;
    dem::write_packing(file, tmp);
    std::fprintf(stderr, "dem_solver: packing written to %s\n", file.c_str());
  }
  dem::System s(std::move(d.particles), d.walls, d.domain, d.law, d.settings);
  if (d.bonds.enabled())
    s.set_bond_law(d.bonds);
  for (const dem::BoundaryGroup& g : d.groups)
    s.add_group(g);
  s.set_sink(d.sink, d.limit);
  s.setup();
  if (s.bonds().law.enabled() || !s.groups().empty() || d.sink.enabled)
    std::fprintf(stderr, "dem_solver: %zu bonds, %zu boundary groups, sink %s\n", s.bonds().size(),
                 s.groups().size(), d.sink.enabled ? "on" : "off");
  std::fprintf(stderr,
               "dem_solver: %zu particles, %zu walls, law %s, %d thread(s); dt = %.4g s, "
               "dt_crit = %.4g s, dt/dt_crit = %.3f\n",
               s.particles().size(), s.walls().size(), s.law().describe().c_str(), s.threads(),
               s.dt(), s.dt_crit(), s.dt() / s.dt_crit());
  return s;
}

// Breaks since the last call and the produced (sink) and left masses so far, one line.
void report_breaks_and_sand(const dem::System& s, std::size_t& breaks_seen) {
  const auto& b = s.bonds().breaks;
  const bool any_removal_source = !s.removals().empty() || s.n_initial() != s.particles().size();
  if (!s.bonds().law.enabled() && !any_removal_source)
    return;
  std::size_t tensile = 0, shear = 0;
  for (std::size_t k = breaks_seen; k < b.size(); ++k)
    (b[k].mode == dem::BreakMode::Tensile ? tensile : shear)++;
  breaks_seen = b.size();
  double produced = 0.0, left = 0.0;
  std::size_t n_produced = 0, n_left = 0;
  for (const dem::Removal& r : s.removals())
    if (r.reason == dem::RemovalReason::Sink) {
      produced += r.mass;
      ++n_produced;
    } else {
      left += r.mass;
      ++n_left;
    }
  std::fprintf(stderr,
               "dem_solver: t = %.6g s: %zu bonds broke (%zu tensile, %zu shear), %zu intact; "
               "produced sand %.6g kg (%zu particles), left the domain %.6g kg (%zu)\n",
               s.time(), tensile + shear, tensile, shear, s.bonds().size(), produced, n_produced,
               left, n_left);
}

void print_ledger(const dem::System& s) {
  const dem::EnergyLedger l = s.ledger();
  std::fprintf(stderr,
               "dem_solver: energy at t = %.6g s: kinetic %.6g J, elastic %.6g J, dissipated "
               "%.6g J (normal %.3g, tangential %.3g, rolling %.3g, local %.3g), external work "
               "%.6g J, initial %.6g J; balance %.3g J (%.2e of the flows)\n",
               s.time(), l.kinetic, l.elastic(), l.dissipated(), l.dissipated_normal,
               l.dissipated_tangential, l.dissipated_rolling, l.dissipated_local, l.external_work,
               l.initial, l.balance(), l.balance() / l.scale());
}

int run_standalone(const Options& o) {
  const coupler::Case c = coupler::Case::load(o.standalone);
  dem::DemCase d = dem::read_dem_case(c);
  if (o.threads >= 0)
    d.settings.threads = o.threads;
  const long long steps = o.steps >= 0 ? o.steps : d.steps;
  fs::create_directories(o.out);
  dem::System s = build(d, o.out);
  dem::SnapshotFile file(fs::path(o.out) / "dem.h5");
  file.write(s, d.output_contacts);
  std::size_t breaks_seen = 0;
  const bool tty = d.progress && ::isatty(2);
  auto t_start = std::chrono::steady_clock::now(), t_print = t_start;
  long long timed_from = o.warmup > 0 ? o.warmup : 0;
  auto t_timed = t_start;
  try {
    // run() in chunks (it fuses the kicks); chunks end at snapshots, the warm-up and progress.
    for (long long k = 0; k < steps;) {
      if (k == timed_from)
        t_timed = std::chrono::steady_clock::now();
      long long n = std::min<long long>({steps - k, d.output_every - k % d.output_every, 256});
      if (k < timed_from)
        n = std::min(n, timed_from - k);
      s.run(n);
      k += n;
      if (k % d.output_every == 0 && k != steps) {
        file.write(s, d.output_contacts);
        report_breaks_and_sand(s, breaks_seen);
      }
      if (tty) {
        const auto now = std::chrono::steady_clock::now();
        if (std::chrono::duration<double>(now - t_print).count() > 0.5) {
          t_print = now;
          std::fprintf(stderr, "\rstep %lld/%lld  t = %.4g s  kinetic %.3g J   ", k, steps,
                       s.time(), s.ledger().kinetic);
        }
      }
    }
  } catch (const dem::InstabilityError& e) {
    if (tty)
      std::fprintf(stderr, "\n");
    file.write(s, d.output_contacts);
    std::fprintf(stderr, "dem_solver: %s\n", e.what());
    return 3;
  }
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_timed).count();
  if (tty)
    std::fprintf(stderr, "\n");
  file.write(s, d.output_contacts);
  report_breaks_and_sand(s, breaks_seen);
  print_ledger(s);
  const long long timed = steps - timed_from;
  if (timed > 0) {
    const double ps = static_cast<double>(s.particles().size()) * static_cast<double>(timed);
    std::printf("dem_solver: %zu particles, %lld steps, %.3f s, %.2f M particle-steps/s "
                "(neighbours %.2f s, forces %.2f s, integration %.2f s, %zu list builds)\n",
                s.particles().size(), timed, secs, ps / secs / 1e6, s.seconds_neighbors,
                s.seconds_forces, s.seconds_integrate, s.neighbors().n_builds());
  }
  std::fprintf(stderr, "dem_solver: wrote %d snapshots to %s\n", file.n_snapshots(),
               (fs::path(o.out) / "dem.h5").c_str());
  return 0;
}

int run_cosim(const Options& o) {
  const coupler::Case c = coupler::Case::load(o.case_file);
  dem::DemCase d = dem::read_dem_case(c);
  if (o.threads >= 0)
    d.settings.threads = o.threads;
  fs::create_directories(o.out);
  coupler::Link link(o.endpoint, o.name, "dem");
  dem::coupling::CouplingSettings map_cfg = dem::coupling::read_coupling_settings(c);
  const coupler::Message welcome =
      link.handshake({{"porosity_map", dem::coupling::to_string(map_cfg.porosity_map)},
                      {"fluid_force", dem::coupling::to_string(map_cfg.fluid_force)}});
  const std::int64_t windows = welcome.get_i64("windows");
  const std::int64_t every = welcome.get_i64("exchange_every");

  dem::System s = [&] {
    try {
      return build(d, o.out);
    } catch (const std::exception& e) {
      link.send_error("bad_case", e.what());
      throw;
    }
  }();
  dem::SnapshotFile file(fs::path(o.out) / "dem.h5");
  file.write(s, d.output_contacts);
  map_cfg.threads = s.threads(); // the map and fluid force run on the DEM's threads

  auto expect = [&](coupler::MessageType type) {
    coupler::Message m = link.receive();
    if (m.type == coupler::MessageType::Bye) {
      coupler::Message bye(coupler::MessageType::Bye, o.name);
      bye.set("reason", std::string("requested"));
      link.send(bye);
      throw std::runtime_error("cosim ended the run (BYE " +
                               (m.has("reason") ? m.get("reason") : std::string()) + ")");
    }
    if (m.type != type) {
      link.send_error("unexpected", std::string("expected ") + std::string(to_string(type)) +
                                        ", got " + std::string(to_string(m.type)));
      throw std::runtime_error("unexpected " + std::string(to_string(m.type)));
    }
    return m;
  };

  const coupler::CouplingMesh mesh = coupler::read_mesh_message(expect(coupler::MessageType::Mesh));
  {
    coupler::Message ready(coupler::MessageType::Ready, o.name);
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(mesh.hash()));
    ready.set("hash", std::string(hex));
    link.send(ready);
  }
  // The particles onto the mesh (src/coupling, docs/COUPLING.md); the force of a window comes
  // from the map sent at its start and is reported in the next POROSITY, as cosim's
  // action_reaction check expects.
  const dem::coupling::MeshLocator locator(mesh);
  const std::vector<double> areas = mesh.triangle_areas();
  std::array<double, 2> fluid_force{0.0, 0.0}; // N, applied during the last window
  std::int64_t n_outside = 0;                  // particles that got no fluid force last window
  dem::coupling::Shapes shapes;
  dem::coupling::PorosityMap map;
  std::vector<std::int32_t> last_centre; // by particle id: its centre triangle in the last map
  // Compute seconds of the window that this POROSITY ends (cosim's cost-of-coupling shares):
  // the fluid force of the window and the map sent now, the DEM steps, the dem.h5 writes.
  double map_seconds = 0.0, dem_seconds = 0.0, output_seconds = 0.0; // s
  // The split of the rest (PROTOCOL.md §6.1): PRESSURE decoding, the per-window figures and the
  // message build; and when PRESSURE came out of the Link (steady clock, s), so cosim on the
  // same host can time its hop to the DEM.
  double decode_seconds = 0.0, bookkeeping_seconds = 0.0, pressure_at = -1.0; // s
  double force_seconds = 0.0; // s, the fluid-force part of map_seconds
  using Clock = std::chrono::steady_clock;
  const auto since = [](Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
  };
  const auto clock_seconds = [] {
    return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
  };
  auto send_porosity = [&](std::int64_t k) {
    const auto t0 = Clock::now();
    shapes = dem::coupling::shapes_of(s.particles());
    // Grains move little in a window: the last map's centre triangles start the search.
    const auto& ids = s.particles().id;
    shapes.hint.resize(ids.size());
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const auto id = static_cast<std::size_t>(ids[i]); // a negative id wraps: no hint
      shapes.hint[i] = id < last_centre.size() ? last_centre[id] : -1;
    }
    map = dem::coupling::map_porosity(shapes, locator, areas, map_cfg);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (ids[i] < 0 || ids[i] > (std::int64_t{1} << 26)) // not a dense id: no hint kept
        continue;
      const auto id = static_cast<std::size_t>(ids[i]);
      if (id >= last_centre.size())
        last_centre.resize(id + 1, -1);
      last_centre[id] = map.centre_tri[i];
    }
    map_seconds += since(t0);
    const auto t_book = Clock::now();
    coupler::PorosityData pd;
    pd.porosity = map.porosity;
    // The exact particle area inside the mesh whatever the map, less the clamped solid
    // (counted apart): cosim compares it with sum_e (1 - phi_e) A_e, so a cheap map's error
    // shows instead of hiding.
    pd.ledger["solid_area"] = map.ledger_solid_area();
    pd.ledger["particle_area_in_mesh"] = map.particle_area_in_mesh;
    pd.ledger["mapped_area"] = map.mapped_area;
    pd.ledger["clamped_area"] = map.clamped_area;
    pd.ledger["n_clamped"] = static_cast<double>(map.n_clamped);
    pd.ledger["n_outside_mesh"] = static_cast<double>(n_outside);
    // Inventory: n_initial = n_particles (in the domain now) + n_removed (the sink) + n_left.
    double n_sink = 0.0, n_out = 0.0, removed_area = 0.0;
    for (const dem::Removal& r : s.removals())
      if (r.reason == dem::RemovalReason::Sink) {
        n_sink += 1.0;
        removed_area += std::numbers::pi * r.radius * r.radius;
      } else {
        n_out += 1.0;
      }
    pd.ledger["removed_area"] = removed_area;
    pd.ledger["n_bond_breaks"] = static_cast<double>(s.bonds().breaks.size());
    pd.ledger["n_bonds"] = static_cast<double>(s.bonds().size());
    pd.ledger["n_initial"] = static_cast<double>(s.n_initial());
    pd.ledger["n_particles"] = static_cast<double>(s.particles().size());
    pd.ledger["n_removed"] = n_sink;
    pd.ledger["n_left"] = n_out;
    pd.ledger["fluid_force_x"] = fluid_force[0];
    pd.ledger["fluid_force_y"] = fluid_force[1];
    pd.ledger["thickness"] = s.settings().thickness;
    const dem::EnergyLedger l = s.ledger();
    pd.ledger["kinetic"] = l.kinetic;
    pd.ledger["energy_balance"] = l.balance();
    coupler::Message pm = coupler::make_porosity_message(pd, k, s.time(), o.name);
    pm.set("stats.map_seconds", map_seconds);
    pm.set("stats.dem_seconds", dem_seconds + output_seconds);
    pm.set("stats.output_seconds", output_seconds);
    pm.set("stats.force_seconds", force_seconds);
    pm.set("stats.decode_seconds", decode_seconds);
    pm.set("stats.bookkeeping_seconds", bookkeeping_seconds + since(t_book));
    if (pressure_at >= 0.0)
      pm.set("stats.pressure_at", pressure_at);
    map_seconds = dem_seconds = output_seconds = decode_seconds = bookkeeping_seconds = 0.0;
    force_seconds = 0.0;
    pm.set("stats.sent_at", clock_seconds()); // last: the hop to cosim starts here
    link.send(pm);
  };
  auto apply_fluid_force = [&](const std::vector<double>& pressure) {
    const auto t0 = Clock::now();
    std::vector<double> fx, fy;
    const auto grad = dem::coupling::pressure_gradients(mesh, pressure);
    fluid_force =
        dem::coupling::fluid_forces(shapes, map, grad, s.settings().thickness, map_cfg.fluid_force,
                                    fx, fy, &n_outside, map_cfg.threads);
    force_seconds += since(t0);
    map_seconds += since(t0);
    // A snapshot was just written of this very state (the window starts on an output step):
    // it gets the force, so the force per grain can be checked against the grain's position.
    if (s.step_index() % d.output_every == 0) {
      const auto t1 = Clock::now();
      file.add_fluid_force(fx, fy);
      output_seconds += since(t1);
    }
    const auto t2 = Clock::now();
    s.set_external_forces(std::move(fx), std::move(fy));
    bookkeeping_seconds += since(t2);
  };
  std::size_t breaks_seen = 0;
  try {
    for (std::int64_t k = 0; k < windows; ++k) {
      send_porosity(k);
      const coupler::Message pm = expect(coupler::MessageType::Pressure);
      pressure_at = clock_seconds();
      const auto t_decode = Clock::now();
      const coupler::PressureData pressure =
          coupler::read_pressure_message(pm, mesh.n_nodes(), mesh.n_tags());
      decode_seconds += since(t_decode);
      // The fluid force of this window from the map just sent, then advance the window.
      apply_fluid_force(pressure.pressure);
      for (std::int64_t n = 0; n < every;) {
        const std::int64_t chunk =
            std::min(every - n, d.output_every - s.step_index() % d.output_every);
        const auto t0 = Clock::now();
        s.run(chunk);
        dem_seconds += since(t0);
        n += chunk;
        if (s.step_index() % d.output_every == 0) {
          const auto t1 = Clock::now();
          file.write(s, d.output_contacts);
          report_breaks_and_sand(s, breaks_seen); // into dem.log, as in a standalone run
          output_seconds += since(t1);
        }
      }
    }
  } catch (const dem::InstabilityError& e) {
    file.write(s, d.output_contacts);
    link.send_error("unstable", e.what());
    std::fprintf(stderr, "dem_solver: %s\n", e.what());
    return 3;
  }
  send_porosity(windows);
  file.write(s, d.output_contacts);
  report_breaks_and_sand(s, breaks_seen);
  print_ledger(s);
  // Wait for cosim's BYE and answer it.
  for (;;) {
    coupler::Message m = link.receive();
    if (m.type == coupler::MessageType::Bye) {
      coupler::Message bye(coupler::MessageType::Bye, o.name);
      bye.set("reason", std::string("done"));
      link.send(bye);
      break;
    }
  }
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  try {
    const Options o = parse(argc, argv);
    if (!o.standalone.empty())
      return run_standalone(o);
    if (!o.endpoint.empty()) {
      if (o.case_file.empty())
        throw std::invalid_argument("--cosim needs --case CASE.toml");
      return run_cosim(o);
    }
    usage();
    return 2;
  } catch (const coupler::CaseError& e) {
    std::fprintf(stderr, "dem_solver: %s\n", e.what());
    return 2;
  } catch (const dem::InputError& e) {
    std::fprintf(stderr, "dem_solver: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dem_solver: error: %s\n", e.what());
    return 1;
  }
}
