#include "coupler/coupling_mesh.hpp"

#include "coupler/codec.hpp"
#include "number_text.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <set>

namespace coupler {

namespace {

std::string hash_hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    out += (i ? "," : "") + names[i];
  }
  return out;
}

std::vector<std::string> split_tags(const std::string& s) {
  std::vector<std::string> out;
  if (s.empty()) {
    return out;
  }
  std::size_t start = 0;
  for (std::size_t i = 0; i <= s.size(); ++i) {
    if (i == s.size() || s[i] == ',') {
      out.push_back(s.substr(start, i - start));
      start = i + 1;
    }
  }
  return out;
}

std::string origin(const Message& m) {
  return std::string(to_string(m.type)) + " from '" + m.sender + "' (window " +
         std::to_string(m.window) + ")";
}

void expect_type(const Message& m, MessageType want) {
  if (m.type != want) {
    throw ProtocolError("unexpected", std::string(to_string(m.type)) + " from '" + m.sender +
                                          "' where " + std::string(to_string(want)) +
                                          " was expected");
  }
}

void check_length(const Message& m, const char* array, std::size_t got, std::size_t want,
                  const char* what) {
  if (got != want) {
    throw ProtocolError("length_mismatch", origin(m) + ": array '" + array + "' has " +
                                               std::to_string(got) + " values, the mesh has " +
                                               std::to_string(want) + " " + what);
  }
}

void check_finite(const Message& m, const char* array, const std::vector<double>& v,
                  const char* entity) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      throw ProtocolError("non_finite", origin(m) + ": " + array + " of " + entity + " " +
                                            std::to_string(i) + " is " + format_f64(v[i]));
    }
  }
}

std::map<std::string, double> prefixed_figures(const Message& m, const std::string& prefix) {
  std::map<std::string, double> out;
  for (const auto& [key, text] : m.fields) {
    if (key.compare(0, prefix.size(), prefix) != 0) {
      continue;
    }
    double v = m.get_f64(key);
    if (!std::isfinite(v)) {
      throw ProtocolError("non_finite", origin(m) + ": field '" + key + "' is " + text);
    }
    out[key.substr(prefix.size())] = v;
  }
  return out;
}

bool is_tag_name(const std::string& s) {
  if (s.empty()) {
    return false;
  }
  for (char c : s) {
    if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
          c == '.' || c == '-')) {
      return false;
    }
  }
  return true;
}

} // namespace

std::vector<double> CouplingMesh::triangle_areas() const {
  std::vector<double> areas(n_triangles());
  for (std::size_t e = 0; e < areas.size(); ++e) {
    const auto a = static_cast<std::size_t>(triangles[3 * e]);
    const auto b = static_cast<std::size_t>(triangles[3 * e + 1]);
    const auto c = static_cast<std::size_t>(triangles[3 * e + 2]);
    const double abx = xy[2 * b] - xy[2 * a], aby = xy[2 * b + 1] - xy[2 * a + 1];
    const double acx = xy[2 * c] - xy[2 * a], acy = xy[2 * c + 1] - xy[2 * a + 1];
    areas[e] = 0.5 * (abx * acy - aby * acx);
  }
  return areas;
}

std::uint64_t CouplingMesh::hash() const {
  std::uint64_t h = fnv1a64(xy.data(), xy.size() * sizeof(double));
  h = fnv1a64(triangles.data(), triangles.size() * sizeof(std::int32_t), h);
  h = fnv1a64(boundary_edges.data(), boundary_edges.size() * sizeof(std::int32_t), h);
  h = fnv1a64(edge_tags.data(), edge_tags.size() * sizeof(std::int32_t), h);
  const std::string names = join(tag_names);
  return fnv1a64(names.data(), names.size(), h);
}

namespace {

// Edge (a, b) as one key: the direction a -> b kept.
std::uint64_t directed(std::int32_t a, std::int32_t b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
         static_cast<std::uint32_t>(b);
}

} // namespace

