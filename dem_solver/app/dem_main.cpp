// dem_solver: the 2-D DEM, alone or as the "dem" participant of cosim.
//
// Sample runs (the tests run these):
//   dem_solver --standalone cases/dem_settle/case.toml --out out/dem_settle
//   dem_solver --standalone bench/dem_vs_lammps/case.toml --out /tmp/b --warmup-steps 500
//   cosim run cases/radial_well/case.toml  (cosim starts:
//     dem_solver --cosim ipc://... --name dem --case /abs/case.toml --out /abs/out)
//
// 1. read the case ([dem], schema coupler/case/schema/dem.toml); 2. generate the packing if asked;
// 3. set up the System (dt, kernel, neighbour list) and print dt/dt_crit; 4. run, writing
// dem.h5 + dem.xdmf; 5. print the energy ledger and the speed.

#include "coupler/case_file.hpp"
#include "coupler/coupling_mesh.hpp"
#include "coupler/participant.hpp"
#include "dem/checkpoint.hpp"
#include "dem/coupling/exchange_interval.hpp"
#include "dem/coupling/mesh_locator.hpp"
#include "dem/coupling/porosity_map.hpp"
#include "dem/coupling/window_exchange.hpp"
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
#include <fstream>
#include <gnu/libc-version.h>
#include <iostream>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <sys/resource.h>
#include <thread>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

struct Options {
  std::string standalone, endpoint, name = "dem", case_file, out = ".";
  std::string check;     // --check CASE: build what a run would start from, without a step
  std::string restart;   // --restart DIR: continue from DIR/dem.ckpt (cosim passes it)
  std::string keys;      // --keys DIR: CURVE keys, dem.key and cosim.pub (cosim passes it)
  long long warmup = -1; // steps excluded from the timing (benchmarks)
  long long steps = -1;  // overrides dem.time.steps
  int threads = -1;      // overrides dem.threads
};

void usage() {
  std::cerr << "usage: dem_solver --standalone CASE.toml --out DIR [--steps N] [--threads N]"
               " [--warmup-steps N]\n"
               "       dem_solver --cosim ENDPOINT --name NAME --case CASE.toml --out DIR"
               " [--restart CHECKPOINT] [--keys KEYDIR]\n"
               "       dem_solver --check CASE.toml\n";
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
    if (a == "--standalone") {
      o.standalone = value();
    } else if (a == "--check") {
      o.check = value();
    } else if (a == "--cosim") {
      o.endpoint = value();
    } else if (a == "--name") {
      o.name = value();
    } else if (a == "--case") {
      o.case_file = value();
    } else if (a == "--out") {
      o.out = value();
    } else if (a == "--restart") {
      o.restart = value();
    } else if (a == "--keys") {
      o.keys = value();
    } else if (a == "--warmup-steps") {
      o.warmup = std::stoll(value());
    } else if (a == "--steps") {
      o.steps = std::stoll(value());
    } else if (a == "--threads") {
      o.threads = std::stoi(value());
    } else if (a == "--help" || a == "-h") {
      usage();
      std::exit(0);
    } else {
      usage();
      throw std::invalid_argument("unknown option " + a);
    }
  }
  return o;
}

// The scene cache's file for this case, or empty: with SANDCOSIM_SCENE_CACHE=DIR set, a
// generated packing (and its loading) is kept in DIR under a key made of the case's [dem]
// table without [dem.bonds], this binary's bytes and the C library's version, and a run
// whose key is there starts from it instead of building it (a sweep over bond strengths or
// fluid couplings builds each scene once). `key` gets the key's text (the file holds it too).
fs::path scene_cache_file(const coupler::Case& c, const dem::DemCase& d, std::string& key) {
  const char* dir = std::getenv("SANDCOSIM_SCENE_CACHE");
  if (!dir || !*dir || !d.packing) {
    return {};
  }
  // FNV-1a, 64 bits: a name for the file; the key itself is compared on reading.
  const auto fnv = [](const char* p, std::size_t n, std::uint64_t h) {
    for (std::size_t k = 0; k < n; ++k) {
      h = (h ^ static_cast<unsigned char>(p[k])) * 0x100000001b3ull;
    }
    return h;
  };
  constexpr std::uint64_t kBasis = 0xcbf29ce484222325ull;
  std::ifstream exe("/proc/self/exe", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(exe)), std::istreambuf_iterator<char>());
  if (bytes.empty()) { // without the binary in the key a scene of another build could be taken
    std::fprintf(stderr, "dem_solver: warning: SANDCOSIM_SCENE_CACHE is set but /proc/self/exe "
                         "cannot be read; the scene is built and not kept\n");
    return {};
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%016llx",
                static_cast<unsigned long long>(fnv(bytes.data(), bytes.size(), kBasis)));
  key = std::string("dem_solver ") + buf + " (" + std::to_string(bytes.size()) + " bytes), glibc " +
        gnu_get_libc_version() + "\n" + dem::scene_text(c);
  std::snprintf(buf, sizeof buf, "%016llx",
                static_cast<unsigned long long>(fnv(key.data(), key.size(), kBasis)));
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    std::fprintf(stderr,
                 "dem_solver: warning: SANDCOSIM_SCENE_CACHE=%s: %s; the scene is built "
                 "and not kept\n",
                 dir, ec.message().c_str());
    return {};
  }
  return fs::path(dir) / (std::string("scene-") + buf + ".bin");
}

// "1.2 s" for a stage built here, or where it came from.
std::string took(bool cached, double seconds) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", seconds);
  return cached ? std::string("from the scene cache") : std::string(buf);
}

