#include "dem/system.hpp"
#include "contact/catalogue.hpp"
#include "message_number.hpp"

#include "dem/polygon_contact.hpp"
#include "kick.hpp"

#include "coupler/clock.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <numbers>
#include <unordered_set>

#include <omp.h>

namespace dem {

namespace {

using coupler::seconds_since;

} // namespace

System::System(Particles particles, std::vector<Wall> walls, Domain domain, ContactLaw law,
               Settings settings)
    : p_(std::move(particles)), walls_(std::move(walls)), domain_(domain), law_(law),
      settings_(settings) {}

void System::validate_input() const {
  const Settings& s = settings_;
  if (!(s.thickness > 0.0)) {
    throw InputError("thickness = " + message_number(s.thickness) + " m: must be positive");
  }
  if (!(s.safety > 0.0 && s.safety <= 1.0)) {
    throw InputError("safety = " + message_number(s.safety) + ": must be in (0, 1]");
  }
  if (!(s.local_damping >= 0.0 && s.local_damping < 1.0)) {
    throw InputError("local_damping = " + message_number(s.local_damping) + ": must be in [0, 1)");
  }
  if (!(s.dt >= 0.0) || !std::isfinite(s.dt)) {
    throw InputError("dt = " + message_number(s.dt) + " s: must be positive (or 0 for automatic)");
  }
  if (!(s.skin >= 0.0)) {
    throw InputError("skin = " + message_number(s.skin) + " m: must be >= 0");
  }
  if (!(domain_.xmax > domain_.xmin) || !(domain_.ymax > domain_.ymin)) {
    throw InputError("domain [" + message_number(domain_.xmin) + ", " +
                     message_number(domain_.xmax) + "] x [" + message_number(domain_.ymin) + ", " +
                     message_number(domain_.ymax) + "] m: empty");
  }
  try {
    law_.validate();
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
  std::unordered_set<std::int64_t> ids;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const std::string who = "particle id " + std::to_string(p_.id[i]);
    if (!ids.insert(p_.id[i]).second) {
      throw InputError(who + ": id used twice");
    }
    if (!(p_.radius[i] > 0.0) || !std::isfinite(p_.radius[i])) {
      throw InputError(who + ": radius = " + message_number(p_.radius[i]) + " m: must be positive");
    }
    if (!(p_.mass[i] > 0.0) || !std::isfinite(p_.mass[i])) {
      throw InputError(who + ": mass = " + message_number(p_.mass[i]) +
                       " kg: must be positive (density and thickness must be positive)");
    }
    const double px = p_.x[i], py = p_.y[i];
    // The open bounds check a run's initial positions; a resumed run's grains go where the
    // run took them (the periodic ones are wrapped by every build).
    const bool outside = !resuming_ && (px < domain_.xmin || px > domain_.xmax ||
                                        py < domain_.ymin || py > domain_.ymax);
    if (!std::isfinite(px) || !std::isfinite(py) || outside) {
      throw InputError(who + ": centre (" + message_number(px) + ", " + message_number(py) +
                       ") m is outside the domain [" + message_number(domain_.xmin) + ", " +
                       message_number(domain_.xmax) + "] x [" + message_number(domain_.ymin) +
                       ", " + message_number(domain_.ymax) + "]");
    }
    if (!std::isfinite(p_.vx[i]) || !std::isfinite(p_.vy[i]) || !std::isfinite(p_.omega[i])) {
      throw InputError(who + ": velocity is not finite");
    }
  }
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const Wall& wall = walls_[w];
    const bool bad = wall.kind == Wall::Kind::Line
                         ? std::hypot(wall.x1, wall.y1) == 0.0
                         : std::hypot(wall.x1 - wall.x0, wall.y1 - wall.y0) == 0.0;
    if (bad) {
      throw InputError("wall " + std::to_string(w) +
                       (wall.kind == Wall::Kind::Line ? ": zero normal" : ": zero length"));
    }
  }
}

