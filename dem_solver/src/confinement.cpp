#include "dem/confinement.hpp"
#include "message_number.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <string>

namespace dem {
namespace {

// A chord of the packing's ring at radius r: both ends at r from the centre (to round-off).
bool chord_at(const Wall& w, double cx, double cy, double r) {
  if (w.kind != Wall::Kind::Segment) {
    return false;
  }
  const double tol = 1e-9 * std::max(r, 1e-12);
  return std::abs(std::hypot(w.x0 - cx, w.y0 - cy) - r) < tol &&
         std::abs(std::hypot(w.x1 - cx, w.y1 - cy) - r) < tol;
}

} // namespace

std::vector<RingStress> ring_stress(const System& s, double cx, double cy, double r_in,
                                    double r_out, int rings) {
  std::vector<RingStress> out(static_cast<std::size_t>(std::max(rings, 1)));
  const double w = (r_out - r_in) / static_cast<double>(out.size());
  for (std::size_t k = 0; k < out.size(); ++k) {
    out[k].r_min = r_in + w * static_cast<double>(k);
    out[k].r_max = out[k].r_min + w;
  }
  const Particles& p = s.particles();
  const std::vector<std::size_t> at = p.index_of_ids();
  auto ring_of = [&](std::size_t i) -> int {
    const double r = std::hypot(p.x[i] - cx, p.y[i] - cy);
    if (r < r_in || r >= r_out) {
      return -1;
    }
    return std::min(static_cast<int>((r - r_in) / w), static_cast<int>(out.size()) - 1);
  };
  // sigma of a grain = sum over its contacts of (x_c - x_i) (x) f_i, in the polar frame at
  // its centre; compression positive, so minus the usual tensile-positive sign.
  auto add = [&](std::size_t i, double px, double py, double fx, double fy) {
    const int k = ring_of(i);
    if (k < 0) {
      return;
    }
    const double rx = px - p.x[i], ry = py - p.y[i];
    const double r = std::hypot(p.x[i] - cx, p.y[i] - cy);
    const double ex = (p.x[i] - cx) / r, ey = (p.y[i] - cy) / r; // radial unit vector
    const double lr = rx * ex + ry * ey, lt = -rx * ey + ry * ex;
    const double fr = fx * ex + fy * ey, ft = -fx * ey + fy * ex;
    RingStress& q = out[static_cast<std::size_t>(k)];
    q.radial -= lr * fr;
    q.hoop -= lt * ft;
    q.shear -= 0.5 * (lr * ft + lt * fr);
  };
  for (const ContactRecord& c : s.contacts()) {
    // Force on i: fn along n (from j to i, compressive positive pushes i away from j) and ft
    // along t = (-n_y, n_x).
    const double fx = c.fn * c.nx - c.ft * c.ny, fy = c.fn * c.ny + c.ft * c.nx;
    add(at[static_cast<std::size_t>(c.id_i)], c.px, c.py, fx, fy);
    if (c.id_j >= 0) {
      add(at[static_cast<std::size_t>(c.id_j)], c.px, c.py, -fx, -fy);
    }
  }
  // Bonds act in parallel with the contacts: the force of each on i at its lever point.
  const BondLaw& law = s.bonds().law;
  for (const Bond& b : s.bonds().bonds) {
    const std::size_t i = at[static_cast<std::size_t>(b.id_i)];
    const std::size_t j = at[static_cast<std::size_t>(b.id_j)];
    if (i >= p.size() || j >= p.size()) {
      continue;
    }
    const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dist = std::hypot(dx, dy);
    const double nx = dx / dist, ny = dy / dist, tx = -ny, ty = nx;
    const double fn = law.kn * (dist - b.rest_length), ft = -law.kt * b.shear;
    const double fx = -fn * nx + ft * tx, fy = -fn * ny + ft * ty; // on i
    const double li = dist * p.radius[i] / (p.radius[i] + p.radius[j]);
    const double px = p.x[i] - li * nx, py = p.y[i] - li * ny;
    add(i, px, py, fx, fy);
    add(j, px, py, -fx, -fy);
  }
  for (std::size_t i = 0; i < p.size(); ++i) {
    const int k = ring_of(i);
    if (k >= 0) {
      ++out[static_cast<std::size_t>(k)].grains;
    }
  }
  const double t = s.settings().thickness;
  for (RingStress& q : out) {
    const double area = std::numbers::pi * (q.r_max * q.r_max - q.r_min * q.r_min) * t;
    q.radial /= area;
    q.hoop /= area;
    q.shear /= area;
  }
  return out;
}

ConfinedState confine(const PackingSpec& pack, const ConfinementSpec& spec,
                      const PackingResult& packing, const ContactLaw& law, Settings settings,
                      const Domain& domain) {
  if (pack.region != PackingSpec::Region::Annulus) {
    throw InputError("dem.confinement needs dem.packing.region = \"annulus\" (the hole and the "
                     "outer ring), not \"box\"");
  }
  if (!(spec.stress > 0.0)) {
    throw InputError("key 'dem.confinement.stress' = " + message_number(spec.stress) +
                     " Pa: the in-situ stress must be positive");
  }
  if (spec.segments < 3) {
    throw InputError("key 'dem.confinement.segments' = " + std::to_string(spec.segments) +
                     ": at least 3 arcs are needed to hold the ring");
  }
  const double cx = pack.center_x, cy = pack.center_y;
  const double r_in = pack.inner_radius, r_out = pack.outer_radius;
  const double layer = boundary_layer(spec, pack);
  if (!(layer < 0.5 * (r_out - r_in))) {
    throw InputError("key 'dem.confinement.layer' = " + message_number(layer) +
                     " m: the boundary ring must be thinner than half the annulus (" +
                     message_number(0.5 * (r_out - r_in)) + " m)");
  }

  ConfinedState out;
  out.boundary_radius = r_out - layer;
  const double pi = std::numbers::pi;
  out.arc_force = spec.stress * settings.thickness * 2.0 * out.boundary_radius *
                  std::sin(pi / static_cast<double>(spec.segments));

  // Walls: the inner chords hold the hole; the outer ones stay while the load comes in, as a
  // stop behind the arcs (the packing's own pressure would push the arcs out at first and open
  // gaps between them for grains to escape through), and go for the run.
  std::vector<Wall> walls, inner, outer;
  for (const Wall& w : packing.walls) {
    if (chord_at(w, cx, cy, r_out)) {
      outer.push_back(w);
    } else {
      (r_in > 0.0 && chord_at(w, cx, cy, r_in) ? inner : walls).push_back(w);
    }
  }
  const std::size_t first_inner = walls.size();
  out.walls = walls;
  walls.insert(walls.end(), inner.begin(), inner.end());
  const std::size_t first_outer = walls.size();
  walls.insert(walls.end(), outer.begin(), outer.end());

  const Particles& p0 = packing.particles;
  // The arcs: every grain with its centre in the ring, by angle.

  std::vector<BoundaryGroup> arcs(static_cast<std::size_t>(spec.segments));
  for (std::size_t k = 0; k < arcs.size(); ++k) {
    BoundaryGroup& g = arcs[k];
    g.name = "ring_" + std::to_string(k);
    const double a0 = 2.0 * pi * static_cast<double>(k) / spec.segments;
    const double a1 = 2.0 * pi * static_cast<double>(k + 1) / spec.segments;
    const double mid = 0.5 * (a0 + a1);
    g.dir_x = -std::cos(mid);
    g.dir_y = -std::sin(mid);
    g.force_x = out.arc_force * g.dir_x;
    g.force_y = out.arc_force * g.dir_y;
    g.region.kind = Region::Kind::Sector;
    g.region.cx = cx;
    g.region.cy = cy;
    g.region.r_min = out.boundary_radius;
    g.region.r_max = r_out;
    g.region.angle_min = a0;
    g.region.angle_max = a1;
  }
  for (std::size_t i = 0; i < p0.size(); ++i) {
    const double dx = p0.x[i] - cx, dy = p0.y[i] - cy;
    if (std::hypot(dx, dy) < out.boundary_radius) {
      continue;
    }
    double a = std::atan2(dy, dx);
    if (a < 0.0) {
      a += 2.0 * pi;
    }
    const auto k =
        std::min(static_cast<std::size_t>(a / (2.0 * pi) * spec.segments), arcs.size() - 1);
    arcs[k].ids.push_back(p0.id[i]);
  }
  for (BoundaryGroup& g : arcs) {
    if (g.ids.empty()) {
      throw InputError("dem.confinement: arc '" + g.name + "' holds no grain; use fewer " +
                       "segments or a deeper layer (dem.confinement.layer)");
    }
    std::sort(g.ids.begin(), g.ids.end());
    g.ramp_time = spec.ramp;
  }

  settings.local_damping = spec.local_damping;
  settings.energy_check_every = 0; // the ramp feeds energy in on purpose
  settings.gravity_x = settings.gravity_y = 0.0;
  System s(packing.particles, walls, domain, law, settings);
  for (const BoundaryGroup& g : arcs) {
    s.add_group(g);
  }
  s.setup();
  const auto ramp_steps = static_cast<std::int64_t>(std::ceil(spec.ramp / s.dt()));
  std::int64_t steps = 0;
  while (steps < ramp_steps) {
    const std::int64_t n = std::min<std::int64_t>(ramp_steps - steps, 500);
    s.run(n);
    steps += n;
  }
  const std::int64_t most = ramp_steps + std::max<std::int64_t>(spec.settle_steps, 0);
  while (steps < most) {
    s.run(200);
    steps += 200;
    const EnergyLedger l = s.ledger();
    if (l.kinetic < spec.settle_ratio * l.elastic()) {
      break;
    }
  }
  const EnergyLedger l = s.ledger();
  out.steps = steps;
  out.kinetic = l.kinetic;
  out.elastic = l.elastic();
  // Two grain diameters clear of the hole's wall and of the ring: Love's average counts only
  // the inner half of the contacts across a ring's edge, which biases the layers next to a
  // boundary low.
  const double clear = 4.0 * pack.radius_max;
  out.stress = ring_stress(s, cx, cy, r_in + clear, out.boundary_radius - clear, 4);

  // The inner chords' forces on each grain become the support released in the run.
  std::map<std::int64_t, std::pair<double, double>> held;
  const auto index = s.particles().index_of_ids();
  const Particles& loaded = s.particles();
  for (const ContactRecord& c : s.contacts()) {
    if (c.id_j >= 0) {
      const std::size_t i = index[static_cast<std::size_t>(c.id_i)];
      const std::size_t j = index[static_cast<std::size_t>(c.id_j)];
      if (loaded.shape[i] == ShapeKind::Disc && loaded.shape[j] == ShapeKind::Disc) {
        const double ratio = c.overlap / std::min(loaded.radius[i], loaded.radius[j]);
        if (ratio > out.largest_overlap) {
          out.largest_overlap = ratio, out.overlap_id_i = c.id_i, out.overlap_id_j = c.id_j;
        }
      }
      continue;
    }
    const auto wall = static_cast<std::size_t>(-(c.id_j + 1));
    if (wall >= first_outer) { // the ring resting on its stop: load sigma_0 does not carry
      out.outer_wall_force += std::abs(c.fn);
      continue;
    }
    if (wall < first_inner) {
      continue;
    }
    auto& f = held[c.id_i];
    f.first += c.fn * c.nx - c.ft * c.ny;
    f.second += c.fn * c.ny + c.ft * c.nx;
  }
  for (const auto& [id, f] : held) {
    out.support.ids.push_back(id);
    out.support.fx.push_back(f.first);
    out.support.fy.push_back(f.second);
  }
  out.support.release_time = spec.hole_release;
  out.history = s.contact_history();

  out.groups = s.groups();
  for (BoundaryGroup& g : out.groups) {
    g.ramp_time = 0.0; // loaded already
    g.travel = spec.travel;
    g.travelled = 0.0;
    g.index.clear();
  }
  out.particles = s.particles();
  std::fill(out.particles.vx.begin(), out.particles.vx.end(), 0.0);
  std::fill(out.particles.vy.begin(), out.particles.vy.end(), 0.0);
  std::fill(out.particles.omega.begin(), out.particles.omega.end(), 0.0);
  return out;
}

} // namespace dem
