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
  s.setup();
  std::fprintf(stderr,
               "dem_solver: %zu particles, %zu walls, law %s, %d thread(s); dt = %.4g s, "
               "dt_crit = %.4g s, dt/dt_crit = %.3f\n",
               s.particles().size(), s.walls().size(), s.law().describe().c_str(), s.threads(),
               s.dt(), s.dt_crit(), s.dt() / s.dt_crit());
  return s;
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
      if (k % d.output_every == 0 && k != steps)
        file.write(s, d.output_contacts);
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

// Porosity per triangle: 1 - (area of the discs whose centre lies in it) / A_e. The exact maps
// come with the coupling issue; this one already conserves the solid area inside the mesh.
struct Mapping {
  std::vector<double> porosity;  // per triangle
  std::vector<std::int32_t> tri; // triangle holding each particle's centre (storage order), -1
  std::vector<double> share;     // fraction of each triangle's solid that the porosity keeps
  double solid_in_mesh = 0.0;    // m^2, sum_e (1 - phi_e) A_e
  double unmapped = 0.0;         // m^2, solid lost to clamping in overfilled triangles
};

Mapping centroid_porosity(const coupler::CouplingMesh& mesh, const dem::System& s) {
  const std::size_t nt = mesh.n_triangles();
  const auto areas = mesh.triangle_areas();
  Mapping out;
  double solid_in_mesh = 0.0;
  std::vector<double> solid(nt, 0.0);
  const auto& p = s.particles();
  out.tri.assign(p.size(), -1);
  // A uniform bucket grid over the triangles' bounding boxes keeps this O(N + n_t).
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (std::size_t k = 0; k < mesh.n_nodes(); ++k) {
    xmin = std::min(xmin, mesh.xy[2 * k]);
    xmax = std::max(xmax, mesh.xy[2 * k]);
    ymin = std::min(ymin, mesh.xy[2 * k + 1]);
    ymax = std::max(ymax, mesh.xy[2 * k + 1]);
  }
  const int nb = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(nt))));
  const double bw = (xmax - xmin) / nb + 1e-300, bh = (ymax - ymin) / nb + 1e-300;
  std::vector<std::vector<std::uint32_t>> bucket(static_cast<std::size_t>(nb) * nb);
  auto node = [&](std::size_t t, int c) {
    const auto v = static_cast<std::size_t>(mesh.triangles[3 * t + c]);
    return std::pair<double, double>{mesh.xy[2 * v], mesh.xy[2 * v + 1]};
  };
  for (std::size_t t = 0; t < nt; ++t) {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (int c = 0; c < 3; ++c) {
      auto [x, y] = node(t, c);
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    const int i0 = std::clamp(static_cast<int>((x0 - xmin) / bw), 0, nb - 1);
    const int i1 = std::clamp(static_cast<int>((x1 - xmin) / bw), 0, nb - 1);
    const int j0 = std::clamp(static_cast<int>((y0 - ymin) / bh), 0, nb - 1);
    const int j1 = std::clamp(static_cast<int>((y1 - ymin) / bh), 0, nb - 1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i)
        bucket[static_cast<std::size_t>(j) * nb + i].push_back(static_cast<std::uint32_t>(t));
  }
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double px = p.x[i], py = p.y[i];
    if (px < xmin || px > xmax || py < ymin || py > ymax)
      continue;
    const int bi = std::clamp(static_cast<int>((px - xmin) / bw), 0, nb - 1);
    const int bj = std::clamp(static_cast<int>((py - ymin) / bh), 0, nb - 1);
    for (std::uint32_t t : bucket[static_cast<std::size_t>(bj) * nb + bi]) {
      auto [ax, ay] = node(t, 0);
      auto [bx, by] = node(t, 1);
      auto [cx, cy] = node(t, 2);
      const double d1 = (bx - ax) * (py - ay) - (by - ay) * (px - ax);
      const double d2 = (cx - bx) * (py - by) - (cy - by) * (px - bx);
      const double d3 = (ax - cx) * (py - cy) - (ay - cy) * (px - cx);
      if (d1 >= 0 && d2 >= 0 && d3 >= 0) {
        const double a = std::numbers::pi * p.radius[i] * p.radius[i];
        solid[t] += a;
        solid_in_mesh += a;
        out.tri[i] = static_cast<std::int32_t>(t);
        break;
      }
    }
  }
  // A disc larger than its triangle would give phi < 0: clamp, report the mapped area as the
  // solid area (what the porosity field holds, which cosim checks) and the excess apart.
  out.porosity.resize(nt);
  out.share.assign(nt, 1.0);
  double mapped = 0.0;
  for (std::size_t t = 0; t < nt; ++t) {
    out.porosity[t] = std::clamp(1.0 - solid[t] / areas[t], 0.0, 1.0);
    const double kept = (1.0 - out.porosity[t]) * areas[t];
    if (solid[t] > 0.0)
      out.share[t] = kept / solid[t];
    mapped += kept;
  }
  out.unmapped = solid_in_mesh - mapped;
  out.solid_in_mesh = mapped;
  return out;
}