template <class Fail>
void CouplingMesh::check_geometry(const std::vector<double>& areas, Fail&& fail) const {
  const std::size_t nt = n_triangles();
  auto node = [&](std::size_t e, int k) {
    const auto v = static_cast<std::size_t>(triangles[3 * e + static_cast<std::size_t>(k)]);
    return std::array<double, 2>{xy[2 * v], xy[2 * v + 1]};
  };
  // Slivers: an area far below the square of the longest edge makes gradients of the
  // interpolant (the fluid force) meaningless. 1e-6 is ~100x below gmsh's worst accepted
  // element and far above round-off.
  for (std::size_t e = 0; e < nt; ++e) {
    double longest = 0.0;
    for (int k = 0; k < 3; ++k) {
      const auto a = node(e, k), b = node(e, (k + 1) % 3);
      longest = std::max(longest, std::hypot(b[0] - a[0], b[1] - a[1]));
    }
    const double quality = areas[e] / (longest * longest);
    if (quality < 1e-6) {
      fail("triangle " + std::to_string(e) + " is a sliver: area " + format_f64(areas[e]) +
           " m^2 against its longest edge squared " + format_f64(longest * longest) +
           " m^2 (ratio " + format_f64(quality) + " < 1e-6); remesh");
    }
  }
  // A fold: an edge used twice in the same direction (two counter-clockwise triangles on the
  // same side of it), or more than twice.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> edges;
  edges.reserve(3 * nt);
  for (std::size_t e = 0; e < nt; ++e) {
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = triangles[3 * e + static_cast<std::size_t>(k)];
      const std::int32_t b = triangles[3 * e + static_cast<std::size_t>((k + 1) % 3)];
      if (a == b) {
        fail("triangle " + std::to_string(e) + " uses node " + std::to_string(a) + " twice");
      }
      edges.emplace_back(directed(a, b), static_cast<std::uint32_t>(e));
    }
  }
  std::sort(edges.begin(), edges.end());
  for (std::size_t k = 1; k < edges.size(); ++k) {
    if (edges[k].first == edges[k - 1].first) {
      fail("triangles " + std::to_string(edges[k - 1].second) + " and " +
           std::to_string(edges[k].second) + " both lie on the same side of edge " +
           std::to_string(edges[k].first >> 32) + "-" +
           std::to_string(edges[k].first & 0xffffffffu) +
           ": the mesh is folded (its triangles overlap)");
    }
  }
  // Overlaps without a shared edge (a tangled mesh): no triangle's centroid may lie inside
  // another triangle. Triangles in a grid of cells about the mean triangle's size.
  double xmin = xy[0], xmax = xy[0], ymin = xy[1], ymax = xy[1], total = 0.0;
  for (std::size_t i = 0; i < n_nodes(); ++i) {
    xmin = std::min(xmin, xy[2 * i]);
    xmax = std::max(xmax, xy[2 * i]);
    ymin = std::min(ymin, xy[2 * i + 1]);
    ymax = std::max(ymax, xy[2 * i + 1]);
  }
  for (double a : areas) {
    total += a;
  }
  const double cell = std::max(2.0 * std::sqrt(total / static_cast<double>(nt)),
                               1e-12 * std::max(xmax - xmin, ymax - ymin));
  const auto nx = static_cast<std::int64_t>(std::min(std::ceil((xmax - xmin) / cell) + 1, 4096.0));
  const auto ny = static_cast<std::int64_t>(std::min(std::ceil((ymax - ymin) / cell) + 1, 4096.0));
  const double cx = (xmax - xmin) / static_cast<double>(nx) + 1e-300;
  const double cy = (ymax - ymin) / static_cast<double>(ny) + 1e-300;
  auto cell_of = [&](double v, double lo, double w, std::int64_t n) {
    return std::clamp(static_cast<std::int64_t>((v - lo) / w), std::int64_t{0}, n - 1);
  };
  // Triangles by cell, compressed rows: counted, then filled.
  auto box = [&](std::size_t e, std::int64_t& i0, std::int64_t& i1, std::int64_t& j0,
                 std::int64_t& j1) {
    const auto a = node(e, 0), b = node(e, 1), c = node(e, 2);
    i0 = cell_of(std::min({a[0], b[0], c[0]}), xmin, cx, nx);
    i1 = cell_of(std::max({a[0], b[0], c[0]}), xmin, cx, nx);
    j0 = cell_of(std::min({a[1], b[1], c[1]}), ymin, cy, ny);
    j1 = cell_of(std::max({a[1], b[1], c[1]}), ymin, cy, ny);
  };
  std::vector<std::uint32_t> start(static_cast<std::size_t>(nx * ny) + 1, 0);
  for (std::size_t e = 0; e < nt; ++e) {
    std::int64_t i0, i1, j0, j1;
    box(e, i0, i1, j0, j1);
    for (auto i = i0; i <= i1; ++i) {
      for (auto j = j0; j <= j1; ++j) {
        ++start[static_cast<std::size_t>(i * ny + j) + 1];
      }
    }
  }
  for (std::size_t k = 1; k < start.size(); ++k) {
    start[k] += start[k - 1];
  }
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1), members(start.back());
  for (std::size_t e = 0; e < nt; ++e) {
    std::int64_t i0, i1, j0, j1;
    box(e, i0, i1, j0, j1);
    for (auto i = i0; i <= i1; ++i) {
      for (auto j = j0; j <= j1; ++j) {
        members[fill[static_cast<std::size_t>(i * ny + j)]++] = static_cast<std::uint32_t>(e);
      }
    }
  }
  for (std::size_t e = 0; e < nt; ++e) {
    const auto a = node(e, 0), b = node(e, 1), c = node(e, 2);
    const double px = (a[0] + b[0] + c[0]) / 3.0, py = (a[1] + b[1] + c[1]) / 3.0;
    const auto cell_e =
        static_cast<std::size_t>(cell_of(px, xmin, cx, nx) * ny + cell_of(py, ymin, cy, ny));
    for (std::uint32_t q = start[cell_e]; q < start[cell_e + 1]; ++q) {
      const std::uint32_t f = members[q];
      if (f == e) {
        continue;
      }
      // Strictly inside f (by a margin of 1e-9 of f's area in each barycentric coordinate).
      bool inside = true;
      for (int k = 0; k < 3 && inside; ++k) {
        const auto u = node(f, k), v = node(f, (k + 1) % 3);
        const double cross = (v[0] - u[0]) * (py - u[1]) - (v[1] - u[1]) * (px - u[0]);
        inside = cross > 1e-9 * 2.0 * areas[f];
      }
      if (inside) {
        fail("the centroid of triangle " + std::to_string(e) + " lies inside triangle " +
             std::to_string(f) + ": the mesh is folded (its triangles overlap; their areas add " +
             "up to more than the domain)");
      }
    }
  }
}

