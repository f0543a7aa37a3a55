#include "dem/dem_case.hpp"
#include "message_number.hpp"

#include "coupler/case_file.hpp"
#include "dem/snapshot_file.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

namespace dem {

namespace {

/// "FILE:LINE: key 'K': what", the case readers' form (no LINE for a key left at its default).
[[noreturn]] void fail(const coupler::Case& c, const std::string& key, const std::string& what) {
  const int line = c.line(key);
  throw InputError(c.path().string() + (line > 0 ? ":" + std::to_string(line) : std::string()) +
                   ": key '" + key + "': " + what);
}

std::string num(double v) {
  return message_number(v, 8);
}

std::array<double, 2> pair_of(const coupler::Case& c, const std::string& key) {
  const auto v = c.get_f64_array(key);
  if (v.size() != 2) {
    fail(c, key, "expected 2 numbers, got " + std::to_string(v.size()));
  }
  return {v[0], v[1]};
}

std::array<double, 2> pair_in(const coupler::Case& c, const toml::table& t, const std::string& key,
                              const std::string& name) {
  const auto* a = t[name].as_array();
  if (!a || a->size() != 2) {
    fail(c, key + "." + name, "expected an array of 2 numbers");
  }
  return {a->get(0)->value<double>().value_or(NAN), a->get(1)->value<double>().value_or(NAN)};
}

std::vector<double> numbers_in(const coupler::Case& c, const toml::table& t, const std::string& key,
                               const std::string& name, std::size_t n) {
  const auto* a = t[name].as_array();
  if (!a || a->size() != n) {
    fail(c, key + "." + name, "expected an array of " + std::to_string(n) + " numbers");
  }
  std::vector<double> v;
  for (std::size_t k = 0; k < n; ++k) {
    v.push_back(a->get(k)->value<double>().value_or(NAN));
  }
  return v;
}

// [dem.bonds], [[dem.groups]], [dem.sink], [dem.limit] (bond_set.hpp, boundary_group.hpp,
// sink.hpp).
void read_bonds_groups_sink(const coupler::Case& c, DemCase& d) {
  if (c.has("dem.bonds")) {
    BondLaw& b = d.bonds;
    b.kn = c.get_f64("dem.bonds.kn");
    b.kt = c.has("dem.bonds.kt") ? c.get_f64("dem.bonds.kt") : b.kn;
    b.kr = c.get_f64("dem.bonds.kr");
    b.tensile_strength = c.get_f64("dem.bonds.tensile_strength");
    b.shear_strength = c.get_f64("dem.bonds.shear_strength");
    b.gap_tolerance = c.get_f64("dem.bonds.gap_tolerance");
    try {
      b.validate();
    } catch (const std::invalid_argument& e) {
      throw InputError(c.path().string() + ": " + e.what());
    }
  }
  if (const auto* groups = c.table()["dem"]["groups"].as_array()) {
    for (std::size_t k = 0; k < groups->size(); ++k) {
      const auto& t = *groups->get(k)->as_table();
      const std::string key = "dem.groups[" + std::to_string(k) + "]";
      BoundaryGroup g;
      g.name = t["name"].value<std::string>().value_or("");
      if (const auto* ids = t["ids"].as_array()) {
        for (std::size_t i = 0; i < ids->size(); ++i) {
          g.ids.push_back(ids->get(i)->value<std::int64_t>().value_or(-1));
        }
      }
      const std::string region = t["region"].value<std::string>().value_or("");
      if (g.ids.empty() == region.empty()) {
        fail(c, key, "give either ids or a region (group '" + g.name + "')");
      }
      if (region == "box") {
        const auto b = numbers_in(c, t, key, "box", 4);
        g.region.kind = Region::Kind::Box;
        g.region.xmin = b[0];
        g.region.xmax = b[1];
        g.region.ymin = b[2];
        g.region.ymax = b[3];
        g.by_region = true;
      } else if (!region.empty()) {
        g.region.kind = Region::Kind::Sector;
        if (t["center"]) {
          const auto v = numbers_in(c, t, key, "center", 2);
          g.region.cx = v[0];
          g.region.cy = v[1];
        }
        const auto r = numbers_in(c, t, key, "radii", 2);
        g.region.r_min = r[0];
        g.region.r_max = r[1];
        if (!(r[1] > r[0])) {
          fail(c, key + ".radii",
               "[" + num(r[0]) + ", " + num(r[1]) + "]: r_max must exceed r_min");
        }
        if (region == "sector" && t["angles"]) {
          const auto a = numbers_in(c, t, key, "angles", 2);
          g.region.angle_min = a[0];
          g.region.angle_max = a[1];
        }
        g.by_region = true;
      }
      if (t["force"]) {
        const auto f = numbers_in(c, t, key, "force", 2);
        g.force_x = f[0];
        g.force_y = f[1];
      }
      if (t["direction"]) {
        const auto u = numbers_in(c, t, key, "direction", 2);
        const double len = std::hypot(u[0], u[1]);
        if (!(len > 0.0)) {
          fail(c, key + ".direction", "zero vector");
        }
        g.dir_x = u[0] / len;
        g.dir_y = u[1] / len;
      }
      g.radial_force = t["radial_force"].value<double>().value_or(0.0);
      if (g.radial_force != 0.0 && region != "sector" && region != "ring") {
        fail(c, key + ".radial_force",
             "= " + num(g.radial_force) + " N needs region = \"sector\" or \"ring\"");
      }
      g.ramp_time = t["ramp"].value<double>().value_or(0.0);
      g.travel = t["travel"].value<double>().value_or(0.0);
      if (g.travel > 0.0 && g.dir_x == 0.0 && g.dir_y == 0.0 && g.radial_force == 0.0) {
        fail(c, key + ".travel",
             "= " + num(g.travel) + " m needs a direction of motion (direction or radial_force)");
      }
      d.groups.push_back(std::move(g));
    }
  }
  if (c.has("dem.confinement")) {
    if (c.get_string("dem.particles.source") != "packing") {
      fail(c, "dem.confinement",
           "needs dem.particles.source = \"packing\" (the scene is made "
           "from a packing in the annulus)");
    }
    ConfinementSpec q;
    q.stress = c.get_f64("dem.confinement.stress");
    q.segments = static_cast<int>(c.get_i64("dem.confinement.segments"));
    q.layer = c.has("dem.confinement.layer") ? c.get_f64("dem.confinement.layer") : 0.0;
    q.ramp = c.get_f64("dem.confinement.ramp");
    q.settle_steps = c.get_i64("dem.confinement.settle_steps");
    q.travel = c.get_f64("dem.confinement.travel");
    q.hole_release = c.get_f64("dem.confinement.hole_release");
    d.confinement = q;
  }
  if (c.has("dem.lab")) {
    if (c.get_string("dem.particles.source") != "packing" ||
        c.get_string("dem.packing.region") != "box") {
      fail(c, "dem.lab",
           "needs dem.particles.source = \"packing\" and dem.packing.region = "
           "\"box\" (the sample)");
    }
    if (!c.has("dem.bonds")) {
      fail(c, "dem.lab", "needs [dem.bonds] (the bonds whose strength it measures)");
    }
    LabTestSpec q;
    q.stress = c.get_f64("dem.lab.stress");
    q.layer = c.has("dem.lab.layer") ? c.get_f64("dem.lab.layer") : 0.0;
    q.ramp = c.get_f64("dem.lab.ramp");
    q.settle_steps = c.get_i64("dem.lab.settle_steps");
    q.unload_time = c.get_f64("dem.lab.unload_time");
    q.rate = c.get_f64("dem.lab.rate");
    q.max_stress = c.has("dem.lab.max_stress") ? c.get_f64("dem.lab.max_stress") : 0.0;
    d.lab = q;
  }
  if (c.has("dem.sink")) {
    const auto ctr = pair_of(c, "dem.sink.center");
    d.sink.enabled = true;
    d.sink.x = ctr[0];
    d.sink.y = ctr[1];
    d.sink.radius = c.get_f64("dem.sink.radius");
  }
  if (c.has("dem.limit")) {
    if (c.get_string("dem.limit.kind") == "box") {
      if (!c.has("dem.limit.box")) {
        fail(c, "dem.limit.box", "required with limit.kind = \"box\"");
      }
      const auto b = c.get_f64_array("dem.limit.box");
      d.limit.kind = DomainLimit::Kind::Box;
      d.limit.xmin = b[0];
      d.limit.xmax = b[1];
      d.limit.ymin = b[2];
      d.limit.ymax = b[3];
    } else {
      if (!c.has("dem.limit.radius")) {
        fail(c, "dem.limit.radius", "required with limit.kind = \"circle\"");
      }
      const auto ctr = pair_of(c, "dem.limit.center");
      d.limit.kind = DomainLimit::Kind::Circle;
      d.limit.cx = ctr[0];
      d.limit.cy = ctr[1];
      d.limit.radius = c.get_f64("dem.limit.radius");
    }
  }
}

} // namespace

DemCase read_dem_case(const coupler::Case& c) {
  DemCase d;
  d.density = c.get_f64("dem.density");
  d.settings.thickness = c.get_f64("dem.thickness");
  const auto g = pair_of(c, "dem.gravity");
  d.settings.gravity_x = g[0];
  d.settings.gravity_y = g[1];
  d.settings.threads = static_cast<int>(c.get_i64("dem.threads"));
  const std::string pass = c.get_string("dem.pair_pass"); // the schema checked the choice
  d.settings.pair_pass = pass == "branching"    ? Settings::PairPass::Branching
                         : pass == "vectorised" ? Settings::PairPass::Vectorised
                                                : Settings::PairPass::Auto;

  d.domain.xmin = c.get_f64("dem.domain.xmin");
  d.domain.xmax = c.get_f64("dem.domain.xmax");
  d.domain.ymin = c.get_f64("dem.domain.ymin");
  d.domain.ymax = c.get_f64("dem.domain.ymax");
  d.domain.periodic_x = c.get_bool("dem.domain.periodic_x");
  d.domain.periodic_y = c.get_bool("dem.domain.periodic_y");
  if (!(d.domain.xmax > d.domain.xmin)) {
    fail(c, "dem.domain.xmax",
         "= " + num(d.domain.xmax) + " m must exceed dem.domain.xmin = " + num(d.domain.xmin));
  }
  if (!(d.domain.ymax > d.domain.ymin)) {
    fail(c, "dem.domain.ymax",
         "= " + num(d.domain.ymax) + " m must exceed dem.domain.ymin = " + num(d.domain.ymin));
  }

  ContactLaw& law = d.law;
  law.normal = normal_model_from_string(c.get_string("dem.contact.normal"));
  law.kn = c.get_f64("dem.contact.kn");
  law.youngs_modulus = c.get_f64("dem.contact.youngs_modulus");
  law.poisson_ratio = c.get_f64("dem.contact.poisson_ratio");
  law.damping = damping_model_from_string(c.get_string("dem.contact.damping"));
  law.restitution = c.get_f64("dem.contact.restitution");
  law.gamma_n = c.get_f64("dem.contact.gamma_n");
  law.tangential = tangential_model_from_string(c.get_string("dem.contact.tangential"));
  law.kt = c.has("dem.contact.kt") ? c.get_f64("dem.contact.kt") : 2.0 / 7.0 * law.kn;
  law.gamma_t = c.get_f64("dem.contact.gamma_t");
  law.mu = c.get_f64("dem.contact.mu");
  law.rolling = rolling_model_from_string(c.get_string("dem.contact.rolling"));
  law.mu_roll = c.get_f64("dem.contact.mu_roll");

  Settings& s = d.settings;
  if (c.has("dem.time.dt")) {
    s.dt = c.get_f64("dem.time.dt");
  }
  s.safety = c.get_f64("dem.time.safety");
  s.allow_supercritical = c.get_bool("dem.time.allow_supercritical");
  if (c.has("dem.time.skin")) {
    s.skin = c.get_f64("dem.time.skin");
  }
  s.local_damping = c.get_f64("dem.time.local_damping");
  s.energy_check_every = static_cast<int>(c.get_i64("dem.time.energy_check_every"));
  s.reference_velocity = c.get_f64("dem.time.reference_velocity");
  s.overlap_tolerance = c.get_f64("dem.time.overlap_tolerance");
  s.overlap_limit = c.get_f64("dem.time.overlap_limit");
  d.steps = c.get_i64("dem.time.steps");

  d.output_every = c.get_i64("dem.output.every");
  d.output_contacts = c.get_bool("dem.output.contacts");
  d.progress = c.get_bool("dem.output.progress");

  // Walls.
  if (const auto* walls = c.table()["dem"]["walls"].as_array()) {
    for (std::size_t k = 0; k < walls->size(); ++k) {
      const auto* t = walls->get(k)->as_table();
      const std::string key = "dem.walls[" + std::to_string(k) + "]";
      const std::string kind = (*t)["kind"].value<std::string>().value_or("");
      if (kind == "line") {
        const auto p = pair_in(c, *t, key, "point"), n = pair_in(c, *t, key, "normal");
        if (std::hypot(n[0], n[1]) == 0.0) {
          fail(c, key + ".normal", "zero vector");
        }
        d.walls.push_back(Wall::line(p[0], p[1], n[0], n[1]));
      } else {
        const auto a = pair_in(c, *t, key, "p0"), b = pair_in(c, *t, key, "p1");
        if (a == b) {
          fail(c, key + ".p1", "equals p0: a segment needs two distinct ends");
        }
        d.walls.push_back(Wall::segment(a[0], a[1], b[0], b[1]));
      }
    }
  }

  read_bonds_groups_sink(c, d);
  // What runs but makes no sense: a sink that never touches the domain, two groups of a name.
  if (d.sink.enabled) {
    const Domain& m = d.domain;
    const double nx = std::clamp(d.sink.x, m.xmin, m.xmax),
                 ny = std::clamp(d.sink.y, m.ymin, m.ymax);
    if (std::hypot(d.sink.x - nx, d.sink.y - ny) >= d.sink.radius) {
      fail(c, "dem.sink.center",
           "= [" + num(d.sink.x) + ", " + num(d.sink.y) + "] m with radius " + num(d.sink.radius) +
               " m lies outside the domain [" + num(m.xmin) + ", " + num(m.xmax) + "] x [" +
               num(m.ymin) + ", " + num(m.ymax) + "] m: it would take nothing");
    }
  }
  for (std::size_t a = 0; a < d.groups.size(); ++a) {
    for (std::size_t b = a + 1; b < d.groups.size(); ++b) {
      if (d.groups[a].name == d.groups[b].name) {
        fail(c, "dem.groups",
             "two groups are named '" + d.groups[a].name + "' (entries " + std::to_string(a + 1) +
                 " and " + std::to_string(b + 1) + "): outputs and messages name groups by name");
      }
    }
  }

  // Initial state.
  const std::string source = c.get_string("dem.particles.source");
  if (source == "lattice_hex") {
    const double a = c.get_f64("dem.particles.spacing"), r = c.get_f64("dem.particles.radius");
    const auto o = pair_of(c, "dem.particles.origin");
    const std::int64_t nx = c.get_i64("dem.particles.nx");
    const double top = c.get_f64("dem.particles.ny_max");
    if (!(r > 0.0)) {
      fail(c, "dem.particles.radius", "a radius must be positive, got " + num(r) + " m");
    }
    if (!(a > 0.0)) {
      fail(c, "dem.particles.spacing", "the spacing must be positive, got " + num(a) + " m");
    }
    // Counted before a disc is made: a lattice of 2e9 discs allocated silently for minutes.
    const double rows = std::max(0.0, std::ceil((top - o[1]) / (a * std::sqrt(3.0) / 2.0)));
    const double count = rows * static_cast<double>(std::max<std::int64_t>(nx, 0));
    const auto most = c.get_i64("dem.max_particles");
    if (count > static_cast<double>(most)) {
      fail(c, "dem.particles.ny_max",
           "= " + num(top) + " m with nx = " + std::to_string(nx) + " and spacing " + num(a) +
               " m makes " + num(count) + " discs, more than dem.max_particles = " +
               std::to_string(most) + "; nothing was allocated");
    }
    std::int64_t id = 0;
    // Rows 0.866 a apart (as LAMMPS' 2-D hex lattice), odd rows shifted by a/2.
    for (std::int64_t row = 0;; ++row) {
      const double y = o[1] + row * a * std::sqrt(3.0) / 2.0;
      if (y >= top) {
        break;
      }
      const double shift = (row % 2) * 0.5 * a;
      for (std::int64_t i = 0; i < nx; ++i) {
        double x = o[0] + shift + i * a;
        if (d.domain.periodic_x && x >= d.domain.xmax) { // the shifted row wraps around
          x -= d.domain.lx();
        }
        d.particles.add_disc(id++, x, y, r, d.density, s.thickness);
      }
    }
  } else if (source == "list") {
    for (const char* k : {"dem.particles.x", "dem.particles.y", "dem.particles.r"}) {
      if (!c.has(k)) {
        fail(c, k, "required with particles.source = \"list\"");
      }
    }
    const auto x = c.get_f64_array("dem.particles.x"), y = c.get_f64_array("dem.particles.y"),
               r = c.get_f64_array("dem.particles.r");
    std::vector<double> vx(x.size(), 0.0), vy(x.size(), 0.0);
    if (c.has("dem.particles.vx")) {
      vx = c.get_f64_array("dem.particles.vx");
    }
    if (c.has("dem.particles.vy")) {
      vy = c.get_f64_array("dem.particles.vy");
    }
    if (y.size() != x.size() || r.size() != x.size() || vx.size() != x.size() ||
        vy.size() != x.size()) {
      fail(c, "dem.particles.y",
           "x, y, r (and vx, vy) must have the same length (" + std::to_string(x.size()) + ")");
    }
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!(r[i] > 0.0)) {
        fail(c, "dem.particles.r",
             "entry " + std::to_string(i) + " = " + num(r[i]) + " m: a radius must be positive");
      }
      d.particles.add_disc(static_cast<std::int64_t>(i), x[i], y[i], r[i], d.density, s.thickness,
                           vx[i], vy[i]);
    }
  } else if (source == "file") {
    if (!c.has("dem.particles.file")) {
      fail(c, "dem.particles.file", "required with particles.source = \"file\"");
    }
    const auto path = c.resolve(c.get_string("dem.particles.file"));
    try {
      d.particles = read_last_snapshot(path, d.density, s.thickness);
    } catch (const std::exception& e) {
      fail(c, "dem.particles.file", e.what());
    }
  } else { // packing
    PackingSpec p;
    p.n = c.get_i64("dem.packing.n");
    if (p.n > c.get_i64("dem.max_particles")) {
      fail(c, "dem.packing.n",
           "= " + std::to_string(p.n) + " is more than dem.max_particles = " +
               std::to_string(c.get_i64("dem.max_particles")) + "; nothing was allocated");
    }
    p.radius_min = c.get_f64("dem.packing.radius_min");
    p.radius_max = c.get_f64("dem.packing.radius_max");
    if (p.radius_max < p.radius_min) {
      fail(c, "dem.packing.radius_max",
           "= " + num(p.radius_max) + " m is below radius_min = " + num(p.radius_min));
    }
    p.region = c.get_string("dem.packing.region") == "annulus" ? PackingSpec::Region::Annulus
                                                               : PackingSpec::Region::Box;
    const auto ctr = pair_of(c, "dem.packing.center");
    p.center_x = ctr[0];
    p.center_y = ctr[1];
    p.inner_radius = c.get_f64("dem.packing.inner_radius");
    p.outer_radius = c.get_f64("dem.packing.outer_radius");
    if (p.region == PackingSpec::Region::Annulus && !(p.outer_radius > p.inner_radius)) {
      fail(c, "dem.packing.outer_radius",
           "= " + num(p.outer_radius) + " m must exceed inner_radius = " + num(p.inner_radius));
    }
    p.method = c.get_string("dem.packing.method") == "compression"
                   ? PackingSpec::Method::Compression
                   : PackingSpec::Method::Gravity;
    p.seed = static_cast<std::uint64_t>(c.get_i64("dem.packing.seed"));
    p.settle_steps = c.get_i64("dem.packing.settle_steps");
    p.polygon_fraction = c.get_f64("dem.packing.polygon_fraction");
    const auto asp = pair_of(c, "dem.packing.polygon_aspect");
    const auto ex = pair_of(c, "dem.packing.polygon_exponent");
    p.aspect_min = asp[0];
    p.aspect_max = asp[1];
    p.exponent_min = ex[0];
    p.exponent_max = ex[1];
    p.vertices_min = static_cast<int>(c.get_i64("dem.packing.polygon_vertices_min"));
    p.vertices_max = static_cast<int>(c.get_i64("dem.packing.polygon_vertices_max"));
    p.polygon_radius = c.get_string("dem.packing.polygon_radius") == "equivalent"
                           ? PackingSpec::PolygonRadius::Equivalent
                           : PackingSpec::PolygonRadius::Bounding;
    if (!(asp[0] > 0.0 && asp[1] >= asp[0])) {
      fail(c, "dem.packing.polygon_aspect",
           "= [" + num(asp[0]) + ", " + num(asp[1]) + "]: need 0 < min <= max");
    }
    if (!(ex[0] >= 1.0 && ex[1] >= ex[0])) {
      fail(c, "dem.packing.polygon_exponent",
           "= [" + num(ex[0]) + ", " + num(ex[1]) +
               "]: need 1 <= min <= max (m < 1 is non-convex)");
    }
    if (p.vertices_max < p.vertices_min) {
      fail(c, "dem.packing.polygon_vertices_max",
           "= " + std::to_string(p.vertices_max) +
               " is below polygon_vertices_min = " + std::to_string(p.vertices_min));
    }
    d.packing = p;
    d.packing_output = c.get_string("dem.packing.output");
  }
  return d;
}

std::string scene_text(const coupler::Case& c) {
  toml::table dem;
  if (const toml::table* t = c.table()["dem"].as_table()) {
    dem = *t;
  }
  dem.erase("bonds");
  std::ostringstream os;
  os << toml::toml_formatter(dem); // a table's keys are ordered: the same text for any order
  return os.str();
}

} // namespace dem