// Turns the case into a ready System (generating and saving the packing first if asked, or
// taking it from the scene cache: `cache` and `key` from scene_cache_file).
dem::System build(dem::DemCase& d, const fs::path& out, const fs::path& cache = {},
                  const std::string& key = {}) {
  std::optional<dem::ConfinedState> confined;
  if (d.packing) {
    const auto t0 = std::chrono::steady_clock::now();
    std::optional<dem::BuiltScene> cached;
    if (!cache.empty()) {
      try {
        cached = dem::read_scene(cache, key);
      } catch (const std::exception& e) { // a cache is a convenience: build it again
        std::fprintf(stderr, "dem_solver: warning: %s; building the scene again\n", e.what());
      }
    }
    dem::PackingResult pr =
        cached ? std::move(cached->packing)
               : dem::make_packing(*d.packing, d.law, d.settings, d.domain, d.walls, d.density);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    dem::BuiltScene made; // what the cache keeps of a scene built here
    if (!cache.empty() && !cached) {
      made.packing = pr;
    }
    d.particles = std::move(pr.particles);
    d.walls = std::move(pr.walls);
    std::fprintf(stderr,
                 "dem_solver: packing of %zu grains (%zu polygons) settled in %lld steps (%s), "
                 "solid fraction %.3f, kinetic energy per grain %.3g J\n",
                 d.particles.size(), d.particles.polygons.size(), static_cast<long long>(pr.steps),
                 took(cached.has_value(), secs).c_str(), pr.solid_fraction,
                 pr.kinetic_per_particle);
    // The overlap check guards states a user brings; a state this program made under load
    // overlaps by what the load asks for (F / kn), so only a broken one is refused here.
    d.settings.overlap_tolerance = std::max(d.settings.overlap_tolerance, 0.5);
    dem::System tmp(d.particles, d.walls, d.domain, d.law, d.settings);
    tmp.setup();
    const fs::path file = out / d.packing_output;
    dem::write_packing(file, tmp);
    std::fprintf(stderr, "dem_solver: packing written to %s\n", file.c_str());
    if (d.confinement) {
      const auto t1 = std::chrono::steady_clock::now();
      if (cached && cached->confined) {
        confined = std::move(cached->confined);
      } else {
        dem::PackingResult packed{d.particles, d.walls, 0, 0.0, 0.0};
        confined = dem::confine(*d.packing, *d.confinement, packed, d.law, d.settings, d.domain);
      }
      const dem::ConfinedState& cs = *confined;
      std::fprintf(
          stderr,
          "dem_solver: loaded by %zu arcs (sigma_0 = %.4g Pa: %.4g N each on the ring's "
          "inner face b = %.4g m) in %lld steps (%s), kinetic / elastic energy "
          "%.2e; the hole held by %zu grains\n",
          cs.groups.size(), d.confinement->stress, cs.arc_force, cs.boundary_radius,
          static_cast<long long>(cs.steps),
          took(cached.has_value(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count())
              .c_str(),
          cs.kinetic / std::max(cs.elastic, 1e-300), cs.support.ids.size());
      if (cs.outer_wall_force > 0.05 * cs.arc_force * static_cast<double>(cs.groups.size())) {
        std::fprintf(stderr,
                     "dem_solver: warning: the ring still rests on the outer wall with %.4g N "
                     "(the arcs push with %.4g N in all): the packing's own pressure exceeds "
                     "sigma_0; raise dem.confinement.stress or pack fewer grains "
                     "(dem.packing.n)\n",
                     cs.outer_wall_force, cs.arc_force * static_cast<double>(cs.groups.size()));
      }
      for (const dem::RingStress& r : cs.stress) {
        std::fprintf(stderr,
                     "dem_solver:   stress in %.4g-%.4g m (%zu grains): radial %.4g Pa (%.3f "
                     "sigma_0), hoop %.4g Pa (%.3f sigma_0)\n",
                     r.r_min, r.r_max, r.grains, r.radial, r.radial / d.confinement->stress, r.hoop,
                     r.hoop / d.confinement->stress);
      }
      // The run starts from this state, the project's own: its check on initial overlaps
      // (meant for a user's input) must take it, and the user hears where it is deep.
      if (cs.largest_overlap > d.settings.overlap_tolerance) {
        std::fprintf(stderr,
                     "dem_solver: warning: after loading, grains %lld and %lld overlap by %.3f of "
                     "the smaller radius (more than dem.time.overlap_tolerance = %.3g; the run "
                     "accepts the loaded state as it is): usually a grain wedged where two arcs' "
                     "ends close in on it as the ring contracts\n",
                     static_cast<long long>(cs.overlap_id_i),
                     static_cast<long long>(cs.overlap_id_j), cs.largest_overlap,
                     d.settings.overlap_tolerance);
        d.settings.overlap_tolerance = std::min(1.0, 1.05 * cs.largest_overlap);
      }
      d.particles = cs.particles;
      d.walls = cs.walls;
    }
    if (!cache.empty() && !cached) {
      made.confined = confined;
      try {
        dem::write_scene(cache, key, made);
        std::fprintf(stderr, "dem_solver: scene kept in the cache as %s\n", cache.c_str());
      } catch (const std::exception& e) { // the run goes on without keeping it
        std::fprintf(stderr, "dem_solver: warning: the scene is not kept: %s\n", e.what());
      }
    }
  }
  dem::System s(std::move(d.particles), d.walls, d.domain, d.law, d.settings);
  if (d.bonds.enabled()) {
    s.set_bond_law(d.bonds);
  }
  for (const dem::BoundaryGroup& g : d.groups) {
    s.add_group(g);
  }
  if (confined) {
    for (const dem::BoundaryGroup& g : confined->groups) {
      s.add_group(g);
    }
    s.set_support(confined->support);
    s.adopt_contact_history(confined->history);
  }
  s.set_sink(d.sink, d.limit);
  s.setup();
  if (s.cut_by_sink() > 0) {
    std::fprintf(stderr,
                 "dem_solver: the sink (radius %.4g m) cut %zu grains (%.4g kg) out of the initial "
                 "state: they start inside the perforation, so they are neither in the "
                 "inventory nor produced sand\n",
                 d.sink.radius, s.cut_by_sink(), s.cut_by_sink_mass());
  }
  if (s.bonds().law.enabled() || !s.groups().empty() || d.sink.enabled) {
    std::fprintf(stderr, "dem_solver: %zu bonds, %zu boundary groups, sink %s\n", s.bonds().size(),
                 s.groups().size(), d.sink.enabled ? "on" : "off");
  }
  std::fprintf(stderr,
               "dem_solver: %zu particles, %zu walls, law %s, %d thread(s); dt = %.4g s, "
               "dt_crit = %.4g s, dt/dt_crit = %.3f\n",
               s.particles().size(), s.walls().size(), s.law().describe().c_str(), s.threads(),
               s.dt(), s.dt_crit(), s.dt() / s.dt_crit());
  return s;
}

// A System continued from a checkpoint: the case's law, settings, bond law, sink and limit,
// the checkpoint's particles, walls, bonds, groups, support and history (checkpoint.hpp).
dem::System resume(const dem::DemCase& d, const fs::path& file,
                   std::map<std::string, double>& saved) {
  dem::RunState st;
  dem::read_checkpoint(file, st, saved);
  dem::System s(dem::Particles{}, st.walls, d.domain, d.law, d.settings);
  if (d.bonds.enabled()) {
    s.set_bond_law(d.bonds);
  }
  s.set_sink(d.sink, d.limit);
  const double t = st.time;
  s.resume(std::move(st));
  std::fprintf(stderr,
               "dem_solver: resumed from %s at t = %.6g s (step %lld): %zu particles, %zu bonds, "
               "%zu boundary groups; dt = %.4g s\n",
               file.c_str(), t, static_cast<long long>(s.step_index()), s.particles().size(),
               s.bonds().size(), s.groups().size(), s.dt());
  return s;
}

// The confined scene's stress, in rings from two grain diameters off the hole to the ring,
// with every snapshot (/stress of dem.h5): the in-situ stress and the hoop stress at the hole.
void watch_stress(dem::SnapshotFile& file, const dem::DemCase& d) {
  if (!d.confinement || !d.packing) {
    return;
  }
  const dem::PackingSpec& p = *d.packing;
  const double layer = dem::boundary_layer(*d.confinement, p);
  file.set_stress_rings(p.center_x, p.center_y, p.inner_radius + 2.0 * p.radius_max,
                        p.outer_radius - layer - 4.0 * p.radius_max, 6);
}

// Breaks since the last call and the produced (sink) and left masses so far, one line.
void report_breaks_and_sand(const dem::System& s, std::size_t& breaks_seen) {
  const auto& b = s.bonds().breaks;
  const bool any_removal_source = !s.removals().empty() || s.n_initial() != s.particles().size();
  if (!s.bonds().law.enabled() && !any_removal_source) {
    return;
  }
  std::size_t tensile = 0, shear = 0;
  for (std::size_t k = breaks_seen; k < b.size(); ++k) {
    (b[k].mode == dem::BreakMode::Tensile ? tensile : shear)++;
  }
  breaks_seen = b.size();
  double produced = 0.0, left = 0.0;
  std::size_t n_produced = 0, n_left = 0;
  for (const dem::Removal& r : s.removals()) {
    if (r.reason == dem::RemovalReason::Sink) {
      produced += r.mass;
      ++n_produced;
    } else {
      left += r.mass;
      ++n_left;
    }
  }
  std::fprintf(stderr,
               "dem_solver: t = %.6g s: %zu bonds broke (%zu tensile, %zu shear), %zu intact; "
               "produced sand %.6g kg (%zu particles), left the domain %.6g kg (%zu)\n",
               s.time(), tensile + shear, tensile, shear, s.bonds().size(), produced, n_produced,
               left, n_left);
}

// Where the memory is: the state's main parts (their capacities) per particle and per list
// entry, and the process's peak resident set (the rest: libraries, output buffers, the map).
void print_memory(const dem::System& s) {
  const std::size_t n = s.particles().size();
  if (n == 0) {
    return;
  }
  const dem::System::Memory m = s.memory();
  const auto entries = static_cast<double>(std::max<std::size_t>(1, s.neighbors().n_entries()));
  const double per = static_cast<double>(n);
  struct rusage usage {};
  ::getrusage(RUSAGE_SELF, &usage);
  const double peak = static_cast<double>(usage.ru_maxrss) * 1024.0; // bytes
  std::printf("dem_solver: memory: particles %.0f B each, kernel records %.0f B each, neighbour "
              "list %.0f B per entry (%.2f entries per particle, both builds' lists and buffers), "
              "bonds %.0f B per particle; peak resident %.1f MiB, %.0f B per particle\n",
              static_cast<double>(m.particles) / per, static_cast<double>(m.bodies) / per,
              static_cast<double>(m.neighbor_list) / entries, entries / per,
              static_cast<double>(m.bonds) / per, peak / 1048576.0, peak / per);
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

// [dem.lab]: the virtual laboratory test, its curve to lab.csv, its peak on stdout.
int run_lab(const dem::DemCase& d, const fs::path& out) {
  const auto t0 = std::chrono::steady_clock::now();
  const dem::LabTestResult r =
      dem::lab_test(*d.packing, *d.lab, d.law, d.bonds, d.settings, d.domain, d.walls, d.density);
  std::ofstream csv(out / "lab.csv");
  csv << "time_s,axial_stress_Pa,lateral_stress_Pa,axial_strain,bonds_broken\n";
  for (std::size_t k = 0; k < r.time.size(); ++k) {
    csv << r.time[k] << ',' << r.axial_stress[k] << ',' << r.lateral_stress[k] << ','
        << r.axial_strain[k] << ',' << r.bonds_broken[k] << '\n';
  }
  std::printf("dem_solver: lab test: %zu bonds made under sigma_0 = %.4g Pa; %s at deviator "
              "q_f = %.6g Pa (%.4g sigma_0; axial stress %.4g Pa), axial strain %.3g; %zu bonds "
              "broken; %.1f s; curve in %s\n",
              r.bonds, d.lab->stress, r.failed ? "failed" : "intact", r.peak_deviator,
              r.peak_deviator / d.lab->stress, r.peak_axial_stress,
              r.axial_strain.empty() ? 0.0 : r.axial_strain.back(),
              r.bonds_broken.empty() ? 0 : r.bonds_broken.back(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              (out / "lab.csv").c_str());
  return 0;
}

// --check: everything a run refuses at start-up, without a step: the case's keys, the
// particles (a lattice built, a particles file read), the groups, bonds, sink and limit, the
// overlap and time-step checks of System::setup. A packing is grown by stepping, so only its
// settings are checked (read_dem_case); cosim check runs this for its DEM participant.
int run_check(const Options& o) {
  const coupler::Case c = coupler::Case::load(o.check);
  dem::DemCase d = dem::read_dem_case(c);
  if (d.packing || d.lab) {
    std::printf("%s: DEM OK (a packing of %zu grains to grow: its settings checked)\n",
                o.check.c_str(), d.packing ? static_cast<std::size_t>(d.packing->n) : 0u);
    return 0;
  }
  dem::System s(std::move(d.particles), d.walls, d.domain, d.law, d.settings);
  if (d.bonds.enabled()) {
    s.set_bond_law(d.bonds);
  }
  for (const dem::BoundaryGroup& g : d.groups) {
    s.add_group(g);
  }
  s.set_sink(d.sink, d.limit);
  s.setup();
  std::printf("%s: DEM OK (%zu particles, %zu walls, %zu bonds, %zu groups; dt = %.4g s, "
              "dt/dt_crit = %.3f)\n",
              o.check.c_str(), s.particles().size(), s.walls().size(), s.bonds().size(),
              s.groups().size(), s.dt(), s.dt() / s.dt_crit());
  return 0;
}

int run_standalone(const Options& o) {
  const coupler::Case c = coupler::Case::load(o.standalone);
  dem::DemCase d = dem::read_dem_case(c);
  if (o.threads >= 0) {
    d.settings.threads = o.threads;
  }
  if (d.lab) {
    fs::create_directories(o.out);
    return run_lab(d, o.out);
  }
  const long long steps = o.steps >= 0 ? o.steps : d.steps;
  fs::create_directories(o.out);
  std::string key;
  const fs::path cache = scene_cache_file(c, d, key);
  dem::System s = build(d, o.out, cache, key);
  dem::SnapshotFile file(fs::path(o.out) / "dem.h5");
  watch_stress(file, d);
  file.write(s, d.output_contacts);
  std::size_t breaks_seen = 0;
  const bool tty = d.progress && ::isatty(2);
  auto t_start = std::chrono::steady_clock::now(), t_print = t_start;
  long long timed_from = o.warmup > 0 ? o.warmup : 0;
  auto t_timed = t_start;
  // The phase seconds and list builds at the start of the timed steps (after a warm-up).
  double neighbors0 = 0.0, forces0 = 0.0, integrate0 = 0.0;
  std::size_t builds0 = 0;
  try {
    // run() in chunks (it fuses the kicks); chunks end at snapshots, the warm-up and progress.
    for (long long k = 0; k < steps;) {
      if (k == timed_from) {
        t_timed = std::chrono::steady_clock::now();
        neighbors0 = s.seconds_neighbors, forces0 = s.seconds_forces;
        integrate0 = s.seconds_integrate, builds0 = s.neighbors().n_builds();
      }
      long long n = std::min<long long>({steps - k, d.output_every - k % d.output_every, 256});
      if (k < timed_from) {
        n = std::min(n, timed_from - k);
      }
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
    if (tty) {
      std::fprintf(stderr, "\n");
    }
    file.write(s, d.output_contacts);
    std::fprintf(stderr, "dem_solver: %s\n", e.what());
    return 3;
  }
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_timed).count();
  if (tty) {
    std::fprintf(stderr, "\n");
  }
  file.write(s, d.output_contacts);
  report_breaks_and_sand(s, breaks_seen);
  print_ledger(s);
  const long long timed = steps - timed_from;
  if (timed > 0) {
    const double ps = static_cast<double>(s.particles().size()) * static_cast<double>(timed);
    const std::size_t builds = s.neighbors().n_builds() - builds0;
    const double neighbors = s.seconds_neighbors - neighbors0;
    std::printf("dem_solver: %zu particles, %lld steps, %.3f s, %.2f M particle-steps/s "
                "(neighbours %.4g s, forces %.2f s, integration %.2f s, %zu list builds",
                s.particles().size(), timed, secs, ps / secs / 1e6, neighbors,
                s.seconds_forces - forces0, s.seconds_integrate - integrate0, builds);
    if (builds > 0 && s.particles().size() > 0) {
      std::printf(", %.0f ns per particle per build",
                  1e9 * neighbors / static_cast<double>(builds) /
                      static_cast<double>(s.particles().size()));
    }
    if (s.kernel_steps > 0) {
      std::printf(", vectorised pair pass in %.0f %% of steps",
                  100.0 * static_cast<double>(s.vectorised_steps) /
                      static_cast<double>(s.kernel_steps));
    }
    std::printf(")");
    // The work per particle-step follows the contacts: the same scene at another size or
    // another moment can cost more per particle-step because more of its pairs touch.
    if (!s.particles().has_polygons() && s.particles().size() > 0) {
      std::printf("; coordination number at the end %.3f",
                  2.0 * static_cast<double>(s.disc_contacts()) /
                      static_cast<double>(s.particles().size()));
    }
    std::printf("\n");
    print_memory(s);
  }
  std::fprintf(stderr, "dem_solver: wrote %d snapshots to %s\n", file.n_snapshots(),
               (fs::path(o.out) / "dem.h5").c_str());
  return 0;
}

// %.17g: a double as text that reads back to the same double.
std::string shortest(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The porosity map stands for a porous medium only where a triangle holds a few grains and the
// mesh still resolves the grains' arrangement: warns when the median triangle size h (the side
// of the equilateral triangle of its area) against the grains' equivalent diameter d is below 2
// (about two grains per triangle: porosity jumps between 0 and 1 as one grain moves) or above
// 20 (a cavity of a few grains is invisible to the fluid). docs/STABILITY.md.
void warn_mesh_scale(const coupler::CouplingMesh& mesh, const dem::System& s) {
  const std::size_t n = s.particles().size();
  if (n == 0 || mesh.n_triangles() == 0) {
    return;
  }
  std::vector<double> h;
  for (double a : mesh.triangle_areas()) {
    h.push_back(std::sqrt(4.0 * a / std::sqrt(3.0)));
  }
  std::nth_element(h.begin(), h.begin() + static_cast<std::ptrdiff_t>(h.size() / 2), h.end());
  const double h_med = h[h.size() / 2];
  const double d = 2.0 * std::sqrt(s.solid_area() / static_cast<double>(n) / std::numbers::pi);
  const double ratio = h_med / d;
  std::fprintf(stderr,
               "dem_solver: fluid mesh h = %.3g m (median), grains d = %.3g m: h/d = %.3g\n", h_med,
               d, ratio);
  if (ratio < 2.0) {
    std::fprintf(stderr,
                 "dem_solver: warning: h/d = %.3g < 2: a triangle holds about one grain, so its "
                 "porosity jumps between 0 and 1 as grains move (a porous-medium porosity needs "
                 "several); coarsen the fluid mesh (flow.mesh sizes) to h >= 2 d = %.3g m\n",
                 ratio, 2.0 * d);
  } else if (ratio > 20.0) {
    std::fprintf(stderr,
                 "dem_solver: warning: h/d = %.3g > 20: the fluid mesh cannot see a cavity of a "
                 "few grains; refine it (flow.mesh sizes) to h <= 20 d = %.3g m\n",
                 ratio, 20.0 * d);
  }
}

// A grain wholly off the fluid mesh takes no fluid force and counts in no triangle's porosity
// (dem_solver's totals.n_outside_mesh each window). At the start of a run that is mostly a
// mesh and a packing that do not overlay (flow.mesh against dem.packing or dem.particles),
// which would otherwise go on silently without the fluid there; a case whose mesh covers part
// of the packing by design says dem.coupling.off_mesh = "allow".
void check_grains_off_mesh(const coupler::Case& c, const coupler::CouplingMesh& mesh,
                           const dem::System& s) {
  const std::string mode = c.get_string("dem.coupling.off_mesh");
  const dem::Particles& p = s.particles();
  if (mode == "allow" || p.size() == 0 || mesh.n_triangles() == 0) {
    return;
  }
  const dem::coupling::MeshLocator loc(mesh);
  std::vector<std::int32_t> touched;
  std::size_t off = 0;
  double off_area = 0.0;
  double gx0 = p.x[0], gx1 = p.x[0], gy0 = p.y[0], gy1 = p.y[0];
  for (std::size_t k = 0; k < p.size(); ++k) {
    gx0 = std::min(gx0, p.x[k]), gx1 = std::max(gx1, p.x[k]);
    gy0 = std::min(gy0, p.y[k]), gy1 = std::max(gy1, p.y[k]);
    // A polygon within its bounding circle (radius): off the mesh if that circle is.
    loc.triangles_overlapping_disc(p.x[k], p.y[k], p.radius[k], touched);
    if (!touched.empty()) {
      continue;
    }
    ++off;
    const dem::Polygon* poly = p.polygon_at(k);
    off_area += poly ? poly->area : std::numbers::pi * p.radius[k] * p.radius[k];
  }
  if (off == 0) {
    return;
  }
  double mx0 = mesh.xy[0], mx1 = mesh.xy[0], my0 = mesh.xy[1], my1 = mesh.xy[1];
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    mx0 = std::min(mx0, mesh.xy[2 * i]), mx1 = std::max(mx1, mesh.xy[2 * i]);
    my0 = std::min(my0, mesh.xy[2 * i + 1]), my1 = std::max(my1, mesh.xy[2 * i + 1]);
  }
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%zu of %zu grains (%.3g %% of the solid area) lie wholly off the fluid mesh at "
                "t = %.6g s: they take no fluid force and count in no triangle's porosity. The "
                "grains' centres span x %.4g..%.4g m, y %.4g..%.4g m; the mesh "
                "(flow.mesh) x %.4g..%.4g m, y %.4g..%.4g m, with its holes",
                off, p.size(), 100.0 * off_area / s.solid_area(), s.time(), gx0, gx1, gy0, gy1, mx0,
                mx1, my0, my1);
  std::string what = buf;
  // A mesh written in mm (or the grains in mm) misses every grain by a factor of 1000.
  const double grains = std::max(gx1 - gx0, gy1 - gy0);
  const double ratio = grains > 0.0 ? std::max(mx1 - mx0, my1 - my0) / grains : 1.0;
  if (ratio > 100.0 || ratio < 0.01) {
    std::snprintf(buf, sizeof buf,
                  "; the mesh is %.3g times the packing's size: both are read in m (a mesh "
                  "drawn in mm is 1000 times too large)",
                  ratio);
    what += buf;
  }
  if (mode == "refuse") {
    throw coupler::CaseError(c.path().string(), c.line("dem.coupling.off_mesh"),
                             "dem.coupling.off_mesh", "inconsistent", "is \"refuse\" and " + what);
  }
  std::fprintf(stderr,
               "dem_solver: warning: %s (dem.coupling.off_mesh = \"allow\" if the mesh covers "
               "part of the packing by design)\n",
               what.c_str());
}

int run_cosim(const Options& o) {
  const coupler::Case c = coupler::Case::load(o.case_file);
  dem::DemCase d = dem::read_dem_case(c);
  if (o.threads >= 0) {
    d.settings.threads = o.threads;
  }
  fs::create_directories(o.out);
  dem::coupling::CouplingSettings map_cfg = dem::coupling::read_coupling_settings(c);
  coupler::ParticipantArgs args;
  args.endpoint = o.endpoint;
  args.name = o.name;
  args.case_file = o.case_file;
  args.out_dir = o.out;
  args.restart = o.restart;
  args.keys = o.keys;
  coupler::Participant coupling(
      args, "dem",
      {{"porosity_map", dem::coupling::to_string(map_cfg.porosity_map)},
       {"fluid_force", dem::coupling::to_string(map_cfg.fluid_force)},
       {"seepage_porosity_limit", shortest(map_cfg.seepage_porosity_limit)},
       {"checkpoint", "1"}});
  const coupler::Message& welcome = coupling.welcome();
  const std::int64_t windows = welcome.get_i64("windows");
  const bool auto_every = welcome.get("exchange_every") == "auto";
  const std::int64_t every = auto_every ? 0 : welcome.get_i64("exchange_every");
  const bool pipelined = welcome.has("scheme") && welcome.get("scheme") == "pipelined";

  // The mesh agreement first: building the scene (a packing, the loading) can take longer
  // than cosim's start-up timeout, which ends at READY; the Link's heartbeats cover the build.
  const coupler::CouplingMesh mesh = coupling.receive_mesh();
  std::map<std::string, double> saved_exchange; // of the checkpoint, on a restart
  dem::System s = [&] {
    try {
      if (!o.restart.empty()) {
        return resume(d, fs::path(o.restart) / "dem.ckpt", saved_exchange);
      }
      std::string key;
      const fs::path cache = scene_cache_file(c, d, key);
      return build(d, o.out, cache, key);
    } catch (const std::exception& e) {
      coupling.send_error("bad_case", e.what());
      throw;
    }
  }();
  const std::int64_t first_window =
      welcome.has("start_window") ? welcome.get_i64("start_window") : 0;
  if (!o.restart.empty() && first_window < 1) {
    throw std::runtime_error("--restart without a start_window in cosim's WELCOME");
  }
  dem::SnapshotFile file(fs::path(o.out) / "dem.h5");
  watch_stress(file, d);
  file.write(s, d.output_contacts);
  // Staggered, the map and the fluid force run on the DEM's threads while they wait; pipelined,
  // on one thread beside them.
  map_cfg.threads = pipelined ? 1 : s.threads();
  warn_mesh_scale(mesh, s);
  if (o.restart.empty()) { // a restart's grains may have left the mesh through its holes
    try {
      check_grains_off_mesh(c, mesh, s);
    } catch (const std::exception& e) {
      coupling.send_error("bad_case", e.what());
      throw;
    }
  }
  // The smallest triangle's size (the side of the equilateral triangle of its area): the
  // scale of a porosity change, for the auto interval and the coupling-interval guide.
  const double h_min = [&] {
    const std::vector<double> areas = mesh.triangle_areas();
    return std::sqrt(4.0 * *std::min_element(areas.begin(), areas.end()) / std::sqrt(3.0));
  }();
  const double move_fraction = auto_every ? welcome.get_f64("auto.displacement") : 0.05;
  // The time the fastest grain needs to move move_fraction x h_min from rest under the fluid
  // force alone (s), for the force last applied; infinite with no force.
  double move_time = std::numeric_limits<double>::infinity();
  // The window schedule: fixed, or chosen by the scene against the smallest triangle's size.
  dem::coupling::ExchangeInterval schedule = [&] {
    if (!auto_every) {
      return dem::coupling::ExchangeInterval::fixed(every, windows);
    }
    dem::coupling::AutoInterval a;
    a.steps = welcome.get_i64("auto.steps");
    a.min = welcome.get_i64("auto.min");
    a.max = welcome.get_i64("auto.max");
    a.displacement = welcome.get_f64("auto.displacement");
    a.force = welcome.get_f64("auto.force");
    auto e = dem::coupling::ExchangeInterval::automatic(a, h_min);
    // The pressure ramp starts and ends at times the case gives: windows end there.
    if (c.has("flow.ramp.start") && c.has("flow.ramp.duration")) {
      const double t0 = c.get_f64("flow.ramp.start"), t1 = t0 + c.get_f64("flow.ramp.duration");
      for (const double t : {t0, t1}) {
        e.add_boundary(static_cast<std::int64_t>(std::llround((t - s.time()) / s.dt())));
      }
    }
    return e;
  }();
  // The fluid force is constant over a window (and lags one more under pipelined): a load
  // ramped in over fewer than 3 windows comes in as steps (case B at 1.05 ms windows, half
  // its 2 ms drawdown ramp: 55 grains staggered and 28 pipelined against 8 at 0.53 ms and
  // below, both schemes; docs/STABILITY.md).
  if (!auto_every && c.has("flow.ramp.duration")) {
    const double ramp = c.get_f64("flow.ramp.duration");
    const double window = static_cast<double>(every) * s.dt();
    if (ramp > 0.0 && window > ramp / 3.0) {
      std::fprintf(stderr,
                   "dem_solver: warning: an exchange window (%.3g s = coupling.exchange_every %lld "
                   "x dt) is longer than a third of flow.ramp.duration (%.3g s): the drawdown "
                   "comes in in fewer than 3 steps of the fluid force%s; lower "
                   "coupling.exchange_every to %lld or less\n",
                   window, static_cast<long long>(every), ramp,
                   pipelined ? " (one window late: coupling.scheme = pipelined)" : "",
                   static_cast<long long>(std::max(1.0, std::floor(ramp / 3.0 / s.dt()))));
    }
  }
  if (pipelined) {
    const unsigned cores = std::thread::hardware_concurrency();
    std::fprintf(stderr, "dem_solver: coupling.scheme = pipelined: exchanges on a second thread\n");
    if (cores > 0 && static_cast<unsigned>(s.threads()) >= cores) {
      std::fprintf(stderr,
                   "dem_solver: warning: %d DEM thread(s) on %u core(s) leave none to the "
                   "exchange thread; dem.threads = %u lets it run beside them\n",
                   s.threads(), cores, cores > 1 ? cores - 1 : 1);
    }
  }

  // The particles onto the mesh (src/coupling, docs/COUPLING.md "Coupling schemes"). The
  // force of an exchange is reported in the next POROSITY, as cosim's action_reaction check
  // expects. Staggered: exchange k runs between windows k-1 and k and window k applies its
  // force. Pipelined: exchange k runs on a second thread during window k, and window k+1
  // applies its force (window 0 waits for exchange 0, window 1 applies it again).
  dem::coupling::WindowExchange exchange(coupling, mesh, map_cfg, s.settings().thickness);
  if (!saved_exchange.empty()) {
    exchange.restore(saved_exchange);
  }
  // Seconds of the window a POROSITY ends (cosim's cost-of-coupling shares): the DEM steps,
  // the dem.h5 writes, the DEM's side of the hand-over (the state copied for the map, the
  // force put in place) and, pipelined, the wait for a force not yet there.
  double dem_seconds = 0.0, output_seconds = 0.0, handoff_seconds = 0.0, wait_seconds = 0.0;
  // Pipelined: how long the DEM polls for a force not ready before it sleeps (ExchangeThread::
  // take): the last window's length, the time the exchange had, at most 5 ms.
  double last_window_seconds = 0.0;
  using Clock = std::chrono::steady_clock;
  const auto since = [](Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
  };
  std::size_t removals_counted = 0;
  double n_sink = 0.0, n_out = 0.0, removed_area = 0.0;
  auto capture = [&](std::int64_t k, std::int64_t steps, bool final) {
    const auto t0 = Clock::now();
    dem::coupling::BoundaryState b;
    b.window = k;
    b.time = s.time();
    b.steps = steps;
    b.final = final;
    // The time scales cosim's coupling-interval guide compares (docs/COUPLING.md).
    b.scales["dt"] = s.dt();
    b.scales["dt_crit"] = s.dt_crit();
    b.scales["h_min"] = h_min;
    b.scales["move_fraction"] = move_fraction;
    if (std::isfinite(move_time)) {
      b.scales["move_time"] = move_time;
    }
    b.shapes = dem::coupling::shapes_of(s.particles());
    b.ids = s.particles().id;
    // Inventory: n_initial = n_particles (in the domain now) + n_removed (the sink) + n_left.
    // The removals only grow: each is counted once, in order (the same sums as a full pass).
    for (; removals_counted < s.removals().size(); ++removals_counted) {
      const dem::Removal& r = s.removals()[removals_counted];
      if (r.reason == dem::RemovalReason::Sink) {
        n_sink += 1.0;
        removed_area += std::numbers::pi * r.radius * r.radius;
      } else {
        n_out += 1.0;
      }
    }
    b.totals["removed_area"] = removed_area;
    b.totals["n_bond_breaks"] = static_cast<double>(s.bonds().breaks.size());
    b.totals["n_bonds"] = static_cast<double>(s.bonds().size());
    b.totals["n_initial"] = static_cast<double>(s.n_initial());
    b.totals["n_particles"] = static_cast<double>(s.particles().size());
    b.totals["n_removed"] = n_sink;
    b.totals["n_left"] = n_out;
    const dem::EnergyLedger l = s.ledger();
    b.totals["kinetic"] = l.kinetic;
    b.totals["energy_balance"] = l.balance();
    handoff_seconds += since(t0);
    b.stats["stats.dem_seconds"] = dem_seconds + output_seconds;
    b.stats["stats.output_seconds"] = output_seconds;
    b.stats["stats.handoff_seconds"] = handoff_seconds;
    if (pipelined) {
      b.stats["stats.wait_seconds"] = wait_seconds;
    } else { // the DEM waits through the whole exchange: its side of it is the DEM's I/O
      b.stats["stats.bookkeeping_seconds"] = handoff_seconds;
    }
    last_window_seconds = dem_seconds + output_seconds;
    dem_seconds = output_seconds = handoff_seconds = wait_seconds = 0.0;
    return b;
  };
  // A checkpoint after exchange k (cosim's PRESSURE named a folder): the state the next window
  // starts from, the list rebuilt and the forces evaluated at it (checkpoint.hpp).
  auto checkpoint_if_asked = [&] {
    if (exchange.checkpoint().empty()) {
      return;
    }
    const auto t0 = Clock::now();
    s.refresh();
    dem::write_checkpoint(fs::path(exchange.checkpoint()) / "dem.ckpt", s, exchange.saved());
    output_seconds += since(t0);
  };
  std::vector<std::int64_t> index_of_id; // scratch: storage index + 1 by id, 0 = gone
  // The fluid force's relative change at the last exchange (exchange_every = "auto"): sum of
  // |F_new - F_old| over the larger of the sums of |F|; < 0 until there is an old force.
  double force_change = -1.0;
  bool had_force = false;
  auto apply = [&](dem::coupling::WindowForce f) {
    const auto t0 = Clock::now();
    const dem::Particles& p = s.particles();
    if (f.ids != p.id) { // re-sorted or removed since the state was taken: by id
      std::vector<double> fx(p.size(), 0.0), fy(p.size(), 0.0);
      index_of_id.assign(index_of_id.size(), 0);
      for (std::size_t i = 0; i < p.size(); ++i) {
        const auto id = static_cast<std::size_t>(p.id[i]);
        if (id >= index_of_id.size()) {
          index_of_id.resize(id + 1, 0);
        }
        index_of_id[id] = static_cast<std::int64_t>(i) + 1;
      }
      for (std::size_t j = 0; j < f.ids.size(); ++j) {
        const auto id = static_cast<std::size_t>(f.ids[j]);
        if (id < index_of_id.size() && index_of_id[id] > 0) {
          fx[static_cast<std::size_t>(index_of_id[id] - 1)] = f.fx[j];
          fy[static_cast<std::size_t>(index_of_id[id] - 1)] = f.fy[j];
        }
      }
      f.fx = std::move(fx);
      f.fy = std::move(fy);
    }
    if (schedule.is_auto() && p.fx_ext.size() == p.size()) {
      double diff = 0.0, mag_new = 0.0, mag_old = 0.0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        diff += std::hypot(f.fx[i] - p.fx_ext[i], f.fy[i] - p.fy_ext[i]);
        mag_new += std::hypot(f.fx[i], f.fy[i]);
        mag_old += std::hypot(p.fx_ext[i], p.fy_ext[i]);
      }
      const double mag = std::max(mag_new, mag_old);
      force_change = !had_force ? -1.0 : mag > 0.0 ? diff / mag : 0.0;
      had_force = true;
    }
    double accel2 = 0.0; // the largest (|F| / m)^2, (m/s^2)^2: one square root, not N hypot
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double im = p.inv_mass[i];
      accel2 = std::max(accel2, (f.fx[i] * f.fx[i] + f.fy[i] * f.fy[i]) * (im * im));
    }
    const double accel = std::sqrt(accel2);
    move_time = accel > 0.0 ? std::sqrt(2.0 * move_fraction * h_min / accel)
                            : std::numeric_limits<double>::infinity();
    s.set_external_forces(std::move(f.fx), std::move(f.fy));
    handoff_seconds += since(t0);
  };
  // A snapshot was just written of this very state (a window starts on an output step): it
  // gets the force the window applies, so the force per grain can be checked against it.
  auto snapshot_force = [&] {
    if (s.step_index() % d.output_every == 0) {
      const auto t1 = Clock::now();
      file.add_fluid_force(s.particles().fx_ext, s.particles().fy_ext);
      output_seconds += since(t1);
    }
  };
  std::size_t breaks_seen = 0;
  std::optional<dem::coupling::ExchangeThread> worker;
  try {
    // Window 0 waits for exchange 0 in both schemes. Pipelined, it runs on the exchange thread
    // already, so that thread's first (cold) map is not the one a window has to hide. Its wait
    // is not counted: cosim times from taking POROSITY(0), and until the other participants'
    // handshake is done it holds that message (the wait would count their start-up).
    std::optional<dem::coupling::WindowForce> f;
    if (first_window > 0) {
      // Restarted: the checkpoint holds exchange first_window - 1's force, applied already.
    } else if (pipelined) {
      worker.emplace(exchange);
      worker->post(capture(0, 0, false));
      f = worker->take();
    } else {
      f = exchange.exchange(capture(0, 0, false));
    }
    if (f) {
      apply(std::move(*f));
      snapshot_force();
    }
    // Window k covers `m` steps from `done`; the last one ends at the schedule's total.
    std::int64_t k = std::max<std::int64_t>(first_window - 1, 0);
    std::int64_t done = k * every, shortest = 0, longest = 0;
    std::vector<double> x0, y0; // by id: positions at the window's start (auto)
    for (bool last = false; !last; ++k) {
      const std::int64_t m = schedule.next(done);
      last = done + m >= schedule.total_steps();
      shortest = shortest == 0 ? m : std::min(shortest, m);
      longest = std::max(longest, m);
      if (schedule.is_auto()) {
        const dem::Particles& p = s.particles();
        for (std::size_t i = 0; i < p.size(); ++i) {
          const auto id = static_cast<std::size_t>(p.id[i]);
          if (id >= x0.size()) {
            x0.resize(id + 1, std::numeric_limits<double>::quiet_NaN());
            y0.resize(id + 1, std::numeric_limits<double>::quiet_NaN());
          }
          x0[id] = p.x[i];
          y0[id] = p.y[i];
        }
      }
      for (std::int64_t n = 0; n < m;) {
        const std::int64_t chunk =
            std::min(m - n, d.output_every - s.step_index() % d.output_every);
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
      done += m;
      double moved = 0.0; // m, the largest displacement of the window (auto)
      if (schedule.is_auto()) {
        const dem::Particles& p = s.particles();
        for (std::size_t i = 0; i < p.size(); ++i) {
          const auto id = static_cast<std::size_t>(p.id[i]);
          if (id < x0.size() && std::isfinite(x0[id])) {
            moved = std::max(moved, std::hypot(p.x[i] - x0[id], p.y[i] - y0[id]));
          }
        }
      }
      if (!pipelined) {
        f = exchange.exchange(capture(k + 1, m, last));
        if (f) {
          apply(std::move(*f));
          checkpoint_if_asked();
        }
      } else {
        worker->post(capture(k + 1, m, last));
        if (k >= 1 && !last) {
          const auto t_wait = Clock::now();
          dem::coupling::WindowForce wf = worker->take(std::min(last_window_seconds, 5e-3));
          wait_seconds += since(t_wait);
          if (wf.window != k) {
            throw std::logic_error("pipelined exchange: force of window " +
                                   std::to_string(wf.window) + " where " + std::to_string(k) +
                                   " was due");
          }
          apply(std::move(wf));
        }
      }
      schedule.observe(m, moved, force_change);
      if (!last) {
        snapshot_force();
      }
    }
    if (schedule.is_auto()) {
      std::fprintf(stderr,
                   "dem_solver: coupling.exchange_every = \"auto\": %lld steps in %lld windows "
                   "of %lld to %lld steps (mean %.1f)\n",
                   static_cast<long long>(done), static_cast<long long>(k),
                   static_cast<long long>(shortest), static_cast<long long>(longest),
                   static_cast<double>(done) / static_cast<double>(std::max<std::int64_t>(k, 1)));
    }
    if (worker) {
      worker->finish();
    }
  } catch (const dem::InstabilityError& e) {
    worker.reset(); // lets the exchange under way end (its PRESSURE comes) and joins
    file.write(s, d.output_contacts);
    coupling.send_error("unstable", e.what());
    std::fprintf(stderr, "dem_solver: %s\n", e.what());
    return 3;
  }
  worker.reset();
  file.write(s, d.output_contacts);
  report_breaks_and_sand(s, breaks_seen);
  print_ledger(s);
  coupling.finalize(); // cosim's BYE, answered
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  try {
    const Options o = parse(argc, argv);
    if (!o.check.empty()) {
      return run_check(o);
    }
    if (!o.standalone.empty()) {
      return run_standalone(o);
    }
    if (!o.endpoint.empty()) {
      if (o.case_file.empty()) {
        throw std::invalid_argument("--cosim needs --case CASE.toml");
      }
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