void CouplingMesh::validate() const {
  auto fail = [](const std::string& what) { throw ProtocolError("bad_mesh", "mesh: " + what); };
  if (xy.size() % 2 != 0) {
    fail("xy has " + std::to_string(xy.size()) + " values, not 2 per node");
  }
  if (triangles.size() % 3 != 0) {
    fail("triangles has " + std::to_string(triangles.size()) + " values, not 3 per triangle");
  }
  if (boundary_edges.size() % 2 != 0) {
    fail("boundary_edges has " + std::to_string(boundary_edges.size()) + " values, not 2 per edge");
  }
  if (edge_tags.size() != boundary_edges.size() / 2) {
    fail("edge_tags has " + std::to_string(edge_tags.size()) + " values for " +
         std::to_string(boundary_edges.size() / 2) + " boundary edges");
  }
  if (n_nodes() < 3 || n_triangles() < 1) {
    fail("needs at least 3 nodes and 1 triangle, has " + std::to_string(n_nodes()) + " and " +
         std::to_string(n_triangles()));
  }
  for (std::size_t i = 0; i < xy.size(); ++i) {
    if (!std::isfinite(xy[i])) {
      fail("node " + std::to_string(i / 2) + " has a non-finite coordinate");
    }
  }
  const auto n = static_cast<std::int64_t>(n_nodes());
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    if (triangles[i] < 0 || triangles[i] >= n) {
      fail("triangle " + std::to_string(i / 3) + " refers to node " + std::to_string(triangles[i]) +
           " (there are " + std::to_string(n) + ")");
    }
  }
  const auto areas = triangle_areas();
  for (std::size_t e = 0; e < areas.size(); ++e) {
    if (!(areas[e] > 0.0)) {
      fail("triangle " + std::to_string(e) + " has area " + format_f64(areas[e]) +
           " (clockwise or degenerate)");
    }
  }
  check_geometry(areas, fail);
  for (std::size_t i = 0; i < boundary_edges.size(); ++i) {
    if (boundary_edges[i] < 0 || boundary_edges[i] >= n) {
      fail("boundary edge " + std::to_string(i / 2) + " refers to node " +
           std::to_string(boundary_edges[i]) + " (there are " + std::to_string(n) + ")");
    }
  }
  for (std::size_t i = 0; i < edge_tags.size(); ++i) {
    if (edge_tags[i] < 0 || static_cast<std::size_t>(edge_tags[i]) >= n_tags()) {
      fail("boundary edge " + std::to_string(i) + " has tag " + std::to_string(edge_tags[i]) +
           " (there are " + std::to_string(n_tags()) + " tags)");
    }
  }
  std::set<std::string> seen;
  for (const auto& name : tag_names) {
    if (!is_tag_name(name)) {
      fail("tag name '" + name + "' is not [A-Za-z0-9_.-]+");
    }
    if (!seen.insert(name).second) {
      fail("tag name '" + name + "' appears twice");
    }
  }
}

Message make_mesh_message(const CouplingMesh& mesh, const std::string& sender) {
  mesh.validate();
  Message m(MessageType::Mesh, sender);
  m.add(Array::f64("xy", mesh.xy));
  m.add(Array::i32("triangles", mesh.triangles));
  m.add(Array::i32("boundary_edges", mesh.boundary_edges));
  m.add(Array::i32("edge_tags", mesh.edge_tags));
  m.set("tags", join(mesh.tag_names));
  m.set("hash", hash_hex(mesh.hash()));
  m.set("n_nodes", static_cast<std::int64_t>(mesh.n_nodes()));
  m.set("n_triangles", static_cast<std::int64_t>(mesh.n_triangles()));
  return m;
}