void System::choose_time_step() {
  double m_min = std::numeric_limits<double>::infinity(), r_max = 0.0;
  double mt_min = m_min; // the smallest mass a tangential spring sees through one grain
  std::size_t n_free = 0;
  // A polygon's normal force turns it too, about a lever arm d up to Polygon::lever_arm()
  // (r/2 for a hexagon, not its bounding radius r), so the contact spring sees the mass
  // 1 / (1/m + d^2/I). One arm per shape, not per grain. The tangential force's arm is up to
  // the bounding radius r: 1 / (1/m + r^2/I), m/3 for a disc.
  std::vector<double> arm(p_.polygons.size(), -1.0);
  for (std::size_t i = 0; i < p_.size(); ++i) {
    if (p_.inv_mass[i] > 0.0) {
      double m_i = p_.mass[i];
      if (p_.shape[i] == ShapeKind::Polygon) {
        const Polygon* g = p_.polygon_at(i);
        double& d = arm[static_cast<std::size_t>(g - p_.polygons.data())];
        if (d < 0.0) {
          d = g->lever_arm();
        }
        m_i = 1.0 / (p_.inv_mass[i] + d * d * p_.inv_inertia[i]);
        mt_min = std::min(mt_min,
                          1.0 / (p_.inv_mass[i] + p_.radius[i] * p_.radius[i] * p_.inv_inertia[i]));
      } else {
        mt_min = std::min(mt_min, p_.mass[i] / 3.0);
      }
      m_min = std::min(m_min, m_i);
      ++n_free;
    }
    r_max = std::max(r_max, p_.radius[i]);
  }
  if (!std::isfinite(m_min)) { // nothing moves
    dt_crit_ = std::numeric_limits<double>::infinity();
  } else {
    // The stiffest single contact: between two of the lightest particles when two can move
    // (m_eff = m/2), else against a wall or a fixed particle (m_eff = m). Tangential mode with
    // rotation: each moving disc adds 1/m + r^2/I = 3/m, so m_t = m/6 (or m/3).
    const bool pair = n_free >= 2;
    const double m_n = pair ? 0.5 * m_min : m_min, m_t = pair ? 0.5 * mt_min : mt_min;
    const double stiffness = contact::with_normal(law_, [&](auto n) {
      return decltype(n)::type::critical_stiffness(law_, m_n, r_max, settings_.reference_velocity);
    });
    const double w_n = std::sqrt(stiffness / m_n);
    const double zeta = contact::with_damping(
        law_, [&](auto d) { return decltype(d)::type::damping_ratio(law_, w_n); });
    // Central-difference limit of a damped oscillator: (2/w)(sqrt(1 + zeta^2) - zeta).
    dt_crit_ = 2.0 / w_n * (std::sqrt(1.0 + zeta * zeta) - zeta);
    dt_crit_ = std::min(dt_crit_, contact::with_tangential(law_, [&](auto t) {
                          return decltype(t)::type::critical_time_step(law_, m_n, m_t);
                        }));
  }
  if (bonds_.law.enabled() && std::isfinite(m_min)) {
    double inertia_min = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < p_.size(); ++i) {
      if (p_.inv_inertia[i] > 0.0) {
        inertia_min = std::min(inertia_min, 1.0 / p_.inv_inertia[i]);
      }
    }
    auto linear = [&](auto model) { return decltype(model)::type::linear_stiffness(law_); };
    const double kn_c = contact::with_normal(law_, linear);
    const double kt_c = contact::with_tangential(law_, linear);
    dt_crit_ = std::min(dt_crit_, bonds_.critical_time_step(m_min, inertia_min, kn_c, kt_c));
  }
  dt_ = settings_.dt > 0.0 ? settings_.dt : settings_.safety * dt_crit_;
  if (!std::isfinite(dt_)) {
    throw InputError(
        p_.size() == 0
            ? "the scene has no particles (dem.particles gives none): nothing to step"
            : "dt: no contact or bond stiffness to derive it from (dem.contact.kn = 0?); give "
              "dem.time.dt in the case");
  }
  const double h = dt_ / dt_crit_;
  if (h > 1.0 && !settings_.allow_supercritical) {
    throw InputError("dt = " + message_number(dt_) +
                     " s is above the critical time step dt_crit = " + message_number(dt_crit_) +
                     " s (dt/dt_crit = " + message_number(h) +
                     "); lower dt or set allow_supercritical = true to force it");
  }
  // A stable velocity-Verlet oscillator's measured energy overshoots by 1/(1 - h^2)
  // (h = omega dt / 2); allow that much plus the sources before calling it growth.
  // Above dt_crit nothing is stable: any unexplained gain as large as the sources stops it.
  growth_tolerance_ = settings_.energy_growth_tolerance > 0.0 ? settings_.energy_growth_tolerance
                      : h < 1.0 ? std::min(1.0 + h * h / (1.0 - h * h), 20.0)
                                : 1.0;
}

