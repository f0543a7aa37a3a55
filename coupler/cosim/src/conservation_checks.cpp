#include "coupler/cosim/conservation_checks.hpp"

#include "coupler/case_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace coupler::cosim {

std::string to_string(CheckAction a) {
  switch (a) {
  case CheckAction::Warn:
    return "warn";
  case CheckAction::Fail:
    return "fail";
  case CheckAction::Off:
    return "off";
  }
  return "?";
}

std::string to_string(CheckStatus s) {
  switch (s) {
  case CheckStatus::Ok:
    return "ok";
  case CheckStatus::Warn:
    return "WARN";
  case CheckStatus::Fail:
    return "FAIL";
  case CheckStatus::NotAvailable:
    return "n/a";
  case CheckStatus::Off:
    return "off";
  }
  return "?";
}

int status_code(CheckStatus s) {
  switch (s) {
  case CheckStatus::Ok:
    return 0;
  case CheckStatus::Warn:
    return 1;
  case CheckStatus::Fail:
    return 2;
  case CheckStatus::NotAvailable:
    return -1;
  case CheckStatus::Off:
    return -2;
  }
  return -1;
}

double solid_area(const std::vector<double>& areas, const std::vector<double>& porosity) {
  double s = 0.0;
  for (std::size_t e = 0; e < areas.size() && e < porosity.size(); ++e) {
    s += (1.0 - porosity[e]) * areas[e];
  }
  return s;
}

std::vector<std::array<double, 2>> pressure_gradients(const CouplingMesh& mesh,
                                                      const std::vector<double>& pressure) {
  std::vector<std::array<double, 2>> g(mesh.n_triangles());
  for (std::size_t e = 0; e < mesh.n_triangles(); ++e) {
    const auto* t = &mesh.triangles[3 * e];
    const double x0 = mesh.xy[2 * t[0]], y0 = mesh.xy[2 * t[0] + 1];
    const double x1 = mesh.xy[2 * t[1]], y1 = mesh.xy[2 * t[1] + 1];
    const double x2 = mesh.xy[2 * t[2]], y2 = mesh.xy[2 * t[2] + 1];
    const double p0 = pressure[t[0]], p1 = pressure[t[1]], p2 = pressure[t[2]];
    // Solve [x1-x0 y1-y0; x2-x0 y2-y0] g = [p1-p0; p2-p0] (Cramer: 2x2, well conditioned for
    // the non-degenerate triangles MESH validation guarantees).
    const double a = x1 - x0, b = y1 - y0, c = x2 - x0, d = y2 - y0;
    const double det = a * d - b * c;
    const double r1 = p1 - p0, r2 = p2 - p0;
    g[e] = {(r1 * d - b * r2) / det, (a * r2 - c * r1) / det};
  }
  return g;
}

std::array<double, 2> fluid_force_on_solid(const CouplingMesh& mesh,
                                           const std::vector<double>& areas,
                                           const std::vector<double>& porosity,
                                           const std::vector<double>& pressure, double thickness) {
  const auto g = pressure_gradients(mesh, pressure);
  std::array<double, 2> f{0.0, 0.0};
  for (std::size_t e = 0; e < g.size(); ++e) {
    const double s = (1.0 - porosity[e]) * areas[e];
    f[0] -= thickness * s * g[e][0];
    f[1] -= thickness * s * g[e][1];
  }
  return f;
}

