#include "dem/packing.hpp"

#include "dem/superquadric.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <unordered_map>

namespace dem {

std::vector<Wall> annulus_walls(double cx, double cy, double r_in, double r_out, int segments) {
  std::vector<Wall> w;
  const double pi = std::numbers::pi;
  for (int k = 0; k < segments; ++k) {
    const double a0 = 2 * pi * k / segments, a1 = 2 * pi * (k + 1) / segments;
    w.push_back(Wall::segment(cx + r_out * std::cos(a0), cy + r_out * std::sin(a0),
                              cx + r_out * std::cos(a1), cy + r_out * std::sin(a1)));
    if (r_in > 0.0) {
      w.push_back(Wall::segment(cx + r_in * std::cos(a0), cy + r_in * std::sin(a0),
                                cx + r_in * std::cos(a1), cy + r_in * std::sin(a1)));
    }
  }
  return w;
}

namespace {

constexpr int kAnnulusChords = 128; // wall segments per circle of an annulus packing

// Random sequential addition with a hash grid; `scale` shrinks the discs while placing.
bool place(const PackingSpec& spec, const Domain& d, double scale, std::mt19937_64& rng,
           const std::vector<double>& radii, std::vector<double>& xs, std::vector<double>& ys) {
  const double cell = 2.0 * spec.radius_max * scale;
  std::unordered_map<std::int64_t, std::vector<std::size_t>> grid;
  auto key = [&](double x, double y) {
    return (static_cast<std::int64_t>(std::floor(x / cell)) << 32) ^
           static_cast<std::int64_t>(std::floor(y / cell) + (1LL << 30));
  };
  std::uniform_real_distribution<double> u(0.0, 1.0);
  xs.clear();
  ys.clear();
  const double pi = std::numbers::pi;
  for (std::size_t k = 0; k < radii.size(); ++k) {
    const double r = radii[k] * scale;
    bool ok = false;
    for (int attempt = 0; attempt < 2000 && !ok; ++attempt) {
      double x, y;
      if (spec.region == PackingSpec::Region::Box) {
        x = d.xmin + r + (d.lx() - 2 * r) * u(rng);
        y = d.ymin + r + (d.ly() - 2 * r) * u(rng);
        if (d.periodic_x) {
          x = d.xmin + d.lx() * u(rng);
        }
      } else {
        // Inside the outer ring's chords, which cut the circle by their sagitta.
        const double lo = spec.inner_radius + r,
                     hi = spec.outer_radius * std::cos(pi / kAnnulusChords) - r;
        const double rho = std::sqrt(lo * lo + (hi * hi - lo * lo) * u(rng));
        const double phi = 2 * pi * u(rng);
        x = spec.center_x + rho * std::cos(phi);
        y = spec.center_y + rho * std::sin(phi);
      }
      ok = true;
      const auto cx = static_cast<std::int64_t>(std::floor(x / cell));
      const auto cy = static_cast<std::int64_t>(std::floor(y / cell));
      for (std::int64_t gx = cx - 1; gx <= cx + 1 && ok; ++gx) {
        for (std::int64_t gy = cy - 1; gy <= cy + 1 && ok; ++gy) {
          auto it = grid.find((gx << 32) ^ (gy + (1LL << 30)));
          if (it == grid.end()) {
            continue;
          }
          for (std::size_t j : it->second) {
            const double rr = r + radii[j] * scale;
            double dx = x - xs[j];
            if (d.periodic_x) {
              dx -= d.lx() * std::round(dx / d.lx());
            }
            if (dx * dx + (y - ys[j]) * (y - ys[j]) < rr * rr) {
              ok = false;
              break;
            }
          }
        }
      }
      // Periodic seam: check the discs near the other side too.
      if (ok && d.periodic_x && (x - d.xmin < cell || d.xmax - x < cell)) {
        for (std::size_t j = 0; j < xs.size() && ok; ++j) {
          double dx = x - xs[j];
          dx -= d.lx() * std::round(dx / d.lx());
          const double rr = r + radii[j] * scale;
          if (dx * dx + (y - ys[j]) * (y - ys[j]) < rr * rr) {
            ok = false;
          }
        }
      }
      if (ok) {
        xs.push_back(x);
        ys.push_back(y);
        grid[key(x, y)].push_back(k);
      }
    }
    if (!ok) {
      return false;
    }
  }
  return true;
}

// A superquadric grain from the spec's ranges, scaled to bounding radius r.
Polygon polygon_grain(const PackingSpec& spec, double r, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Superquadric q;
  q.a = 1.0;
  q.b = spec.aspect_min + (spec.aspect_max - spec.aspect_min) * u(rng);
  q.m = spec.exponent_min + (spec.exponent_max - spec.exponent_min) * u(rng);
  q.n = spec.vertices_min +
        static_cast<int>(std::floor((spec.vertices_max - spec.vertices_min + 1) * u(rng)));
  q.n = std::min(q.n, spec.vertices_max);
  try {
    q.validate();
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("packing: ") + e.what());
  }
  const Polygon unit = q.polygon();
  // r is the bounding radius, or the area-equivalent one (area pi r^2, a disc's mass).
  const double f = spec.polygon_radius == PackingSpec::PolygonRadius::Equivalent
                       ? r * std::sqrt(std::numbers::pi / unit.area)
                       : r / unit.bounding_radius;
  std::vector<double> x(unit.vx), y(unit.vy);
  for (std::size_t k = 0; k < x.size(); ++k) {
    x[k] *= f;
    y[k] *= f;
  }
  return Polygon::from_vertices(std::move(x), std::move(y));
}

// The shape scaled by f about its centroid.
Polygon scaled(const Polygon& a, double f) {
  Polygon b = a;
  for (std::size_t k = 0; k < b.vx.size(); ++k) {
    b.vx[k] *= f;
    b.vy[k] *= f;
  }
  b.area *= f * f;
  b.second_moment *= f * f * f * f;
  b.bounding_radius *= f;
  return b;
}

} // namespace