void System::setup() {
  // Automatic: small scenes on one thread (a fork/join per loop costs more than it saves, and
  // on a busy machine an idle spinning thread costs a lot more). A polygon contact costs ~16x
  // a disc's, so polygon scenes pay for a team from fewer grains (1,750: 1.55x on two threads).
  const std::size_t serial_below = p_.has_polygons() ? 512 : 4096;
  threads_ = settings_.threads > 0      ? settings_.threads
             : p_.size() < serial_below ? 1
                                        : omp_get_max_threads();
  validate_input();
  cut_by_sink_ = 0;
  cut_mass_ = 0.0;
  if (sink_.enabled) { // the perforation is cut out of the initial state (not produced sand)
    std::vector<char> gone;
    std::vector<Removal> cut;
    if (mark_removals(p_, sink_, DomainLimit{}, 0.0, gone, cut) > 0) {
      p_.remove(gone);
    }
    cut_by_sink_ = cut.size();
    for (const Removal& r : cut) {
      cut_mass_ += r.mass;
    }
  }
  double r_min = std::numeric_limits<double>::infinity();
  for (double r : p_.radius) {
    r_min = std::min(r_min, r);
  }
  skin_ = settings_.skin > 0.0 ? settings_.skin : (std::isfinite(r_min) ? 0.2 * r_min : 0.0);
  if (bonds_.law.enabled()) {
    try {
      bonds_.law.validate();
    } catch (const std::invalid_argument& e) {
      throw InputError(e.what());
    }
    if (bond_contacts_) { // the neighbour list must see every pair to be bonded
      skin_ = std::max(skin_, 1.01 * bonds_.law.gap_tolerance);
    }
  }
  std::unordered_set<std::int64_t> grouped;
  for (BoundaryGroup& g : groups_) {
    if (g.by_region && g.ids.empty()) {
      g.select(p_, g.region);
    }
    if (g.ids.empty()) {
      throw InputError("boundary group '" + g.name + "': no particles selected");
    }
    for (std::int64_t id : g.ids) {
      if (!grouped.insert(id).second) {
        throw InputError("boundary group '" + g.name + "': particle id " + std::to_string(id) +
                         " is already in another group (a particle moves with one body)");
      }
    }
    if (g.radial_force != 0.0) {
      const double mid = 0.5 * (g.region.angle_min + g.region.angle_max);
      g.dir_x = -std::cos(mid);
      g.dir_y = -std::sin(mid);
      g.force_x = g.radial_force * g.dir_x;
      g.force_y = g.radial_force * g.dir_y;
    }
  }
  // Separate rigid groups are separate bodies of the far field: they never touch each other
  // (touching arcs of a ring would carry hoop stress as a shell and hold back the load).
  p_.group_of_id.clear();
  if (groups_.size() > 1) {
    for (std::size_t k = 0; k < groups_.size(); ++k) {
      for (std::int64_t id : groups_[k].ids) {
        if (id < 0) {
          continue;
        }
        const auto u = static_cast<std::size_t>(id);
        if (u >= p_.group_of_id.size()) {
          p_.group_of_id.resize(u + 1, -1);
        }
        p_.group_of_id[u] = static_cast<std::int32_t>(k);
      }
    }
  }
  choose_time_step();
  choose_kernel();
  try {
    update_neighbors(true);
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
  // Initial overlaps beyond the tolerance are input errors, not a force to explode with.
  for (std::size_t i = 0; i < p_.size(); ++i) {
    for (std::uint32_t e = nl_.offset[i]; e < nl_.offset[i + 1]; ++e) {
      const std::uint32_t j = nl_.other[e];
      // Bounding circles of polygons may overlap without the shapes touching.
      if (p_.shape[i] != ShapeKind::Disc || p_.shape[j] != ShapeKind::Disc) {
        continue;
      }
      double dx, dy;
      nl_.separation(p_, i, e, dx, dy);
      const double overlap = p_.radius[i] + p_.radius[j] - std::hypot(dx, dy);
      const double rmin = std::min(p_.radius[i], p_.radius[j]);
      if (overlap > settings_.overlap_tolerance * rmin) {
        throw InputError("particles id " + std::to_string(p_.id[i]) + " and " +
                         std::to_string(p_.id[j]) + " overlap by " + message_number(overlap) +
                         " m = " + message_number(overlap / rmin) +
                         " of the smaller radius, more than "
                         "dem.time.overlap_tolerance = " +
                         message_number(settings_.overlap_tolerance) +
                         ": space the particles further apart or raise the tolerance");
      }
    }
  }
  for (std::size_t k = 0; k < nl_.wall_particle.size(); ++k) {
    const std::uint32_t i = nl_.wall_particle[k];
    if (p_.shape[i] != ShapeKind::Disc) {
      continue;
    }
    double d, nx, ny;
    walls_[nl_.wall_index[k]].closest(p_.x[i], p_.y[i], d, nx, ny);
    const double overlap = p_.radius[i] - d;
    if (overlap > settings_.overlap_tolerance * p_.radius[i]) {
      throw InputError("particle id " + std::to_string(p_.id[i]) + " overlaps wall " +
                       std::to_string(nl_.wall_index[k]) + " by " + message_number(overlap) +
                       " m = " + message_number(overlap / p_.radius[i]) +
                       " of its radius, more than dem.time.overlap_tolerance = " +
                       message_number(settings_.overlap_tolerance) +
                       ": move the particles off the wall or raise the tolerance");
    }
  }
  if (bond_contacts_) {
    std::unordered_set<std::int64_t> in_group;
    for (const BoundaryGroup& g : groups_) {
      in_group.insert(g.ids.begin(), g.ids.end());
    }
    OverlapScratch scratch;
    OverlapGeometry g;
    for (std::size_t i = 0; i < p_.size(); ++i) {
      for (std::uint32_t e = nl_.offset[i]; e < nl_.offset[i + 1]; ++e) {
        const std::uint32_t j = nl_.other[e];
        if (in_group.count(p_.id[i]) || in_group.count(p_.id[j])) {
          continue;
        }
        double dx, dy;
        nl_.separation(p_, i, e, dx, dy);
        const double gap = std::hypot(dx, dy) - p_.radius[i] - p_.radius[j];
        if (!(gap < bonds_.law.gap_tolerance)) {
          continue;
        }
        if (p_.shape[i] == ShapeKind::Polygon || p_.shape[j] == ShapeKind::Polygon) {
          // Bounding circles overlap without the shapes touching: bond the shapes that touch
          // (or come within the tolerance: i's shape grown by it about its centre).
          const double sx = p_.x[i] - p_.x[j] - dx, sy = p_.y[i] - p_.y[j] - dy;
          const double grow = 1.0 + bonds_.law.gap_tolerance / p_.radius[i];
          if (!particle_overlap(p_, i, j, sx, sy, g, scratch, grow)) {
            continue;
          }
        }
        bonds_.add(p_, static_cast<std::uint32_t>(i), j);
      }
    }
  }
  n_initial_ = p_.size();
  {
    std::vector<std::pair<std::int64_t, double>> by_id;
    for (std::size_t i = 0; i < p_.size(); ++i) {
      by_id.emplace_back(p_.id[i], p_.mass[i]);
    }
    std::sort(by_id.begin(), by_id.end());
    initial_mass_ = 0.0;
    for (const auto& [id, m] : by_id) {
      initial_mass_ += m;
    }
  }
  removals_.clear();
  extra_builds_ = 0;
  force_dt_ = 0.0; // the set-up evaluation must not advance the tangential history
  ledger_ = EnergyLedger{};
  evaluate_forces();
  ledger_.dissipated_normal = ledger_.dissipated_tangential = ledger_.dissipated_rolling = 0.0;
  ledger_.kinetic = kinetic_energy();
  ledger_.initial = ledger_.total();
  force_dt_ = dt_;
  time_ = 0.0;
  step_ = 0;
  set_up_ = true;
}

std::vector<NeighborList::HistoryRecord> System::contact_history() const {
  if (current_ == Current::Bodies) {
    throw std::logic_error("System::contact_history while the state is in the kernel records");
  }
  return nl_.history(p_);
}

RunState System::state() const {
  if (current_ == Current::Bodies) {
    throw std::logic_error("System::state while the state is in the kernel records");
  }
  RunState st;
  st.particles = p_;
  st.walls = walls_;
  st.pair_history = nl_.history(p_);
  st.wall_history = nl_.wall_history(p_);
  st.bonds = bonds_.bonds;
  st.breaks = bonds_.breaks;
  st.groups = groups_;
  st.support = support_;
  st.removals = removals_;
  st.ledger = ledger_;
  st.time = time_;
  st.dt = dt_;
  st.step = step_;
  st.n_initial = n_initial_;
  st.initial_mass = initial_mass_;
  return st;
}

void System::resume(RunState st) {
  p_ = std::move(st.particles);
  groups_ = std::move(st.groups);
  for (BoundaryGroup& g : groups_) {
    g.by_region = false; // the members are the state's
  }
  support_ = std::move(st.support);
  bond_contacts_ = false; // the bonds are the state's, none are made
  bonds_.bonds = std::move(st.bonds);
  bonds_.changed();
  bonds_.breaks = std::move(st.breaks);
  settings_.dt = st.dt;
  settings_.overlap_tolerance = std::max(settings_.overlap_tolerance, 1.0); // our own state
  nl_.adopt_history(std::move(st.pair_history), std::move(st.wall_history));
  // setup() builds the list and evaluates the forces once at the current time with no
  // history increment: exactly what refresh() did when the state was taken (a second
  // evaluation would not be a no-op: a Coulomb slider at its limit moves by an ulp).
  time_ = st.time;
  resuming_ = true;
  setup();
  resuming_ = false;
  removals_ = std::move(st.removals);
  n_initial_ = static_cast<std::size_t>(st.n_initial);
  initial_mass_ = st.initial_mass;
  time_ = st.time;
  step_ = st.step;
  ledger_ = st.ledger;
}

void System::refresh() {
  update_neighbors(true);
  const EnergyLedger keep = ledger_;
  force_dt_ = 0.0;
  evaluate_forces();
  force_dt_ = dt_;
  const double en = ledger_.elastic_normal, et = ledger_.elastic_tangential,
               eb = ledger_.elastic_bond, removed = ledger_.removed;
  ledger_ = keep;
  ledger_.elastic_normal = en;
  ledger_.elastic_tangential = et;
  ledger_.elastic_bond = eb;
  ledger_.removed = removed;
}

System::Memory System::memory() const {
  Memory m;
  m.particles = p_.bytes();
  // The kernel's own records: the disc kernels' Body lines, or the polygon kernel's poses and
  // per-entry results.
  m.bodies = body_.capacity() * sizeof(Body) + poses_.bytes() +
             (pair_results_.capacity() + wall_results_.capacity()) * sizeof(ContactResult) +
             chunk_sums_.capacity() * sizeof(BlockSums);
  m.neighbor_list = nl_.bytes();
  m.bonds = bonds_.bonds.capacity() * sizeof(Bond);
  return m;
}

void System::update_neighbors(bool force) {
  if (!force && 4.0 * max_disp2_ <= skin_ * skin_) {
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (current_ == Current::Bodies) {
    sync_particles(); // the build reads and reorders Particles, then remakes the records
  }
  nl_.build(p_, domain_, walls_, skin_, keep_dashpot_, keep_roll_, settings_.sort_storage);
  make_blocks();
  sync_bodies();
  max_disp2_ = 0.0;
  seconds_neighbors += seconds_since(t0);
}

void System::sync_bodies() {
  if (!kernel_team_) { // the polygon kernel reads Particles
    body_.clear();
    current_ = Current::Particles;
    return;
  }
  const std::size_t n = p_.size();
  body_.resize(n);
  current_ = Current::Both;
  // In tasks: this runs in the step's single (a list build), where the team's other threads
  // would wait.
  const std::size_t chunk = 4096, n_chunks = (n + chunk - 1) / chunk;
#pragma omp taskloop grainsize(1) default(shared) if (n_chunks > 1)
  for (std::size_t c = 0; c < n_chunks; ++c) {
    for (std::size_t i = c * chunk; i < std::min(n, (c + 1) * chunk); ++i) {
      body_[i] = {p_.x[i],     p_.y[i],      p_.vx[i],       p_.vy[i],
                  p_.omega[i], p_.radius[i], p_.inv_mass[i], p_.mass[i]};
    }
  }
}

void System::sync_particles() {
  const std::size_t n = p_.size(), chunk = 4096, n_chunks = (n + chunk - 1) / chunk;
#pragma omp taskloop grainsize(1) default(shared) if (n_chunks > 1)
  for (std::size_t c = 0; c < n_chunks; ++c) {
    for (std::size_t i = c * chunk; i < std::min(n, (c + 1) * chunk); ++i) {
      const Body& b = body_[i];
      p_.x[i] = b.x;
      p_.y[i] = b.y;
      p_.vx[i] = b.vx;
      p_.vy[i] = b.vy;
      p_.omega[i] = b.w;
    }
  }
  current_ = Current::Both;
}

void System::make_blocks() {
  // A power of two up to 16 blocks of >= 1024 particles: enough for 16 threads' static
  // schedule, few enough that the pairs across block borders stay a few % of all pairs. It
  // depends on N only, never on the thread count, so neither does any summation order.
  const std::size_t n = p_.size();
  std::size_t nb = 1;
  while (nb < 16 && 2 * nb * 1024 <= n) {
    nb *= 2;
  }
  // Borders where the blocks' work is equal, not their particle counts: a settled bed's pairs
  // touch at the bottom and hardly at the top, and cell order puts the bottom first, so equal
  // counts gave one of two threads 2.3x the other's pair work (19,800 discs, bench/dem_vs_lammps).
  // The work of particle i: kParticle + its list entries + k_touch per entry touching now. The
  // borders follow the state, never the thread count (nor the timing: the pair pass auto
  // picks changes the speed, never the borders), so neither do the sums.
  block_start_.resize(nb + 1);
  const std::vector<std::uint32_t>& off = nl_.offset;
  block_start_[0] = 0;
  block_start_[nb] = static_cast<std::uint32_t>(n);
  if (off.size() == n + 1 && nb > 1) {
    constexpr double kParticle = 2.0; // in list entries' worth (a distance test)
    work_.resize(n + 1);
    touch_.resize(n);
    work_[0] = 0.0;
    // Each particle's work in tasks of the step's team (this runs in its single), then summed.
    const std::size_t chunk = 4096, n_chunks = (n + chunk - 1) / chunk;
    regular_.assign(n_chunks, 0);
#pragma omp taskloop grainsize(1) default(shared) if (n_chunks > 1)
    for (std::size_t c = 0; c < n_chunks; ++c) {
      std::uint64_t last = ~std::uint64_t{0}; // entry count and touching pattern of i - 1
      std::size_t regular = 0;
      for (std::size_t i = c * chunk; i < std::min(n, (c + 1) * chunk); ++i) {
        std::uint32_t touching = 0;
        std::uint64_t pattern = std::uint64_t{off[i + 1] - off[i]} << 32;
        for (std::uint32_t e = off[i]; e < off[i + 1]; ++e) {
          double dx, dy;
          nl_.separation(p_, i, e, dx, dy);
          const double rr = p_.radius[i] + p_.radius[nl_.other[e]];
          const std::uint32_t t = dx * dx + dy * dy < rr * rr ? 1 : 0;
          touching += t;
          pattern |= e - off[i] < 32 ? std::uint64_t{t} << (e - off[i]) : 0;
        }
        regular += pattern == last ? 1 : 0;
        last = pattern;
        work_[i + 1] = kParticle + static_cast<double>(off[i + 1] - off[i]);
        touch_[i] = touching;
      }
      regular_[c] = regular;
    }
    // What a touching entry costs depends on how well the branch predictor knows the
    // pattern (and so on the pass auto picks): on a lattice, where most particles' pattern
    // of touching entries is their predecessor's (57-78 % on the hex scene of
    // bench/dem_vs_lammps), ~6 distance tests (the law and the forces after a predicted
    // branch); where contacts touch at random (a bed: 9-10 % regular), ~2.5 in either pass
    // (the +-20 % bed, 2e4 discs: with 6 the upper half's thread had 10 % more pair work and
    // two threads ran 5 % slower). Between the two the share of regular particles decides,
    // half or more counting as a lattice.
    std::size_t regular = 0;
    for (const std::size_t r : regular_) {
      regular += r;
    }
    const double share = static_cast<double>(regular) / static_cast<double>(n);
    const double k_touch = 2.5 + 3.5 * std::min(1.0, 2.0 * share);
    for (std::size_t i = 0; i < n; ++i) {
      work_[i + 1] += work_[i] + k_touch * static_cast<double>(touch_[i]);
    }
    std::size_t i = 0;
    for (std::size_t b = 1; b < nb; ++b) {
      const double target = work_[n] * static_cast<double>(b) / static_cast<double>(nb);
      while (i < n && work_[i] < target) {
        ++i;
      }
      block_start_[b] = static_cast<std::uint32_t>(i);
    }
  } else {
    for (std::size_t b = 1; b < nb; ++b) {
      block_start_[b] = static_cast<std::uint32_t>(b * n / nb);
    }
  }
  if (far_.size() != nb * nb) {
    far_.clear();
    far_.resize(nb * nb);
  }
  if (block_sums_.size() != nb) { // not otherwise: other threads may be reading them
    block_sums_.assign(nb, BlockSums{});
  }
}

void System::compute_forces() {
  kernel_(*this); // every kernel's loops are worksharing loops of the step's team
}

std::exception_ptr System::move_boundaries_and_update_neighbors() {
  try {
    for (BoundaryGroup& g : groups_) {
      ledger_.external_work += g.drift(p_, dt_, time_);
    }
    if (!support_.empty()) {
      ledger_.external_work += support_.drift_work(p_, dt_, time_);
    }
    max_disp2_ = block_disp2();
    remove_particles();
    update_neighbors(false);
  } catch (...) {
    return std::current_exception(); // an exception may not leave the parallel region
  }
  return nullptr;
}

void System::refresh_extra_indices() {
  if (nl_.n_builds() == extra_builds_) {
    return;
  }
  extra_builds_ = nl_.n_builds();
  bonds_.refresh_indices(p_);
  for (BoundaryGroup& g : groups_) {
    g.refresh_indices(p_);
  }
  if (!support_.empty()) {
    support_.refresh_indices(p_);
  }
}

void System::evaluate_forces() {
  kernel_(*this); // outside a parallel region its worksharing loops run on this thread
  combine_contact_sums();
  evaluate_extra_forces();
}

void System::evaluate_extra_forces() {
  if (bonds_.empty() && groups_.empty() && support_.empty()) {
    return; // a scene without bonds, groups or a support pays one branch
  }
  refresh_extra_indices();
  if (!bonds_.empty()) {
    const double lx = domain_.periodic_x ? domain_.lx() : 0.0;
    const double ly = domain_.periodic_y ? domain_.ly() : 0.0;
    double released = 0.0;
    ledger_.elastic_bond =
        bonds_.add_forces(p_, force_dt_, time_ + force_dt_, lx, ly, released, threads_);
    ledger_.removed += released; // a broken bond's stored energy leaves with it
  } else {
    ledger_.elastic_bond = 0.0;
  }
  if (!support_.empty()) {
    support_.apply(p_, time_ + force_dt_);
  }
  // A group's stop is an inelastic impact: its energy is booked with the local damping.
  for (const BoundaryGroup& g : groups_) {
    ledger_.dissipated_local += g.apply(p_, time_ + force_dt_);
  }
}

void System::remove_particles() {
  if (!sink_.enabled && limit_.kind == DomainLimit::Kind::None) {
    return;
  }
  std::vector<char> gone;
  if (mark_removals(p_, sink_, limit_, time_ + dt_, gone, removals_) == 0) {
    return;
  }
  for (std::size_t k = 0; k < p_.size(); ++k) {
    if (gone[k]) {
      const double inertia = p_.inv_inertia[k] > 0.0 ? 1.0 / p_.inv_inertia[k] : 0.0;
      ledger_.removed += 0.5 * p_.mass[k] * (p_.vx[k] * p_.vx[k] + p_.vy[k] * p_.vy[k]) +
                         0.5 * inertia * p_.omega[k] * p_.omega[k];
    }
  }
  nl_.save_history(p_); // by id, while the list's indices still match the storage
  p_.remove(gone);
  // The rebuild drops the contact history of the removed (it is carried by id pair) and the
  // next force evaluation drops their bonds and group memberships.
  update_neighbors(true);
}

namespace {

using kick::cundall;

// Where the kick pass keeps the state: in Particles alone (no Body records: polygon scenes),
// in both, or in the Body records alone (System's lazy mode).
enum class State { Particles, Both, Bodies };

// The separate integration pass, block by block (the blocks' sums in block order).
template <bool Fused, bool Local, State Where>
void kick_drift(const kick::Arrays& a, const std::vector<std::uint32_t>& start,
                std::vector<System::BlockSums>& sums, double dt, double gx, double gy,
                double alpha) {
  const double h = 0.5 * dt;
  const long nb = static_cast<long>(start.size()) - 1;
#pragma omp for schedule(static)
  for (long b = 0; b < nb; ++b) {
    kick::Sums k;
    const long lo = start[static_cast<std::size_t>(b)], hi = start[static_cast<std::size_t>(b) + 1];
    if constexpr (Where == State::Bodies) {
      for (long i = lo; i < hi; ++i) {
        kick::one_body<Fused, Local>(a, i, dt, h, gx, gy, alpha, k);
      }
    } else {
      for (long i = lo; i < hi; ++i) {
        kick::one<Fused, Local, Where == State::Both>(a, i, dt, h, gx, gy, alpha, k);
      }
    }
    System::BlockSums& sb = sums[static_cast<std::size_t>(b)];
    sb.work = k.work;
    sb.local = k.local;
    sb.disp2 = k.disp2;
  }
}

} // namespace

void System::integrate_first_half(bool fused, bool lazy) {
  // Called by every thread of the step's team (or by one thread): the loop is an orphaned
  // worksharing loop over the blocks, the rest runs once.
  const kick::Arrays a{
      p_.x.data(),        p_.y.data(),           p_.vx.data(),
      p_.vy.data(),       p_.theta.data(),       p_.omega.data(),
      p_.fx.data(),       p_.fy.data(),          p_.torque.data(),
      p_.inv_mass.data(), p_.inv_inertia.data(), p_.mass.data(),
      nl_.x_ref.data(),   nl_.y_ref.data(),      body_.empty() ? nullptr : body_.data()};
  const double gx = settings_.gravity_x, gy = settings_.gravity_y;
  const double alpha = settings_.local_damping;
  auto pass = [&]<State Where>() {
    if (alpha == 0.0) {
      if (fused) {
        kick_drift<true, false, Where>(a, block_start_, block_sums_, dt_, gx, gy, alpha);
      } else {
        kick_drift<false, false, Where>(a, block_start_, block_sums_, dt_, gx, gy, alpha);
      }
    } else {
      if (fused) {
        kick_drift<true, true, Where>(a, block_start_, block_sums_, dt_, gx, gy, alpha);
      } else {
        kick_drift<false, true, Where>(a, block_start_, block_sums_, dt_, gx, gy, alpha);
      }
    }
  };
  if (lazy) {
    pass.template operator()<State::Bodies>();
  } else if (a.body) {
    pass.template operator()<State::Both>();
  } else {
    pass.template operator()<State::Particles>();
  }
}

void System::book_first_half() {
  kick_end_ = std::chrono::steady_clock::now();
  double work = 0.0, local = 0.0;
  for (const BlockSums& b : block_sums_) { // block order: thread-independent sums
    work += b.work;
    local += b.local;
  }
  if (!p_.fx_ext.empty()) { // the drift just done was dt * v
    for (std::size_t i = 0; i < p_.size(); ++i) {
      const double vx = current_ == Current::Bodies ? body_[i].vx : p_.vx[i];
      const double vy = current_ == Current::Bodies ? body_[i].vy : p_.vy[i];
      work += dt_ * (p_.fx_ext[i] * vx + p_.fy_ext[i] * vy) * (p_.inv_mass[i] > 0.0 ? 1.0 : 0.0);
    }
  }
  ledger_.external_work += work;
  ledger_.dissipated_local += local;
}

double System::block_disp2() const {
  double disp2 = 0.0;
  for (const BlockSums& b : block_sums_) {
    disp2 = std::max(disp2, b.disp2);
  }
  return disp2;
}

void System::integrate_second_half(bool check, bool guard) {
  const auto t0 = std::chrono::steady_clock::now();
  // Block by block on the static schedule of the step's loops, so each thread kicks (and
  // syncs, and checks) the particles whose lines its pair pass just left in its cache.
  const bool sync = current_ == Current::Bodies;
  const bool overlaps = guard && settings_.overlap_limit > 0.0;
  current_ = Current::Particles; // the kick below changes Particles' velocities only
  const double h = 0.5 * dt_, alpha = settings_.local_damping;
  double* __restrict x = p_.x.data();
  double* __restrict y = p_.y.data();
  double* __restrict vx = p_.vx.data();
  double* __restrict vy = p_.vy.data();
  double* __restrict w = p_.omega.data();
  const double* __restrict fx = p_.fx.data();
  const double* __restrict fy = p_.fy.data();
  const double* __restrict tq = p_.torque.data();
  const double* __restrict im = p_.inv_mass.data();
  const double* __restrict ii = p_.inv_inertia.data();
  const double* __restrict m = p_.mass.data();
  const Body* __restrict bd = body_.data();
  const long nb = static_cast<long>(block_start_.size()) - 1;
  if (guard) {
    block_scans_.assign(static_cast<std::size_t>(nb), BlowupScan{});
  }
#pragma omp parallel num_threads(threads_) if (threads_ > 1)
  {
#pragma omp for schedule(static)
    for (long b = 0; b < nb; ++b) {
      const long lo = block_start_[static_cast<std::size_t>(b)];
      const long hi = block_start_[static_cast<std::size_t>(b) + 1];
      if (sync) { // as sync_particles, with this loop's pointers
        for (long i = lo; i < hi; ++i) {
          x[i] = bd[i].x;
          y[i] = bd[i].y;
          vx[i] = bd[i].vx;
          vy[i] = bd[i].vy;
          w[i] = bd[i].w;
        }
      }
      double local = 0.0;
      if (alpha == 0.0) {
        for (long i = lo; i < hi; ++i) {
          vx[i] += h * fx[i] * im[i];
          vy[i] += h * fy[i] * im[i];
          w[i] += h * tq[i] * ii[i];
        }
      } else {
        for (long i = lo; i < hi; ++i) {
          const double dfx = cundall(alpha, fx[i], vx[i]), dfy = cundall(alpha, fy[i], vy[i]),
                       dtq = cundall(alpha, tq[i], w[i]);
          const double ux = vx[i] + h * (fx[i] + dfx) * im[i],
                       uy = vy[i] + h * (fy[i] + dfy) * im[i],
                       uw = w[i] + h * (tq[i] + dtq) * ii[i];
          local -= kick::local_share<true>(h, im[i], fx[i], dfx, vx[i]) +
                   kick::local_share<true>(h, im[i], fy[i], dfy, vy[i]) +
                   kick::local_share<true>(h, ii[i], tq[i], dtq, w[i]);
          vx[i] = ux;
          vy[i] = uy;
          w[i] = uw;
        }
      }
      BlockSums& sum = block_sums_[static_cast<std::size_t>(b)];
      sum.local = local;
      if (check) {
        double e = 0.0;
        for (long i = lo; i < hi; ++i) {
          const double inertia = ii[i] > 0.0 ? 1.0 / ii[i] : 0.0;
          e += 0.5 * m[i] * (vx[i] * vx[i] + vy[i] * vy[i]) + 0.5 * inertia * w[i] * w[i];
        }
        sum.kinetic = e;
      }
      if (guard) {
        scan_velocities(static_cast<std::size_t>(lo), static_cast<std::size_t>(hi),
                        block_scans_[static_cast<std::size_t>(b)]);
      }
    }
    if (overlaps) { // after the loop's barrier: every block's positions are in Particles
#pragma omp for schedule(static)
      for (long b = 0; b < nb; ++b) {
        scan_overlaps(block_start_[static_cast<std::size_t>(b)],
                      block_start_[static_cast<std::size_t>(b) + 1],
                      block_scans_[static_cast<std::size_t>(b)]);
      }
    }
  }
  if (alpha != 0.0) {
    for (const BlockSums& b : block_sums_) {
      ledger_.dissipated_local += b.local;
    }
  }
  seconds_integrate += seconds_since(t0);
  if (check) {
    double kinetic = 0.0;
    for (const BlockSums& b : block_sums_) { // block order: thread-independent
      kinetic += b.kinetic;
    }
    check_energy(kinetic);
  }
  if (guard) {
    BlowupScan all;
    for (const BlowupScan& b : block_scans_) {
      all.merge(b);
    }
    report_blowup(all);
  }
}

void System::advance(bool synchronize, bool continuing) {
  if (!set_up_) {
    setup();
  }
  // The step's one parallel region: kick + drift, then (one thread, only when there is any)
  // the serial pieces and the neighbour rebuild, then the force kernel. Three barriers in a
  // plain step: after the drift, after the pair forces, and the region's end.
  const bool fused = kick_pending_;
  // Lazy: the kick takes the state from the Body records and leaves Particles behind (one
  // line per particle instead of seven arrays), when nothing but this class has run since
  // the records were last written (continuing a run()) and nothing in the step reads
  // Particles' state (bonds, groups, sink and domain limit do).
  const bool lazy = continuing && current_ != Current::Particles && kernel_team_ &&
                    bonds_.empty() && groups_.empty() && support_.empty() && !sink_.enabled &&
                    limit_.kind == DomainLimit::Kind::None;
  if (!lazy && current_ == Current::Bodies) {
    sync_particles();
  }
  if (lazy) {
    current_ = Current::Bodies; // as soon as the kick below has run (book_first_half reads it)
  } else {
    current_ = body_.empty() ? Current::Particles : Current::Both; // the kick writes both
  }
  const bool serial_scene = !groups_.empty() || !support_.empty() || sink_.enabled ||
                            limit_.kind != DomainLimit::Kind::None;
  const auto t0 = std::chrono::steady_clock::now();
  auto t1 = t0, t2 = t0;
  kick_end_ = t0;
  std::exception_ptr error; // an exception may not leave a parallel region: carried out
  // The phases of a step, in order: integrate_first_half, move_boundaries_and_update_neighbors
  // (when the scene has boundaries or a sink, or a particle moved half the skin),
  // compute_forces (then, after the region, combine_contact_sums and evaluate_extra_forces),
  // integrate_second_half (or fused into the next step's first).
  choose_pair_pass();
#pragma omp parallel num_threads(threads_) if (threads_ > 1)
  {
    integrate_first_half(fused, lazy); // ends with a barrier: every block's sums are in
    // Every thread reaches the same decision from the same block sums: nothing writes them
    // before the single below (make_blocks reallocates them only when N changed, which only
    // a sink or a domain limit does, and then serial_scene decides without reading them).
    if (serial_scene || 4.0 * block_disp2() > skin_ * skin_) {
#pragma omp single
      {
        book_first_half();
        t1 = std::chrono::steady_clock::now();
        error = move_boundaries_and_update_neighbors();
        t2 = std::chrono::steady_clock::now();
      }
    } else {
#pragma omp single nowait
      book_first_half(); // reads the integration sums, which the kernel leaves alone
    }
    if (!error) { // every thread sees it after the single's barrier and skips the kernel
      compute_forces();
    }
  }
  if (t2 == t0) { // no serial phase: forces from the kick's end
    t1 = t2 = kick_end_;
  }
  combine_contact_sums();
  if (error) {
    std::rethrow_exception(error);
  }
  evaluate_extra_forces();
  const auto t3 = std::chrono::steady_clock::now();
  seconds_integrate += std::chrono::duration<double>(t1 - t0).count();
  seconds_forces += std::chrono::duration<double>(t3 - t2).count();
  time_pair_pass(std::chrono::duration<double>(t3 - t2).count());
  time_ += dt_;
  ++step_;
  const bool check = settings_.energy_check_every > 0 && step_ % settings_.energy_check_every == 0;
  const bool guard = settings_.guard_every > 0 && step_ % settings_.guard_every == 0;
  if (synchronize || check || guard) {
    integrate_second_half(check, guard); // and the checks, on the kick's pass
    kick_pending_ = false;
  } else {
    kick_pending_ = true; // done by the next step's first pass
  }
}

// Under auto, a trial every kTunePeriod steps: kTrialSteps steps, the two passes alternating,
// each pass's fastest step kept (a step the machine took the core from says nothing of the
// pass). Both give the same bits, so the choice changes only the speed.
constexpr std::int64_t kTunePeriod = 500;
constexpr int kTrialSteps = 16;

void System::choose_pair_pass() {
  if (!kernel_team_) {
    return;
  }
  if (settings_.pair_pass != Settings::PairPass::Auto) {
    vector_pass_ = settings_.pair_pass == Settings::PairPass::Vectorised;
    return;
  }
  if (trial_.left == 0 && step_ >= trial_.next) {
    trial_.left = kTrialSteps;
    trial_.seconds[0] = trial_.seconds[1] = std::numeric_limits<double>::infinity();
  }
  if (trial_.left > 0) {
    vector_pass_ = trial_.left % 2 == 0;
  }
}

void System::time_pair_pass(double kernel_seconds) {
  if (!kernel_team_) {
    return;
  }
  ++kernel_steps;
  vectorised_steps += vector_pass_ ? 1 : 0;
  if (trial_.left == 0) {
    return;
  }
  double& best = trial_.seconds[vector_pass_ ? 1 : 0];
  best = std::min(best, kernel_seconds);
  if (--trial_.left == 0) {
    vector_pass_ = trial_.seconds[1] <= trial_.seconds[0];
    trial_.next = step_ + kTunePeriod;
  }
}

void System::BlowupScan::merge(const BlowupScan& later) {
  if (bad == ~std::size_t{0}) {
    bad = later.bad;
  }
  if (later.worst > worst) { // strictly: the first of equal overlaps, as one pass in order
    worst = later.worst;
    wi = later.wi;
    wj = later.wj;
  }
}

void System::scan_velocities(std::size_t lo, std::size_t hi, BlowupScan& s) const {
  for (std::size_t i = lo; i < hi && s.bad == ~std::size_t{0}; ++i) {
    if (!std::isfinite(p_.vx[i]) || !std::isfinite(p_.vy[i]) || !std::isfinite(p_.omega[i])) {
      s.bad = i;
    }
  }
}

void System::scan_overlaps(std::size_t lo, std::size_t hi, BlowupScan& s) const {
  for (std::size_t i = lo; i < hi; ++i) {
    if (p_.shape[i] != ShapeKind::Disc) {
      continue;
    }
    for (std::uint32_t e = nl_.offset[i]; e < nl_.offset[i + 1]; ++e) {
      const std::uint32_t j = nl_.other[e];
      if (p_.shape[j] != ShapeKind::Disc) {
        continue;
      }
      double dx, dy;
      nl_.separation(p_, i, e, dx, dy);
      const double f =
          (p_.radius[i] + p_.radius[j] - std::hypot(dx, dy)) / std::min(p_.radius[i], p_.radius[j]);
      if (f > s.worst) {
        s.worst = f;
        s.wi = i;
        s.wj = j;
      }
    }
  }
}

void System::report_blowup(const BlowupScan& s) const {
  if (s.bad != ~std::size_t{0}) {
    throw InstabilityError("particle id " + std::to_string(p_.id[s.bad]) +
                           " has a non-finite velocity at step " + std::to_string(step_) +
                           " (t = " + message_number(time_) +
                           " s): the run blew up; dt/dt_crit = " + message_number(dt_ / dt_crit_) +
                           ": lower dt (dem.time.safety or dem.time.dt)." + " Run stopped.");
  }
  if (settings_.overlap_limit > 0.0 && s.worst > settings_.overlap_limit) {
    throw InstabilityError(
        "particles id " + std::to_string(p_.id[s.wi]) + " and " + std::to_string(p_.id[s.wj]) +
        " overlap by " + message_number(s.worst) + " of the smaller radius at step " +
        std::to_string(step_) + " (t = " + message_number(time_) +
        " s), beyond dem.time.overlap_limit = " + message_number(settings_.overlap_limit) +
        ": the contact law no longer describes them. The load is "
        "too large for the contacts (raise dem.contact.kn, lower the load) or dt too large " +
        "(dt/dt_crit = " + message_number(dt_ / dt_crit_) + "). Run stopped.");
  }
}

void System::set_bond_law(const BondLaw& law, bool bond_contacts) {
  bonds_.law = law;
  bond_contacts_ = bond_contacts;
}

void System::add_bond(std::int64_t id_i, std::int64_t id_j) {
  if (!bonds_.law.enabled()) {
    throw InputError("add_bond: no bond law (call set_bond_law before setup)");
  }
  if (!set_up_) {
    setup();
  }
  const std::vector<std::size_t> at = p_.index_of_ids();
  auto index = [&](std::int64_t id) {
    if (id < 0 || static_cast<std::size_t>(id) >= at.size() ||
        at[static_cast<std::size_t>(id)] >= p_.size()) {
      throw InputError("add_bond: no particle id " + std::to_string(id));
    }
    return static_cast<std::uint32_t>(at[static_cast<std::size_t>(id)]);
  };
  bonds_.add(p_, index(id_i), index(id_j));
}

void System::step() {
  advance(true, false);
}

void System::set_external_forces(std::vector<double> fx, std::vector<double> fy) {
  if (fx.size() != p_.size() || fy.size() != p_.size()) {
    throw InputError("external forces: " + std::to_string(fx.size()) + " values for " +
                     std::to_string(p_.size()) + " particles");
  }
  // The current forces (which start the next kick) swap the old external force for the new
  // (one branch for the array, not one per particle: the loop vectorises).
  const std::size_t n = p_.size();
  double* gx = p_.fx.data();
  double* gy = p_.fy.data();
  if (p_.fx_ext.empty()) {
    for (std::size_t i = 0; i < n; ++i) {
      gx[i] += fx[i];
      gy[i] += fy[i];
    }
  } else {
    const double* ox = p_.fx_ext.data();
    const double* oy = p_.fy_ext.data();
    for (std::size_t i = 0; i < n; ++i) {
      gx[i] += fx[i] - ox[i];
      gy[i] += fy[i] - oy[i];
    }
  }
  p_.fx_ext = std::move(fx);
  p_.fy_ext = std::move(fy);
}

void System::run(std::int64_t n_steps) {
  for (std::int64_t k = 0; k < n_steps; ++k) {
    advance(k + 1 == n_steps, k > 0);
  }
}

double System::kinetic_energy() const {
  double e = 0.0;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const double inertia = p_.inv_inertia[i] > 0.0 ? 1.0 / p_.inv_inertia[i] : 0.0;
    e += 0.5 * p_.mass[i] * (p_.vx[i] * p_.vx[i] + p_.vy[i] * p_.vy[i]) +
         0.5 * inertia * p_.omega[i] * p_.omega[i];
  }
  return e;
}

EnergyLedger System::ledger() const {
  EnergyLedger l = ledger_;
  l.kinetic = kinetic_energy();
  return l;
}

void System::check_energy(double kinetic) const {
  EnergyLedger l = ledger_;
  l.kinetic = kinetic;
  const double growth = l.balance() / l.scale();
  if (!std::isfinite(l.total()) || growth > growth_tolerance_) {
    throw InstabilityError(
        "energy grew without a source at step " + std::to_string(step_) +
        " (t = " + message_number(time_) + " s): kinetic + elastic = " + message_number(l.total()) +
        " J, but initial + external work - "
        "dissipated = " +
        message_number(l.initial + l.external_work - l.dissipated()) + " J; relative growth " +
        message_number(growth) + " > " + message_number(growth_tolerance_) +
        ". dt/dt_crit = " + message_number(dt_ / dt_crit_) + ": lower dt. Run stopped.");
  }
}

double System::solid_area() const {
  double a = 0.0;
  for (std::size_t k = 0; k < p_.size(); ++k) {
    const Polygon* poly = p_.has_polygons() ? p_.polygon_at(k) : nullptr;
    a += poly ? poly->area : std::numbers::pi * p_.radius[k] * p_.radius[k];
  }
  return a;
}

} // namespace dem
