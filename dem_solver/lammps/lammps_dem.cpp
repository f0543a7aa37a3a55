// lammps_dem: LAMMPS (GRANULAR package, through its C library) as the DEM participant of a
// sandcosim run. The scene is the case's [dem] section, translated into LAMMPS commands; the
// grains are mapped onto the coupling mesh and given the fluid force by the project's own
// porosity map and window exchange (dem::coupling::WindowExchange, the code dem_solver runs),
// and the force reaches LAMMPS through `fix external pf/array`. Under mpirun LAMMPS runs on
// every rank and rank 0 alone speaks the protocol: it gathers the grains, exchanges, and
// broadcasts the force. What this participant supports and refuses: dem_solver/lammps/README.md.

#include "coupler/case_file.hpp"
#include "coupler/participant.hpp"
#include "dem/coupling/porosity_map.hpp"
#include "dem/coupling/window_exchange.hpp"
#include "dem/dem_case.hpp"
#include "dem/packing.hpp"
#include "dem/snapshot_file.hpp"
#include "dem/system.hpp"

#include <CLI/CLI.hpp>
#include <mpi.h>
#define LAMMPS_LIB_MPI 1 // lammps_open with a communicator
#include <lammps/library.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

/// A case this participant cannot run: the message names the key and what to do instead.
class Unsupported : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

/// A circle of segment walls (dem::annulus_walls: the rings that hold an annulus packing).
struct Ring {
  double cx = 0.0, cy = 0.0; ///< m, centre
  double radius = 0.0;       ///< m, the polygon's mean distance from the centre
  std::size_t segments = 0;
};

/// The segment walls as rings about one centre, when that is what they are (every segment's
/// ends on one of at most two circles about the mean of all ends); nothing otherwise.
std::optional<std::vector<Ring>> rings_of(const std::vector<dem::Wall>& walls) {
  std::vector<const dem::Wall*> seg;
  for (const dem::Wall& w : walls) {
    if (w.kind == dem::Wall::Kind::Segment) {
      seg.push_back(&w);
    }
  }
  if (seg.empty()) {
    return std::vector<Ring>{};
  }
  double cx = 0.0, cy = 0.0;
  for (const dem::Wall* w : seg) {
    cx += 0.5 * (w->x0 + w->x1) / static_cast<double>(seg.size());
    cy += 0.5 * (w->y0 + w->y1) / static_cast<double>(seg.size());
  }
  std::vector<Ring> rings;
  for (const dem::Wall* w : seg) {
    const double r0 = std::hypot(w->x0 - cx, w->y0 - cy), r1 = std::hypot(w->x1 - cx, w->y1 - cy);
    if (std::abs(r0 - r1) > 1e-9 * r0) {
      return std::nullopt;
    }
    auto it = std::find_if(rings.begin(), rings.end(),
                           [&](const Ring& g) { return std::abs(g.radius - r0) <= 1e-9 * r0; });
    if (it == rings.end()) {
      rings.push_back({cx, cy, r0, 0});
      it = rings.end() - 1;
    }
    ++it->segments;
  }
  if (rings.size() > 2) {
    return std::nullopt;
  }
  for (Ring& g : rings) {
    if (g.segments < 8) {
      return std::nullopt;
    }
    // A chord's mean distance from the centre: R cos(a) ln(sec a + tan a) / a, a = pi / N.
    const double a = std::numbers::pi / static_cast<double>(g.segments);
    g.radius *= std::cos(a) * std::log(1.0 / std::cos(a) + std::tan(a)) / a;
  }
  return rings;
}