PackingResult make_packing(const PackingSpec& spec, const ContactLaw& law, Settings settings,
                           const Domain& domain, std::vector<Wall> walls, double density) {
  if (!(spec.radius_min > 0.0) || spec.radius_max < spec.radius_min) {
    throw InputError("packing: radius_min = " + std::to_string(spec.radius_min) +
                     " m, radius_max = " + std::to_string(spec.radius_max) +
                     " m: need 0 < radius_min <= radius_max");
  }
  std::mt19937_64 rng(spec.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> radii(static_cast<std::size_t>(spec.n));
  for (auto& r : radii) {
    r = spec.radius_min + (spec.radius_max - spec.radius_min) * u(rng);
  }
  // The shapes first: a polygon's bounding radius (what placing and the broad phase see) is
  // its drawn radius, or larger when the drawn radius is its area-equivalent one.
  struct Grain {
    bool polygon = false;
    Polygon shape;
    double angle = 0.0;
  };
  std::vector<Grain> grains(radii.size());
  std::vector<double> bound = radii;
  if (spec.polygon_fraction > 0.0) {
    for (std::size_t k = 0; k < radii.size(); ++k) {
      Grain& g = grains[k];
      g.polygon = u(rng) < spec.polygon_fraction;
      if (!g.polygon) {
        continue;
      }
      g.shape = polygon_grain(spec, radii[k], rng);
      g.angle = 2.0 * std::numbers::pi * u(rng);
      bound[k] = g.shape.bounding_radius;
    }
  }
  // Compression starts dilute (sizes at 0.6, less when that does not fit) and grows them;
  // gravity places full-size grains.
  const bool grow = spec.method == PackingSpec::Method::Compression;
  double scale0 = grow ? 0.6 : 1.0;
  std::vector<double> xs, ys;
  bool placed = place(spec, domain, scale0, rng, bound, xs, ys);
  while (!placed && grow && scale0 > 0.3) {
    scale0 *= 0.85;
    placed = place(spec, domain, scale0, rng, bound, xs, ys);
  }
  if (!placed) {
    // What the grains would cover at full size: a random packing of discs jams at a solid
    // fraction of about 0.82, so a region they overfill is named with the n that fits.
    double solid = 0.0;
    for (const double r : bound) {
      solid += std::numbers::pi * r * r;
    }
    const double region = spec.region == PackingSpec::Region::Annulus
                              ? std::numbers::pi * (spec.outer_radius * spec.outer_radius -
                                                    spec.inner_radius * spec.inner_radius)
                              : domain.lx() * domain.ly();
    const double fraction = solid / region;
    char buf[160];
    std::snprintf(buf, sizeof buf, " (at full size they would cover %.3g of the region's %.3g m^2)",
                  fraction, region);
    std::string msg = "packing: cannot place " + std::to_string(spec.n) +
                      " grains without overlap in the region" + buf + "; ";
    if (grow && fraction > 0.8) {
      msg += "compression reaches a solid fraction of about 0.8: lower dem.packing.n to about " +
             std::to_string(std::llround(0.8 / fraction * static_cast<double>(spec.n))) +
             " or enlarge the region";
    } else if (grow) {
      msg += "enlarge the region or lower dem.packing.n";
    } else {
      msg += "enlarge it (e.g. dem.domain.ymax for a gravity packing), lower dem.packing.n or "
             "use method = \"compression\"";
    }
    throw InputError(msg);
  }
  if (spec.region == PackingSpec::Region::Annulus) {
    auto ring = annulus_walls(spec.center_x, spec.center_y, spec.inner_radius, spec.outer_radius,
                              kAnnulusChords);
    walls.insert(walls.end(), ring.begin(), ring.end());
  }
  Particles p;
  for (std::size_t k = 0; k < radii.size(); ++k) {
    if (grains[k].polygon) {
      // Mass and inertia of the final shape; the shape itself starts at the placing scale.
      p.polygons.push_back(std::move(grains[k].shape));
      p.add_polygon(static_cast<std::int64_t>(k), p.polygons.size() - 1, xs[k], ys[k],
                    grains[k].angle, density, settings.thickness);
    } else {
      // Mass of the final size from the start, so growing the radius does not change inertia.
      p.add_disc(static_cast<std::int64_t>(k), xs[k], ys[k], radii[k], density, settings.thickness);
    }
    p.radius.back() = bound[k] * scale0;
  }
  // Polygons grow like the discs: their shapes scaled about the centroid.
  const std::vector<Polygon> full_shapes = p.polygons;
  auto scale_shapes = [&](Particles& q, double scale) {
    for (std::size_t k = 0; k < q.polygons.size(); ++k) {
      q.polygons[k] = scaled(full_shapes[k], scale);
    }
  };
  scale_shapes(p, scale0);
  settings.local_damping = std::max(settings.local_damping, 0.3);
  settings.energy_check_every = 0; // growing radii feed energy in on purpose
  settings.dt = 0.0;
  if (spec.method == PackingSpec::Method::Compression) {
    settings.gravity_x = settings.gravity_y = 0.0;
  }
  System s(std::move(p), walls, domain, law, settings);
  s.setup();
  std::int64_t steps = 0;
  if (spec.method == PackingSpec::Method::Compression) {
    // Grow in small increments (a fraction of the skin) so the list stays valid, letting the
    // contacts relax between increments.
    const std::int64_t grow_steps = std::max<std::int64_t>(spec.settle_steps / 2, 100);
    for (std::int64_t k = 1; k <= grow_steps; ++k) {
      const double scale = scale0 + (1.0 - scale0) * static_cast<double>(k) / grow_steps;
      Particles& q = s.particles();
      const auto idx = q.id;
      for (std::size_t i = 0; i < q.size(); ++i) {
        q.radius[i] = bound[static_cast<std::size_t>(idx[i])] * scale;
      }
      scale_shapes(q, scale);
      if (k % 10 == 0 || k == grow_steps) {
        s.refresh();
      }
      s.step();
      ++steps;
    }
  }
  double m_mean = 0.0, r_mean = 0.0;
  for (std::size_t i = 0; i < s.particles().size(); ++i) {
    m_mean += s.particles().mass[i];
    r_mean += s.particles().radius[i];
  }
  m_mean /= static_cast<double>(s.particles().size());
  r_mean /= static_cast<double>(s.particles().size());
  // Settled: kinetic energy per particle below 1e-6 of m g r (gravity) or of the mean contact
  // energy (compression), checked every 100 steps.
  const double g = std::hypot(settings.gravity_x, settings.gravity_y);
  const double n = static_cast<double>(s.particles().size());
  PackingResult out;
  while (steps < spec.settle_steps) {
    s.run(100);
    steps += 100;
    const EnergyLedger l = s.ledger();
    const double ref = g > 0.0 ? m_mean * g * r_mean : std::max(l.elastic() / n, 1e-30);
    if (l.kinetic / n < 1e-6 * ref) {
      break;
    }
  }
  const EnergyLedger l = s.ledger();
  out.kinetic_per_particle = l.kinetic / n;
  out.steps = steps;
  // Leave it at rest: the packing is an initial state.
  Particles q = s.particles();
  std::fill(q.vx.begin(), q.vx.end(), 0.0);
  std::fill(q.vy.begin(), q.vy.end(), 0.0);
  std::fill(q.omega.begin(), q.omega.end(), 0.0);
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (std::size_t i = 0; i < q.size(); ++i) {
    xmin = std::min(xmin, q.x[i] - q.radius[i]);
    xmax = std::max(xmax, q.x[i] + q.radius[i]);
    ymin = std::min(ymin, q.y[i] - q.radius[i]);
    ymax = std::max(ymax, q.y[i] + q.radius[i]);
  }
  const double area = spec.region == PackingSpec::Region::Annulus
                          ? std::numbers::pi * (spec.outer_radius * spec.outer_radius -
                                                spec.inner_radius * spec.inner_radius)
                      : domain.periodic_x ? domain.lx() * (ymax - ymin)
                                          : (xmax - xmin) * (ymax - ymin);
  out.solid_fraction = s.solid_area() / area;
  out.particles = std::move(q);
  out.walls = std::move(walls);
  return out;
}

} // namespace dem