// The force of the fluid on each particle: -t V_p grad p of the triangle holding its centre
// (the same map as the porosity, so the sum is -t sum_e S_e grad p_e and the action-reaction
// ledger closes). Returns the sum, N.
std::array<double, 2> apply_fluid_force(dem::System& s, const coupler::CouplingMesh& mesh,
                                        const Mapping& map, const std::vector<double>& p_node) {
  const std::size_t nt = mesh.n_triangles();
  std::vector<double> gx(nt), gy(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const auto a = static_cast<std::size_t>(mesh.triangles[3 * t]);
    const auto b = static_cast<std::size_t>(mesh.triangles[3 * t + 1]);
    const auto c = static_cast<std::size_t>(mesh.triangles[3 * t + 2]);
    const double xa = mesh.xy[2 * a], ya = mesh.xy[2 * a + 1];
    const double xb = mesh.xy[2 * b] - xa, yb = mesh.xy[2 * b + 1] - ya;
    const double xc = mesh.xy[2 * c] - xa, yc = mesh.xy[2 * c + 1] - ya;
    const double pb = p_node[b] - p_node[a], pc = p_node[c] - p_node[a];
    const double det = xb * yc - xc * yb;
    gx[t] = (pb * yc - pc * yb) / det;
    gy[t] = (pc * xb - pb * xc) / det;
  }
  const auto& p = s.particles();
  const double t = s.settings().thickness;
  std::vector<double> fx(p.size(), 0.0), fy(p.size(), 0.0);
  std::array<double, 2> sum{0.0, 0.0};
  for (std::size_t i = 0; i < p.size(); ++i) {
    const std::int32_t e = map.tri[i];
    if (e < 0)
      continue;
    const double v = t * std::numbers::pi * p.radius[i] * p.radius[i] * map.share[e];
    fx[i] = -v * gx[e];
    fy[i] = -v * gy[e];
    sum[0] += fx[i];
    sum[1] += fy[i];
  }
  s.set_external_forces(std::move(fx), std::move(fy));
  return sum;
}

int run_cosim(const Options& o) {
  const coupler::Case c = coupler::Case::load(o.case_file);
  dem::DemCase d = dem::read_dem_case(c);
  if (o.threads >= 0)
    d.settings.threads = o.threads;
  fs::create_directories(o.out);
  coupler::Link link(o.endpoint, o.name, "dem");
  const coupler::Message welcome = link.handshake({{"porosity_map", "centroid"}});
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
  std::array<double, 2> fluid_force{0.0, 0.0}; // N, applied during the last window
  Mapping map;
  auto send_porosity = [&](std::int64_t k) {
    map = centroid_porosity(mesh, s);
    coupler::PorosityData pd;
    pd.porosity = map.porosity;
    pd.ledger["solid_area"] = map.solid_in_mesh;
    pd.ledger["unmapped_area"] = map.unmapped; // overfilled triangles (mesh coarse for the discs)
    pd.ledger["removed_area"] = 0.0;
    pd.ledger["n_particles"] = static_cast<double>(s.particles().size());
    pd.ledger["n_removed"] = 0.0;
    pd.ledger["n_left"] = static_cast<double>(s.particles().size());
    pd.ledger["fluid_force_x"] = fluid_force[0];
    pd.ledger["fluid_force_y"] = fluid_force[1];
    pd.ledger["thickness"] = s.settings().thickness;
    const dem::EnergyLedger l = s.ledger();
    pd.ledger["kinetic"] = l.kinetic;
    pd.ledger["energy_balance"] = l.balance();
    link.send(coupler::make_porosity_message(pd, k, s.time(), o.name));
  };
  try {
    for (std::int64_t k = 0; k < windows; ++k) {
      send_porosity(k);
      const coupler::Message pm = expect(coupler::MessageType::Pressure);
      const coupler::PressureData pressure =
          coupler::read_pressure_message(pm, mesh.n_nodes(), mesh.n_tags());
      // The fluid force of this window from the map just sent (the exact overlap maps come
      // with the coupling issue), then advance the window.
      fluid_force = apply_fluid_force(s, mesh, map, pressure.pressure);
      for (std::int64_t n = 0; n < every;) {
        const std::int64_t chunk =
            std::min(every - n, d.output_every - s.step_index() % d.output_every);
        s.run(chunk);
        n += chunk;
        if (s.step_index() % d.output_every == 0)
          file.write(s, d.output_contacts);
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