namespace {

const std::vector<std::string> kChecks = {"solid_volume",    "clamped_solid",  "fluid_mass",
                                          "action_reaction", "boundary_force", "inventory",
                                          "shadow_pressure"};

double relative(double value, double reference) {
  const double d = std::abs(value - reference);
  if (reference != 0.0) {
    return d / std::abs(reference);
  }
  return d == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
}

std::optional<double> figure(const std::map<std::string, double>& m, const std::string& key) {
  const auto it = m.find(key);
  if (it == m.end()) {
    return std::nullopt;
  }
  return it->second;
}

CheckResult not_available(const std::string& name, std::string why) {
  CheckResult r;
  r.name = name;
  r.status = CheckStatus::NotAvailable;
  r.value = r.reference = r.rel_error = std::numeric_limits<double>::quiet_NaN();
  r.note = std::move(why);
  return r;
}

CheckResult measured(const std::string& name, double value, double reference, double rel) {
  CheckResult r;
  r.name = name;
  r.value = value;
  r.reference = reference;
  r.rel_error = rel;
  r.status = CheckStatus::Ok; // judged later against the tolerance
  return r;
}

CheckResult check_solid_volume(const WindowState& w) {
  const std::string name = "solid_volume";
  const auto dem = w.porosity ? figure(w.porosity->totals, "solid_area") : std::nullopt;
  if (!dem) {
    return not_available(name, "no totals.solid_area from the DEM");
  }
  const double s = solid_area(*w.areas, w.porosity->porosity);
  return measured(name, s, *dem, relative(s, *dem));
}

// The solid the porosity floor took away (overfilled triangles keep (1 - floor) A_e) against
// the DEM's solid in the mesh: not an identity, a stated bound on what the map may lose.
CheckResult check_clamped_solid(const WindowState& w) {
  const std::string name = "clamped_solid";
  const auto clamped = w.porosity ? figure(w.porosity->totals, "clamped_area") : std::nullopt;
  const auto solid =
      w.porosity ? figure(w.porosity->totals, "particle_area_in_mesh") : std::nullopt;
  if (!clamped || !solid) {
    return not_available(name, "no totals.clamped_area / particle_area_in_mesh from the DEM");
  }
  double rel = 0.0;
  if (*solid > 0.0) {
    rel = *clamped / *solid;
  } else if (*clamped > 0.0) {
    rel = std::numeric_limits<double>::infinity();
  }
  return measured(name, *clamped, 0.0, rel);
}

CheckResult check_fluid_mass(const WindowState& w) {
  const std::string name = "fluid_mass";
  if (!w.pressure) {
    return not_available(name, "no PRESSURE for this window");
  }
  double net = 0.0, inflow = 0.0, outflow = 0.0;
  for (double q : w.pressure->flux) {
    net += q;
    (q < 0.0 ? inflow : outflow) += std::abs(q);
  }
  // A transient model stores part of the inflow; steady Darcy stores nothing.
  net += figure(w.pressure->stats, "storage_change").value_or(0.0);
  // The inflow is the scale; a model with only outflow (a pure source) is scaled by that.
  const double scale = inflow > 0.0 ? inflow : outflow;
  double rel = 0.0;
  if (scale > 0.0) {
    rel = std::abs(net) / scale;
  } else if (net != 0.0) {
    rel = std::numeric_limits<double>::infinity();
  }
  return measured(name, net, 0.0, rel);
}

// The total fluid force the DEM applied during window k-1 (its POROSITY(k) figures) and the
// thickness, or why a force check cannot be made.
struct AppliedForce {
  double fx = 0.0, fy = 0.0; ///< N
  double thickness = 0.0;    ///< m
  std::string missing;       ///< non-empty: why not
};

AppliedForce applied_force(const WindowState& w, std::optional<double> case_thickness) {
  AppliedForce a;
  const auto fx = w.porosity ? figure(w.porosity->totals, "fluid_force_x") : std::nullopt;
  const auto fy = w.porosity ? figure(w.porosity->totals, "fluid_force_y") : std::nullopt;
  if (!fx || !fy) {
    a.missing = "no totals.fluid_force_x/y from the DEM";
    return a;
  }
  if (!w.previous_porosity || !w.previous_pressure) {
    a.missing = "no previous window (the force is the one applied in window k-1)";
    return a;
  }
  auto t = figure(w.porosity->totals, "thickness");
  if (!t) {
    t = case_thickness;
  }
  if (!t) {
    a.missing = "no thickness (totals.thickness, flow.thickness or dem.thickness)";
    return a;
  }
  a.fx = *fx;
  a.fy = *fy;
  a.thickness = *t;
  return a;
}

// The applied force against a reference, scaled by a gross force (the sum of magnitudes the
// reference adds up: around a well the net force nearly cancels, and an error relative to it
// would measure round-off of that cancellation).
CheckResult force_against(const std::string& name, const AppliedForce& a,
                          const std::array<double, 2>& ref, double gross) {
  const double diff = std::hypot(a.fx - ref[0], a.fy - ref[1]);
  double rel = 0.0;
  if (gross > 0.0) {
    rel = diff / gross;
  } else if (diff != 0.0) {
    rel = std::numeric_limits<double>::infinity();
  }
  CheckResult r = measured(name, std::hypot(a.fx, a.fy), std::hypot(ref[0], ref[1]), rel);
  r.value_xy = {a.fx, a.fy};
  r.reference_xy = ref;
  return r;
}

// The share of a triangle's area A_e whose -t grad p_e the seepage force puts on its grains:
// 1 in a grain matrix (the factor 1 / (1 - phi) times the solid 1 - phi), falling with the solid
// above the DEM's porosity limit (the same formula as dem::coupling::seepage_factor), 0 empty.
double seepage_share(double phi, double limit) {
  const double solid = 1.0 - phi;
  if (!(solid > 0.0)) {
    return 0.0;
  }
  if (phi <= limit) {
    return 1.0;
  }
  return solid * (1.0 + (1.0 / (1.0 - limit) - 1.0) * solid / (1.0 - limit));
}

CheckResult check_action_reaction(const WindowState& w, std::optional<double> case_thickness) {
  const std::string name = "action_reaction";
  const AppliedForce a = applied_force(w, case_thickness);
  if (!a.missing.empty()) {
    return not_available(name, a.missing);
  }
  const double t = a.thickness;
  if (w.fluid_force == "centroid") {
    return not_available(name, "fluid_force = centroid: the force at each grain's centroid has no "
                               "exact identity with the fields (overlap and seepage have)");
  }
  // overlap: each grain feels -t |P ∩ T_e| grad p_e, so the total is -t sum_e S_e grad p_e.
  // seepage: the overlap force times f(phi_e), which is 1 / (1 - phi_e) = A_e / S_e in a matrix,
  // so the total is -t sum_e A_e grad p_e over the triangles that hold solid (drag and buoyancy
  // on the grains of each triangle); above the DEM's porosity limit f falls to 1 (a lone grain:
  // its own volume), the same formula as dem::coupling::seepage_factor.
  const bool seepage = w.fluid_force == "seepage";
  const auto& phi = w.previous_porosity->porosity;
  const auto g = pressure_gradients(*w.mesh, w.previous_pressure->pressure);
  std::array<double, 2> ref{0.0, 0.0};
  double gross = 0.0; // sum of |force per triangle|, N
  const double limit = w.seepage_porosity_limit.value_or(1.0);
  for (std::size_t e = 0; e < g.size(); ++e) {
    const double share = seepage ? seepage_share(phi[e], limit) : 1.0 - phi[e];
    const double s = t * share * (*w.areas)[e];
    ref[0] -= s * g[e][0];
    ref[1] -= s * g[e][1];
    gross += s * std::hypot(g[e][0], g[e][1]);
  }
  return force_against(name, a, ref, gross);
}

// The seepage force's total by another road. In a grain matrix (phi_e <= the DEM's limit) the
// seepage force puts -t A_e grad p_e on the grains of triangle e, so over a mesh of matrix the
// DEM's total is, by the divergence theorem for the continuous P1 pressure, -t times the
// boundary integral of p n over the mesh's boundary (the edges one triangle uses). Where a
// cavity has formed (phi_e above the limit, or 1), the grains there carry only the share
// s_e < 1 of it, and the part they do not carry, t (1 - s_e) A_e grad p_e, is added back for
// those triangles alone. Independent of the DEM's per-grain assembly and, outside the cavity,
// of the per-triangle gradients: a force applied to the wrong grains, lost pieces or a
// gradient computed wrongly show here.
CheckResult check_boundary_force(const WindowState& w, std::optional<double> case_thickness) {
  const std::string name = "boundary_force";
  if (w.fluid_force != "seepage") {
    return not_available(name, "fluid_force is not seepage (the identity is the seepage force's)");
  }
  const AppliedForce a = applied_force(w, case_thickness);
  if (!a.missing.empty()) {
    return not_available(name, a.missing);
  }
  const double t = a.thickness;
  const auto& phi = w.previous_porosity->porosity;
  const double limit = w.seepage_porosity_limit.value_or(1.0);
  const CouplingMesh& m = *w.mesh;
  const auto& p = w.previous_pressure->pressure;
  // Boundary edges: edges of the counter-clockwise triangles that no other triangle shares.
  std::vector<std::pair<std::uint64_t, std::pair<std::int32_t, std::int32_t>>> edges;
  edges.reserve(3 * m.n_triangles());
  for (std::size_t e = 0; e < m.n_triangles(); ++e) {
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = m.triangles[3 * e + static_cast<std::size_t>(k)];
      const std::int32_t b = m.triangles[3 * e + static_cast<std::size_t>((k + 1) % 3)];
      const auto lo = static_cast<std::uint64_t>(static_cast<std::uint32_t>(std::min(a, b)));
      const auto hi = static_cast<std::uint64_t>(static_cast<std::uint32_t>(std::max(a, b)));
      edges.push_back({(lo << 32) | hi, {a, b}});
    }
  }
  std::sort(edges.begin(), edges.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  std::array<double, 2> ref{0.0, 0.0};
  double gross = 0.0;
  for (std::size_t k = 0; k < edges.size();) {
    std::size_t j = k + 1;
    while (j < edges.size() && edges[j].first == edges[k].first) {
      ++j;
    }
    if (j - k == 1) { // on the boundary: outward normal x length = (dy, -dx) for a -> b
      const auto [a, b] = edges[k].second;
      const auto ua = static_cast<std::size_t>(a), ub = static_cast<std::size_t>(b);
      const double dx = m.xy[2 * ub] - m.xy[2 * ua], dy = m.xy[2 * ub + 1] - m.xy[2 * ua + 1];
      const double pm = 0.5 * (p[ua] + p[ub]);
      ref[0] -= t * pm * dy;
      ref[1] += t * pm * dx;
      gross += t * std::abs(pm) * std::hypot(dx, dy);
    }
    k = j;
  }
  // The cavity: what its grains do not carry.
  std::vector<std::size_t> cavity;
  for (std::size_t e = 0; e < phi.size(); ++e) {
    if (seepage_share(phi[e], limit) < 1.0) {
      cavity.push_back(e);
    }
  }
  if (!cavity.empty()) {
    const auto g = pressure_gradients(m, p);
    for (const std::size_t e : cavity) {
      const double s = t * (1.0 - seepage_share(phi[e], limit)) * (*w.areas)[e];
      ref[0] += s * g[e][0];
      ref[1] += s * g[e][1];
      gross += s * std::hypot(g[e][0], g[e][1]);
    }
  }
  return force_against(name, a, ref, gross); // gross: t x the integral of |p| on the boundary
}

CheckResult check_inventory(const WindowState& w) {
  const std::string name = "inventory";
  if (!w.porosity) {
    return not_available(name, "no POROSITY");
  }
  const auto& l = w.porosity->totals;
  const auto n0 = figure(l, "n_initial"), np = figure(l, "n_particles"),
             nr = figure(l, "n_removed"), nl = figure(l, "n_left");
  if (!n0 || !np || !nr || !nl) {
    return not_available(name, "needs totals.n_initial, n_particles, n_removed, n_left");
  }
  const double total = *np + *nr + *nl;
  return measured(name, total, *n0, relative(total, *n0));
}

CheckResult check_shadow_pressure(const WindowState& w) {
  const std::string name = "shadow_pressure";
  if (!w.pressure || !w.shadow) {
    return not_available(name, w.pressure ? "no shadow model" : "no PRESSURE for this window");
  }
  const auto& p = w.pressure->pressure;
  const auto& q = w.shadow->pressure;
  if (p.empty() || p.size() != q.size()) {
    return not_available(name, "primary and shadow pressure differ in length");
  }
  double dmax = 0.0, pmin = p[0], pmax = p[0];
  for (std::size_t i = 0; i < p.size(); ++i) {
    dmax = std::max(dmax, std::abs(p[i] - q[i]));
    pmin = std::min(pmin, p[i]);
    pmax = std::max(pmax, p[i]);
  }
  const double range = pmax - pmin;
  double rel = 0.0;
  if (range > 0.0) {
    rel = dmax / range;
  } else if (dmax != 0.0) {
    rel = std::numeric_limits<double>::infinity();
  }
  return measured(name, dmax, range, rel);
}

} // namespace