/// The case's scene must be one LAMMPS 20220106 runs as dem_solver does: unbonded discs, a
/// Hooke contact, walls that are axis-aligned lines.
void check_supported(const dem::DemCase& d) {
  const auto refuse = [](const std::string& key, const std::string& why) {
    throw Unsupported(
        "key 'dem." + key + "': " + why +
        " (the LAMMPS participant runs unbonded discs between axis-aligned line walls "
        "or rings; run this case with dem_solver)");
  };
  if (d.bonds.enabled()) {
    refuse("bonds", "LAMMPS 20220106 has no bonded-particle package");
  }
  if (!d.groups.empty()) {
    refuse("groups", "boundary groups moved as rigid bodies are dem_solver's");
  }
  if (d.confinement) {
    refuse("confinement", "the loading stage is dem_solver's");
  }
  if (d.lab) {
    refuse("lab", "the laboratory tests are dem_solver's");
  }
  if (d.sink.enabled) {
    refuse("sink", "the sink particle is dem_solver's");
  }
  if (d.limit.kind != dem::DomainLimit::Kind::None) {
    refuse("limit", "the domain limit is dem_solver's");
  }
  if (!d.particles.polygons.empty() || (d.packing && d.packing->polygon_fraction > 0.0)) {
    refuse("particles", "polygons are dem_solver's (LAMMPS granular particles are spheres)");
  }
  const dem::ContactLaw& law = d.law;
  if (law.normal != dem::NormalModel::Hooke) {
    refuse("contact.normal", "only \"hooke\"");
  }
  if (law.rolling != dem::RollingModel::None) {
    refuse("contact.rolling", "only \"none\"");
  }
  for (const dem::Wall& w : d.walls) {
    const bool axis =
        (std::abs(w.x1) == 1.0 && w.y1 == 0.0) || (w.x1 == 0.0 && std::abs(w.y1) == 1.0);
    if (w.kind == dem::Wall::Kind::Line && !axis) {
      refuse("walls", "only lines with normal (+-1, 0) or (0, +-1)");
    }
  }
  if (!rings_of(d.walls)) {
    refuse("walls", "segments only as rings about one centre (an annulus packing's walls)");
  }
}

/// One LAMMPS instance on every rank of MPI_COMM_WORLD, its log in the run folder; every
/// command checked.
class Lammps {
public:
  explicit Lammps(const fs::path& log) {
    std::string logfile = log.string();
    std::vector<std::string> args{"lammps_dem", "-log", logfile, "-screen", "none", "-nocite"};
    std::vector<char*> argv;
    argv.reserve(args.size());
    for (std::string& a : args) {
      argv.push_back(a.data());
    }
    handle_ = lammps_open(static_cast<int>(argv.size()), argv.data(), MPI_COMM_WORLD, nullptr);
    if (handle_ == nullptr) {
      throw std::runtime_error("LAMMPS did not start");
    }
  }
  ~Lammps() { lammps_close(handle_); }
  Lammps(const Lammps&) = delete;
  Lammps& operator=(const Lammps&) = delete;

  void command(const std::string& c) {
    lammps_command(handle_, c.c_str());
    if (lammps_has_error(handle_) != 0) {
      char message[2048];
      lammps_get_last_error_message(handle_, message, sizeof(message));
      throw std::runtime_error("LAMMPS refused '" + c + "': " + message);
    }
  }
  void* handle() const { return handle_; }

private:
  void* handle_ = nullptr;
};

/// The pair (or wall) coefficients of the case's contact law in pair granular's words. Normal
/// damping: gamma is LAMMPS's mass_velocity exactly (c = m_eff gamma_n); restitution, whose
/// coefficient c = 2 zeta sqrt(m_eff kn) grows as sqrt(m_eff), becomes mass_velocity with the
/// gamma_n that gives the restitution exactly to a pair of grains of the mean mass.
std::string granular_coefficients(const dem::ContactLaw& law, double mean_mass) {
  double gamma_n = 0.0; // 1/s
  if (law.damping == dem::DampingModel::Gamma) {
    gamma_n = law.gamma_n;
  } else if (law.damping == dem::DampingModel::Restitution && law.restitution < 1.0) {
    const double m_eff = 0.5 * mean_mass;
    gamma_n = law.restitution_factor() * std::sqrt(law.kn / m_eff);
  }
  std::string s = "hooke " + num(law.kn) + " " + num(gamma_n);
  if (law.tangential == dem::TangentialModel::LinearHistory) {
    // Tangential damping as a share of the normal one (c_t = m_eff gamma_t).
    const double share = gamma_n > 0.0 ? law.gamma_t / gamma_n : 0.0;
    s += " tangential linear_history " + num(law.kt) + " " + num(share) + " " + num(law.mu);
  } else {
    s += " tangential linear_nohistory 0.0 0.0";
  }
  return s + " damping mass_velocity";
}