CouplingMesh read_mesh_message(const Message& m) {
  expect_type(m, MessageType::Mesh);
  CouplingMesh mesh;
  mesh.xy = m.array("xy").to_f64();
  mesh.triangles = m.array("triangles").to_i32();
  mesh.boundary_edges = m.array("boundary_edges").to_i32();
  mesh.edge_tags = m.array("edge_tags").to_i32();
  mesh.tag_names = split_tags(m.get("tags"));
  const auto n_nodes = m.get_i64("n_nodes");
  const auto n_triangles = m.get_i64("n_triangles");
  if (n_nodes < 0 || static_cast<std::size_t>(n_nodes) * 2 != mesh.xy.size()) {
    throw ProtocolError("length_mismatch", origin(m) + ": n_nodes=" + std::to_string(n_nodes) +
                                               " but xy has " + std::to_string(mesh.xy.size()) +
                                               " values");
  }
  if (n_triangles < 0 || static_cast<std::size_t>(n_triangles) * 3 != mesh.triangles.size()) {
    throw ProtocolError("length_mismatch", origin(m) + ": n_triangles=" +
                                               std::to_string(n_triangles) + " but triangles has " +
                                               std::to_string(mesh.triangles.size()) + " values");
  }
  mesh.validate();
  const std::string computed = hash_hex(mesh.hash());
  if (m.get("hash") != computed) {
    throw ProtocolError("bad_mesh", origin(m) + ": hash field '" + m.get("hash") +
                                        "' but the arrays hash to '" + computed + "'");
  }
  return mesh;
}

std::string mesh_hash_hex(const CouplingMesh& mesh) {
  return hash_hex(mesh.hash());
}

Message make_porosity_message(const PorosityData& d, std::int64_t window, double time,
                              const std::string& sender) {
  Message m(MessageType::Porosity, sender);
  m.window = window;
  m.time = time;
  m.add(Array::f64("porosity", d.porosity));
  for (const auto& [name, value] : d.totals) {
    m.set("totals." + name, value);
  }
  if (d.steps > 0) {
    m.set("steps", d.steps);
  }
  if (d.final) {
    m.set("final", std::int64_t{1});
  }
  return m;
}

PorosityData read_porosity_message(const Message& m, std::size_t n_triangles) {
  expect_type(m, MessageType::Porosity);
  PorosityData d;
  d.porosity = m.array("porosity").to_f64();
  check_length(m, "porosity", d.porosity.size(), n_triangles, "triangles");
  check_finite(m, "porosity", d.porosity, "triangle");
  for (std::size_t e = 0; e < d.porosity.size(); ++e) {
    if (d.porosity[e] < 0.0 || d.porosity[e] > 1.0) {
      throw ProtocolError("out_of_range", origin(m) + ": porosity of triangle " +
                                              std::to_string(e) + " is " +
                                              format_f64(d.porosity[e]) + ", outside [0, 1]");
    }
  }
  d.totals = prefixed_figures(m, "totals.");
  if (m.has("steps")) {
    d.steps = m.get_i64("steps");
    if (d.steps < 1) {
      throw ProtocolError("out_of_range", origin(m) + ": steps = " + std::to_string(d.steps) +
                                              ", a window covers at least 1 DEM step");
    }
  }
  if (m.has("final")) {
    const std::int64_t f = m.get_i64("final");
    if (f != 0 && f != 1) {
      throw ProtocolError("out_of_range",
                          origin(m) + ": final = " + std::to_string(f) + ", expected 0 or 1");
    }
    d.final = f == 1;
  }
  return d;
}

Message make_pressure_message(const PressureData& d, std::int64_t window, double time,
                              const std::string& sender) {
  Message m(MessageType::Pressure, sender);
  m.window = window;
  m.time = time;
  m.add(Array::f64("pressure", d.pressure));
  m.add(Array::f64("flux", d.flux));
  for (const auto& [name, value] : d.stats) {
    m.set("stats." + name, value);
  }
  return m;
}

PressureData read_pressure_message(const Message& m, std::size_t n_nodes, std::size_t n_tags) {
  expect_type(m, MessageType::Pressure);
  PressureData d;
  d.pressure = m.array("pressure").to_f64();
  d.flux = m.array("flux").to_f64();
  check_length(m, "pressure", d.pressure.size(), n_nodes, "nodes");
  check_length(m, "flux", d.flux.size(), n_tags, "boundary tags");
  check_finite(m, "pressure", d.pressure, "node");
  check_finite(m, "flux", d.flux, "tag");
  d.stats = prefixed_figures(m, "stats.");
  return d;
}

} // namespace coupler