const std::vector<std::string>& ConservationChecks::check_names() {
  return kChecks;
}

CheckSetting ConservationChecks::default_setting(const std::string& check) {
  // Unconfigured checks only warn: a case that wants a run stopped says so. The tolerances
  // are what the exact maps reach (round-off on sums over ~1e5 triangles) with a margin.
  if (check == "solid_volume") {
    return {1e-9, CheckAction::Warn};
  }
  if (check == "clamped_solid") {
    return {1e-2, CheckAction::Warn};
  }
  if (check == "boundary_force") {
    return {1e-6, CheckAction::Warn};
  }
  if (check == "fluid_mass") {
    return {1e-8, CheckAction::Warn};
  }
  if (check == "action_reaction") {
    return {1e-6, CheckAction::Warn};
  }
  if (check == "inventory") {
    return {0.0, CheckAction::Warn};
  }
  if (check == "shadow_pressure") {
    return {1e-3, CheckAction::Warn};
  }
  throw std::invalid_argument("unknown conservation check '" + check + "'");
}

ConservationChecks::ConservationChecks(std::map<std::string, CheckSetting> settings) {
  for (const auto& name : kChecks) {
    const auto it = settings.find(name);
    settings_[name] = it != settings.end() ? it->second : default_setting(name);
  }
  for (const auto& [name, s] : settings) {
    if (std::find(kChecks.begin(), kChecks.end(), name) == kChecks.end()) {
      throw std::invalid_argument("unknown conservation check '" + name + "'");
    }
  }
}