struct Options {
  std::string endpoint, name = "dem", case_file, out, restart, keys, check;
};

/// --check CASE (what `cosim check` runs): the case read and everything this participant would
/// refuse at start-up, without a packing or LAMMPS. Exit 0 with a one-line verdict, or 2.
int check_case(const std::string& file) {
  const coupler::Case c = coupler::Case::load(file);
  const dem::DemCase d = dem::read_dem_case(c);
  check_supported(d);
  if (c.is_string("coupling.exchange_every")) {
    throw Unsupported("key 'coupling.exchange_every' = \"auto\": the LAMMPS participant runs "
                      "fixed windows; give a number of DEM steps");
  }
  if (c.has("coupling.scheme") && c.get_string("coupling.scheme") == "pipelined") {
    throw Unsupported("key 'coupling.scheme' = \"pipelined\": the LAMMPS participant runs the "
                      "staggered scheme");
  }
  std::printf("%s: dem OK (LAMMPS participant: %s; %s)\n", file.c_str(), d.law.describe().c_str(),
              d.packing ? "grains from a packing made at start-up"
                        : (std::to_string(d.particles.size()) + " grains").c_str());
  return 0;
}

int run(const Options& o) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const bool root = rank == 0;
  const coupler::Case c = coupler::Case::load(o.case_file);
  dem::DemCase d = dem::read_dem_case(c);
  if (root) {
    fs::create_directories(o.out);
  }
  dem::coupling::CouplingSettings map_cfg = dem::coupling::read_coupling_settings(c);
  // Rank 0 speaks the protocol; the others run LAMMPS beside it.
  std::optional<coupler::Participant> coupling;
  std::optional<coupler::CouplingMesh> mesh;
  std::int64_t plan[3] = {0, 0, 0}; // status (0: go, else the exit code), windows, every
  if (root) {
    coupler::ParticipantArgs args;
    args.endpoint = o.endpoint;
    args.name = o.name;
    args.case_file = o.case_file;
    args.out_dir = o.out;
    args.restart = o.restart;
    args.keys = o.keys;
    coupling.emplace(args, "dem",
                     std::map<std::string, std::string>{
                         {"porosity_map", dem::coupling::to_string(map_cfg.porosity_map)},
                         {"fluid_force", dem::coupling::to_string(map_cfg.fluid_force)},
                         {"seepage_porosity_limit", num(map_cfg.seepage_porosity_limit)},
                         {"engine", "lammps"},
                         {"ranks", std::to_string(ranks)}});
    const coupler::Message& welcome = coupling->welcome();
    mesh = coupling->receive_mesh();
    const auto bad_case = [&](const std::string& why) {
      coupling->send_error("bad_case", "lammps_dem: " + o.case_file + ": " + why);
      std::fprintf(stderr, "lammps_dem: %s: %s\n", o.case_file.c_str(), why.c_str());
      plan[0] = 2;
    };
    if (welcome.get("exchange_every") == "auto") {
      bad_case("key 'coupling.exchange_every' = \"auto\": the LAMMPS participant runs "
               "fixed windows; give a number of DEM steps");
    } else if (welcome.has("scheme") && welcome.get("scheme") == "pipelined") {
      bad_case("key 'coupling.scheme' = \"pipelined\": the LAMMPS participant runs the "
               "staggered scheme");
    } else if (!o.restart.empty()) {
      bad_case("--restart: the LAMMPS participant keeps no checkpoints");
    } else {
      plan[1] = welcome.get_i64("windows");
      plan[2] = welcome.get_i64("exchange_every");
    }
  }
  MPI_Bcast(plan, 3, MPI_INT64_T, 0, MPI_COMM_WORLD);
  if (plan[0] != 0) {
    return static_cast<int>(plan[0]);
  }
  const std::int64_t windows = plan[1], every = plan[2];

  // The initial state is dem_solver's (a packing it generates, a file, a list), so both DEMs
  // start from the same grains; dt is the one dem_solver would choose for them.
  dem::System initial = [&] {
    try {
      check_supported(d);
      if (d.packing) {
        dem::PackingResult pr =
            dem::make_packing(*d.packing, d.law, d.settings, d.domain, d.walls, d.density);
        d.particles = std::move(pr.particles);
        d.walls = std::move(pr.walls);
        d.settings.overlap_tolerance = std::max(d.settings.overlap_tolerance, 0.5);
      }
      check_supported(d); // the packing's walls too
      dem::System s(d.particles, d.walls, d.domain, d.law, d.settings);
      s.setup();
      if (d.packing && root) { // as dem_solver does: the packing for later runs of the same bed
        dem::write_packing(fs::path(o.out) / d.packing_output, s);
      }
      return s;
    } catch (const std::exception& e) { // every rank builds the same state: all throw
      if (root) {
        coupling->send_error("bad_case", "lammps_dem: " + o.case_file + ": " + e.what());
      }
      throw;
    }
  }();
  const dem::Particles& p0 = initial.particles();
  const std::size_t n = p0.size();
  const double dt = initial.dt(), thickness = d.settings.thickness;

  Lammps lmp(fs::path(o.out) / "lammps.log");
  const dem::Domain& dom = d.domain;
  lmp.command("units si");
  lmp.command("dimension 2");
  lmp.command(std::string("boundary ") + (dom.periodic_x ? "p" : "f") + " " +
              (dom.periodic_y ? "p" : "f") + " p");
  lmp.command("atom_style sphere");
  // No sorting: fix external's per-atom forces stay where the exchange put them.
  lmp.command("atom_modify map array sort 0 0.0");
  lmp.command("comm_modify vel yes");
  lmp.command("region box block " + num(dom.xmin) + " " + num(dom.xmax) + " " + num(dom.ymin) +
              " " + num(dom.ymax) + " -0.5 0.5");
  lmp.command("create_box 1 box");
  // Atom i + 1 is dem_solver's particle of id order i (LAMMPS ids start at 1).
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) {
    order[i] = i;
  }
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return p0.id[a] < p0.id[b]; });
  std::vector<std::int64_t> our_id(n);
  std::vector<int> ids(n), types(n, 1);
  std::vector<double> x(3 * n, 0.0), v(3 * n, 0.0), radius(n), mass(n), omega(3 * n, 0.0);
  double mean_mass = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    our_id[k] = p0.id[i];
    ids[k] = static_cast<int>(k + 1);
    x[3 * k] = p0.x[i];
    x[3 * k + 1] = p0.y[i];
    v[3 * k] = p0.vx[i];
    v[3 * k + 1] = p0.vy[i];
    omega[3 * k + 2] = p0.omega[i];
    radius[k] = p0.radius[i];
    mass[k] = p0.mass[i];
    mean_mass += p0.mass[i] / static_cast<double>(n);
  }
  if (lammps_create_atoms(lmp.handle(), static_cast<int>(n), ids.data(), types.data(), x.data(),
                          v.data(), nullptr, 0) != static_cast<int>(n)) {
    throw std::runtime_error("LAMMPS did not create every grain (one outside the domain?)");
  }
  lammps_scatter_atoms(lmp.handle(), const_cast<char*>("radius"), 1, 1, radius.data());
  lammps_scatter_atoms(lmp.handle(), const_cast<char*>("rmass"), 1, 1, mass.data());
  lammps_scatter_atoms(lmp.handle(), const_cast<char*>("omega"), 1, 3, omega.data());

  const std::string coeff = granular_coefficients(d.law, mean_mass);
  lmp.command("pair_style granular");
  lmp.command("pair_coeff * * " + coeff);
  // Line walls: lower and upper planes in x and in y (their normals point into the domain).
  std::string xlo = "NULL", xhi = "NULL", ylo = "NULL", yhi = "NULL";
  for (const dem::Wall& w : d.walls) {
    if (w.kind != dem::Wall::Kind::Line) {
      continue;
    }
    (w.x1 > 0.0 ? xlo : w.x1 < 0.0 ? xhi : w.y1 > 0.0 ? ylo : yhi) = num(w.x1 != 0.0 ? w.x0 : w.y0);
  }
  if (xlo != "NULL" || xhi != "NULL") {
    lmp.command("fix wall_x all wall/gran granular " + coeff + " xplane " + xlo + " " + xhi);
  }
  if (ylo != "NULL" || yhi != "NULL") {
    lmp.command("fix wall_y all wall/gran granular " + coeff + " yplane " + ylo + " " + yhi);
  }
  // Rings (an annulus packing's): a cylinder region each, the grains on the side they are.
  const std::vector<Ring> rings = *rings_of(d.walls);
  for (std::size_t k = 0; k < rings.size(); ++k) {
    const Ring& g = rings[k];
    std::size_t inside = 0;
    for (std::size_t i = 0; i < n; ++i) {
      inside += std::hypot(x[3 * i] - g.cx, x[3 * i + 1] - g.cy) < g.radius ? 1 : 0;
    }
    const std::string id = "ring" + std::to_string(k);
    lmp.command("region " + id + " cylinder z " + num(g.cx) + " " + num(g.cy) + " " +
                num(g.radius) + " -0.5 0.5 side " + (2 * inside > n ? "in" : "out"));
    lmp.command("fix wall_" + id + " all wall/gran/region granular " + coeff + " region " + id);
  }
  lmp.command("fix integrate all nve/sphere disc"); // discs: I = m r^2 / 2
  lmp.command("fix plane all enforce2d");
  const double gx = d.settings.gravity_x, gy = d.settings.gravity_y, g = std::hypot(gx, gy);
  if (g > 0.0) {
    lmp.command("fix gravity all gravity " + num(g) + " vector " + num(gx / g) + " " + num(gy / g) +
                " 0");
  }
  if (d.settings.local_damping > 0.0) {
    // Cundall's local damping has no LAMMPS counterpart: a viscous drag of the same damping
    // ratio on a grain of the mean mass resting on one contact spring.
    const double gamma = 2.0 * d.settings.local_damping * std::sqrt(d.law.kn * mean_mass);
    lmp.command("fix drag all viscous " + num(gamma));
  }
  lmp.command("fix fluid all external pf/array 1");
  lmp.command("timestep " + num(dt));
  const double skin = d.settings.skin > 0.0 ? d.settings.skin
                                            : 0.2 * *std::min_element(radius.begin(), radius.end());
  lmp.command("neighbor " + num(skin) + " bin");
  lmp.command("neigh_modify delay 0 every 1 check yes");
  lmp.command("run 0 post no");

  const double h_min = [&] {
    if (!root) {
      return 0.0;
    }
    const std::vector<double> areas = mesh->triangle_areas();
    return std::sqrt(4.0 * *std::min_element(areas.begin(), areas.end()) / std::sqrt(3.0));
  }();
  map_cfg.threads = 1;
  std::optional<dem::coupling::WindowExchange> exchange;
  std::optional<dem::SnapshotFile> file;
  if (root) {
    exchange.emplace(*coupling, *mesh, map_cfg, thickness);
    file.emplace(fs::path(o.out) / "dem.h5");
  }
  std::int64_t step = 0;
  // The grains as they are now, in id order (positions and velocities gathered from LAMMPS).
  dem::Particles state;
  const auto gather = [&] {
    lammps_gather_atoms(lmp.handle(), const_cast<char*>("x"), 1, 3, x.data());
    lammps_gather_atoms(lmp.handle(), const_cast<char*>("v"), 1, 3, v.data());
    lammps_gather_atoms(lmp.handle(), const_cast<char*>("omega"), 1, 3, omega.data());
    state = dem::Particles{};
    for (std::size_t k = 0; k < n; ++k) {
      state.add_disc(our_id[k], x[3 * k], x[3 * k + 1], radius[k], d.density, thickness, v[3 * k],
                     v[3 * k + 1], omega[3 * k + 2]);
    }
  };
  const auto capture = [&](std::int64_t k, std::int64_t steps, bool final) {
    gather();
    dem::coupling::BoundaryState b;
    b.window = k;
    b.time = static_cast<double>(step) * dt;
    b.steps = steps;
    b.final = final;
    b.scales["dt"] = dt;
    b.scales["dt_crit"] = initial.dt_crit();
    b.scales["h_min"] = h_min;
    b.shapes = dem::coupling::shapes_of(state);
    b.ids = state.id;
    double kinetic = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      kinetic += 0.5 * state.mass[i] * (state.vx[i] * state.vx[i] + state.vy[i] * state.vy[i]) +
                 0.25 * state.mass[i] * state.radius[i] * state.radius[i] * state.omega[i] *
                     state.omega[i];
    }
    b.totals["removed_area"] = 0.0;
    b.totals["n_bond_breaks"] = 0.0;
    b.totals["n_bonds"] = 0.0;
    b.totals["n_initial"] = static_cast<double>(n);
    b.totals["n_particles"] = static_cast<double>(n);
    b.totals["n_removed"] = 0.0;
    b.totals["n_left"] = 0.0;
    b.totals["kinetic"] = kinetic;
    return b;
  };
  std::vector<double> applied_x(n, 0.0), applied_y(n, 0.0); // N, the force in place, id order
  // The force of an exchange on every local atom (by LAMMPS id), until the next exchange.
  std::vector<double> fx(n + 1, 0.0), fy(n + 1, 0.0); // N, by LAMMPS id
  const auto apply = [&](const dem::coupling::WindowForce& f) {
    std::fill(fx.begin(), fx.end(), 0.0);
    std::fill(fy.begin(), fy.end(), 0.0);
    for (std::size_t j = 0; j < f.ids.size(); ++j) {
      const auto it = std::lower_bound(our_id.begin(), our_id.end(), f.ids[j]);
      if (it != our_id.end() && *it == f.ids[j]) {
        const auto tag = static_cast<std::size_t>(it - our_id.begin()) + 1;
        fx[tag] = f.fx[j];
        fy[tag] = f.fy[j];
      }
    }
  };
  // Every rank puts the force on its own atoms (fx, fy broadcast from rank 0).
  const auto apply_local = [&] {
    for (std::size_t k = 0; k < n; ++k) { // in id order, as the snapshots store the grains
      applied_x[k] = fx[k + 1];
      applied_y[k] = fy[k + 1];
    }
    double** fext = lammps_fix_external_get_force(lmp.handle(), "fluid");
    const int* tag = static_cast<const int*>(lammps_extract_atom(lmp.handle(), "id"));
    const int nlocal = lammps_extract_setting(lmp.handle(), "nlocal");
    for (int i = 0; i < nlocal; ++i) {
      fext[i][0] = fx[static_cast<std::size_t>(tag[i])];
      fext[i][1] = fy[static_cast<std::size_t>(tag[i])];
      fext[i][2] = 0.0;
    }
  };
  const std::int64_t output_every = std::max<std::int64_t>(d.output_every, 1);
  const auto snapshot = [&] {
    gather();
    if (root) {
      file->write_state(state, static_cast<double>(step) * dt, step);
    }
  };
  if (root) {
    std::fprintf(stderr,
                 "lammps_dem: %zu grains, %s, dt %.4g s, %lld windows of %lld steps (LAMMPS %d, "
                 "%d MPI rank(s))\n",
                 n, coeff.c_str(), dt, static_cast<long long>(windows),
                 static_cast<long long>(every), lammps_version(lmp.handle()), ranks);
  }
  // A snapshot of the state a window starts from gets the force that window applies (as
  // dem_solver's), so the force per grain can be checked against the pressure.
  const auto snapshot_force = [&] {
    if (root && step % output_every == 0) {
      file->add_fluid_force(applied_x, applied_y);
    }
  };
  // One exchange: rank 0 sends POROSITY(k) and gets the force; every rank then learns whether
  // there is one (0), none (1: the final state) or the run ends (2: rank 0 failed, rethrown
  // there), and applies it.
  const auto exchange_window = [&](std::int64_t k, std::int64_t steps, bool final) {
    dem::coupling::BoundaryState b = capture(k, steps, final); // gathers on every rank
    int status = 1;
    std::exception_ptr error;
    if (root) {
      try {
        if (auto f = exchange->exchange(std::move(b))) {
          apply(*f);
          status = 0;
        }
      } catch (...) {
        error = std::current_exception();
        status = 2;
      }
    }
    MPI_Bcast(&status, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (status == 2) {
      if (error) {
        std::rethrow_exception(error);
      }
      throw std::runtime_error("rank 0 ended the run");
    }
    if (status == 0) {
      MPI_Bcast(fx.data(), static_cast<int>(fx.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
      MPI_Bcast(fy.data(), static_cast<int>(fy.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
      apply_local();
    }
    return status == 0;
  };
  snapshot();
  if (exchange_window(0, 0, false)) {
    snapshot_force();
  }
  for (std::int64_t k = 0; k < windows; ++k) {
    for (std::int64_t m = 0; m < every;) {
      const std::int64_t chunk = std::min(every - m, output_every - step % output_every);
      lmp.command("run " + std::to_string(chunk) + " pre no post no");
      step += chunk;
      m += chunk;
      if (step % output_every == 0) {
        snapshot();
      }
    }
    const bool last = k + 1 == windows;
    if (exchange_window(k + 1, every, last) && !last) {
      snapshot_force();
    }
    if (root && (k + 1) % std::max<std::int64_t>(windows / 10, 1) == 0) {
      std::fprintf(stderr, "lammps_dem: window %lld of %lld (t = %.4g s)\n",
                   static_cast<long long>(k + 1), static_cast<long long>(windows),
                   static_cast<double>(step) * dt);
    }
  }
  if (root) {
    coupling->finalize();
  }
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"lammps_dem: LAMMPS as the DEM participant of a sandcosim run"};
  Options o;
  auto* check = app.add_option("--check", o.check, "check a case as a run would, then exit")
                    ->check(CLI::ExistingFile);
  app.add_option("--cosim", o.endpoint, "cosim's endpoint")->excludes(check);
  app.add_option("--name", o.name, "participant name");
  app.add_option("--case", o.case_file, "case file")->check(CLI::ExistingFile);
  app.add_option("--out", o.out, "output folder");
  app.add_option("--restart", o.restart, "refused: no checkpoints");
  app.add_option("--keys", o.keys, "CURVE key folder (cosim passes it)");
  int threads = 1;
  app.add_option("--threads", threads, "ignored: LAMMPS runs serial here (MPI: mpirun)");
  CLI11_PARSE(app, argc, argv);
  if (!o.check.empty()) {
    try {
      return check_case(o.check);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "lammps_dem: %s: %s\n", o.check.c_str(), e.what());
      return 2;
    }
  }
  if (o.endpoint.empty() || o.case_file.empty() || o.out.empty()) {
    std::fprintf(stderr, "lammps_dem: --cosim, --case and --out are required (or --check CASE)\n");
    return 2;
  }
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  int code = 0;
  try {
    code = run(o);
  } catch (const Unsupported& e) {
    if (rank == 0) {
      std::fprintf(stderr, "lammps_dem: %s: %s\n", o.case_file.c_str(), e.what());
    }
    code = 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lammps_dem: rank %d: %s\n", rank, e.what());
    code = 1;
  }
  MPI_Finalize();
  return code;
}