ConservationChecks ConservationChecks::from_case(const Case& c) {
  std::map<std::string, CheckSetting> settings;
  for (const auto& name : kChecks) {
    CheckSetting s = default_setting(name);
    const std::string base = "checks." + name + ".";
    if (c.has(base + "tolerance")) {
      s.tolerance = c.get_f64(base + "tolerance");
    }
    if (c.has(base + "action")) {
      const std::string a = c.get_string(base + "action");
      if (a == "warn") {
        s.action = CheckAction::Warn;
      } else if (a == "fail") {
        s.action = CheckAction::Fail;
      } else if (a == "off") {
        s.action = CheckAction::Off;
      } else {
        throw std::invalid_argument(c.path().string() + ": key '" + base + "action': expected " +
                                    "warn, fail or off, got '" + a + "'");
      }
    }
    settings[name] = s;
  }
  ConservationChecks l(std::move(settings));
  for (const char* key : {"flow.thickness", "dem.thickness"}) {
    if (c.has(key)) {
      l.thickness_ = c.get_f64(key);
      break;
    }
  }
  return l;
}

CheckResult ConservationChecks::judge(CheckResult r) const {
  const CheckSetting& s = settings_.at(r.name);
  if (s.action == CheckAction::Off) {
    r.status = CheckStatus::Off;
    return r;
  }
  if (r.status == CheckStatus::NotAvailable) {
    return r;
  }
  if (r.rel_error <= s.tolerance) { // NaN fails this comparison, as it should
    r.status = CheckStatus::Ok;
  } else {
    r.status = s.action == CheckAction::Fail ? CheckStatus::Fail : CheckStatus::Warn;
  }
  return r;
}

std::vector<CheckResult> ConservationChecks::evaluate(const WindowState& w) const {
  if (!w.mesh || !w.areas) {
    throw std::invalid_argument("conservation checks: window state without a mesh");
  }
  std::vector<CheckResult> out;
  out.push_back(judge(check_solid_volume(w)));
  out.push_back(judge(check_clamped_solid(w)));
  out.push_back(judge(check_fluid_mass(w)));
  out.push_back(judge(check_action_reaction(w, thickness_)));
  out.push_back(judge(check_boundary_force(w, thickness_)));
  out.push_back(judge(check_inventory(w)));
  out.push_back(judge(check_shadow_pressure(w)));
  return out;
}

std::string ConservationChecks::summary(std::int64_t window, double time,
                                        const std::vector<CheckResult>& results) {
  char head[64];
  std::snprintf(head, sizeof head, "window %lld  t = %.6g s", static_cast<long long>(window), time);
  std::string line = head;
  for (const auto& r : results) {
    if (r.status == CheckStatus::Off) {
      continue;
    }
    line += "  " + r.name + " ";
    if (r.status == CheckStatus::NotAvailable) {
      line += "n/a";
      continue;
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1e ", r.rel_error);
    line += buf + to_string(r.status);
  }
  return line;
}

bool ConservationChecks::needs_pressure(const std::string& check) {
  return check == "fluid_mass" || check == "shadow_pressure";
}

const CheckResult* ConservationChecks::first_failure(const std::vector<CheckResult>& results) {
  for (const auto& r : results) {
    if (r.status == CheckStatus::Fail) {
      return &r;
    }
  }
  return nullptr;
}

} // namespace coupler::cosim
