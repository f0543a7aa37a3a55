#include "flow/mesh_builder.hpp"

#include "flow/mesh_hierarchy.hpp"

#include <gmsh.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numbers>
#include <numeric>
#include <unordered_map>

namespace flow {
namespace {

/// gmsh keeps one global model; this scopes a clean model to one mesh operation. gmsh 4.8 has
/// no isInitialized(), so the library is initialised once per process and finalised at exit.
class GmshSession {
public:
  GmshSession() {
    static const bool initialised = [] {
      gmsh::initialize();
      std::atexit([] { gmsh::finalize(); });
      return true;
    }();
    (void)initialised;
    gmsh::option::setNumber("General.Terminal", 0);
    gmsh::option::setNumber("General.Verbosity", 1);
    gmsh::clear();
  }
  ~GmshSession() { gmsh::clear(); }
  GmshSession(const GmshSession&) = delete;
  GmshSession& operator=(const GmshSession&) = delete;
};

double signed_area(const double* a, const double* b, const double* c) {
  return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
}

/// Copies the triangles and the named physical curves of the current gmsh model. Nodes not used
/// by a triangle (e.g. the centre point of the circle arcs) are dropped and the rest renumbered.
coupler::CouplingMesh extract_current_model(const std::string& source) {
  std::vector<std::size_t> node_tags;
  std::vector<double> coords, param;
  gmsh::model::mesh::getNodes(node_tags, coords, param, -1, -1, true, false);
  std::unordered_map<std::size_t, std::size_t> node_pos;
  node_pos.reserve(node_tags.size());
  for (std::size_t i = 0; i < node_tags.size(); ++i) {
    node_pos.emplace(node_tags[i], i);
  }

  std::vector<std::size_t> tri_nodes;
  {
    std::vector<int> types;
    std::vector<std::vector<std::size_t>> elem_tags, elem_nodes;
    gmsh::model::mesh::getElements(types, elem_tags, elem_nodes, 2, -1);
    for (std::size_t t = 0; t < types.size(); ++t) {
      if (types[t] == 2) {
        tri_nodes.insert(tri_nodes.end(), elem_nodes[t].begin(), elem_nodes[t].end());
      } else {
        throw MeshError(source + ": only 3-node triangles are supported, found gmsh element type " +
                        std::to_string(types[t]) + " in dimension 2");
      }
    }
  }
  if (tri_nodes.empty()) {
    throw MeshError(source + ": the mesh has no triangles");
  }

  coupler::CouplingMesh mesh;
  std::unordered_map<std::size_t, std::int32_t> new_index;
  new_index.reserve(node_tags.size());
  auto index_of = [&](std::size_t tag) -> std::int32_t {
    auto it = new_index.find(tag);
    if (it != new_index.end()) {
      return it->second;
    }
    auto pos = node_pos.find(tag);
    if (pos == node_pos.end()) {
      throw MeshError(source + ": element refers to unknown node " + std::to_string(tag));
    }
    const auto idx = static_cast<std::int32_t>(mesh.xy.size() / 2);
    mesh.xy.push_back(coords[3 * pos->second]);
    mesh.xy.push_back(coords[3 * pos->second + 1]);
    new_index.emplace(tag, idx);
    return idx;
  };
  mesh.triangles.reserve(tri_nodes.size());
  for (std::size_t v : tri_nodes) {
    mesh.triangles.push_back(index_of(v));
  }
  // gmsh orients plane-surface triangles by the surface normal; enforce CCW in the xy plane.
  for (std::size_t e = 0; e < mesh.n_triangles(); ++e) {
    std::int32_t* t = &mesh.triangles[3 * e];
    if (signed_area(&mesh.xy[2 * t[0]], &mesh.xy[2 * t[1]], &mesh.xy[2 * t[2]]) < 0.0) {
      std::swap(t[1], t[2]);
    }
  }

  gmsh::vectorpair groups;
  gmsh::model::getPhysicalGroups(groups, 1);
  for (const auto& [dim, tag] : groups) {
    std::string name;
    gmsh::model::getPhysicalName(dim, tag, name);
    if (name.empty()) {
      name = "tag" + std::to_string(tag);
    }
    const auto tag_index = static_cast<std::int32_t>(mesh.tag_names.size());
    mesh.tag_names.push_back(name);
    std::vector<int> entities;
    gmsh::model::getEntitiesForPhysicalGroup(dim, tag, entities);
    for (int ent : entities) {
      std::vector<int> types;
      std::vector<std::vector<std::size_t>> elem_tags, elem_nodes;
      gmsh::model::mesh::getElements(types, elem_tags, elem_nodes, 1, ent);
      for (std::size_t t = 0; t < types.size(); ++t) {
        if (types[t] != 1) {
          throw MeshError(source + ": boundary '" + name +
                          "' holds non-linear line elements (gmsh type " +
                          std::to_string(types[t]) + ")");
        }
        for (std::size_t k = 0; k + 1 < elem_nodes[t].size(); k += 2) {
          auto a = new_index.find(elem_nodes[t][k]);
          auto b = new_index.find(elem_nodes[t][k + 1]);
          if (a == new_index.end() || b == new_index.end()) {
            throw MeshError(source + ": boundary '" + name + "' has an edge on node " +
                            std::to_string(elem_nodes[t][k]) + " that no triangle uses");
          }
          mesh.boundary_edges.push_back(a->second);
          mesh.boundary_edges.push_back(b->second);
          mesh.edge_tags.push_back(tag_index);
        }
      }
    }
  }
  return mesh;
}

} // namespace

coupler::CouplingMesh generate_perforation_mesh(const PerforationSpec& s,
                                                const std::filesystem::path& msh_out) {
  const std::string source = "generated perforation mesh";
  if (!(s.well_radius > 0.0)) {
    throw MeshError(source + ": flow.mesh.well_radius = " + std::to_string(s.well_radius) +
                    " must be > 0");
  }
  const double outer = s.outer_shape == "square" ? s.half_width : s.outer_radius;
  if (s.outer_shape != "circle" && s.outer_shape != "square") {
    throw MeshError(source + ": flow.mesh.outer_shape = '" + s.outer_shape +
                    "' (expected circle or square)");
  }
  if (!(outer > s.well_radius)) {
    throw MeshError(source + ": outer boundary (" + std::to_string(outer) +
                    " m) must lie outside the well radius (" + std::to_string(s.well_radius) +
                    " m)");
  }
  if (!(s.size_well > 0.0) || !(s.size_outer >= s.size_well)) {
    throw MeshError(source + ": need 0 < flow.mesh.size_well <= flow.mesh.size_outer, got " +
                    std::to_string(s.size_well) + ", " + std::to_string(s.size_outer));
  }

  GmshSession session;
  gmsh::model::add("perforation");
  namespace geo = gmsh::model::geo;
  auto circle_loop = [&](double r) {
    const int c = geo::addPoint(0, 0, 0);
    const int p0 = geo::addPoint(r, 0, 0), p1 = geo::addPoint(0, r, 0);
    const int p2 = geo::addPoint(-r, 0, 0), p3 = geo::addPoint(0, -r, 0);
    std::vector<int> arcs = {geo::addCircleArc(p0, c, p1), geo::addCircleArc(p1, c, p2),
                             geo::addCircleArc(p2, c, p3), geo::addCircleArc(p3, c, p0)};
    return arcs;
  };
  std::vector<int> outer_curves;
  if (s.outer_shape == "circle") {
    outer_curves = circle_loop(s.outer_radius);
  } else {
    const double a = s.half_width;
    const int p0 = geo::addPoint(-a, -a, 0), p1 = geo::addPoint(a, -a, 0);
    const int p2 = geo::addPoint(a, a, 0), p3 = geo::addPoint(-a, a, 0);
    outer_curves = {geo::addLine(p0, p1), geo::addLine(p1, p2), geo::addLine(p2, p3),
                    geo::addLine(p3, p0)};
  }
  const std::vector<int> well_curves = circle_loop(s.well_radius);
  const int outer_loop = geo::addCurveLoop(outer_curves);
  const int well_loop = geo::addCurveLoop(well_curves);
  const int surface = geo::addPlaneSurface({outer_loop, well_loop});
  geo::synchronize();
  gmsh::model::addPhysicalGroup(1, outer_curves, 1);
  gmsh::model::setPhysicalName(1, 1, "outer");
  gmsh::model::addPhysicalGroup(1, well_curves, 2);
  gmsh::model::setPhysicalName(1, 2, "well");
  gmsh::model::addPhysicalGroup(2, {surface}, 3);
  gmsh::model::setPhysicalName(2, 3, "domain");

  // A C++ size callback rather than a MathEval field: the same law without gmsh's expression
  // interpreter, which dominated the meshing time of 1e6-node meshes.
  const double slope = s.size_well / s.well_radius, cap = s.size_outer;
  gmsh::model::mesh::setSizeCallback([slope, cap](int, int, double x, double y, double) {
    return std::min(cap, slope * std::sqrt(x * x + y * y));
  });
  gmsh::option::setNumber("Mesh.MeshSizeExtendFromBoundary", 0);
  gmsh::option::setNumber("Mesh.MeshSizeFromPoints", 0);
  gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
  gmsh::option::setNumber("Mesh.Algorithm", s.algorithm);
  gmsh::model::mesh::generate(2);
  gmsh::model::mesh::removeSizeCallback();

  if (!msh_out.empty()) {
    if (msh_out.has_parent_path()) {
      std::filesystem::create_directories(msh_out.parent_path());
    }
    gmsh::option::setNumber("Mesh.MshFileVersion", 4.1);
    gmsh::option::setNumber("Mesh.Binary", 0);
    gmsh::write(msh_out.string());
  }
  return extract_current_model(source);
}

coupler::CouplingMesh make_ring_mesh(double well_radius, double outer_radius, int n_rings,
                                     int n_sectors) {
  if (!(well_radius > 0.0) || !(outer_radius > well_radius) || n_rings < 1 || n_sectors < 3) {
    throw MeshError("ring mesh: need 0 < r_w < r_e, n_rings >= 1, n_sectors >= 3; got r_w = " +
                    std::to_string(well_radius) + ", r_e = " + std::to_string(outer_radius) +
                    ", n_rings = " + std::to_string(n_rings) +
                    ", n_sectors = " + std::to_string(n_sectors));
  }
  coupler::CouplingMesh mesh;
  const double ratio = std::log(outer_radius / well_radius);
  for (int i = 0; i <= n_rings; ++i) {
    // Exact end radii, so the boundary values sit exactly on r_w and r_e.
    const double r = i == 0         ? well_radius
                     : i == n_rings ? outer_radius
                                    : well_radius * std::exp(ratio * i / n_rings);
    for (int j = 0; j < n_sectors; ++j) {
      const double th = 2.0 * std::numbers::pi * j / n_sectors;
      mesh.xy.push_back(r * std::cos(th));
      mesh.xy.push_back(r * std::sin(th));
    }
  }
  auto node = [&](int i, int j) {
    return static_cast<std::int32_t>(i * n_sectors + j % n_sectors);
  };
  for (int i = 0; i < n_rings; ++i) {
    for (int j = 0; j < n_sectors; ++j) {
      const std::int32_t a = node(i, j), b = node(i, j + 1), c = node(i + 1, j + 1),
                         d = node(i + 1, j);
      // (a, b) runs counter-clockwise along the inner ring, so (a, c, b) is CCW.
      mesh.triangles.insert(mesh.triangles.end(), {a, c, b, a, d, c});
    }
  }
  mesh.tag_names = {"well", "outer"};
  for (int j = 0; j < n_sectors; ++j) {
    mesh.boundary_edges.insert(mesh.boundary_edges.end(), {node(0, j + 1), node(0, j)});
    mesh.edge_tags.push_back(0);
    mesh.boundary_edges.insert(mesh.boundary_edges.end(), {node(n_rings, j), node(n_rings, j + 1)});
    mesh.edge_tags.push_back(1);
  }
  return mesh;
}

coupler::CouplingMesh make_rectangle_mesh(double width, double height, int nx, int ny) {
  if (!(width > 0.0) || !(height > 0.0) || nx < 1 || ny < 1) {
    throw MeshError("rectangle mesh: need width, height > 0 and nx, ny >= 1; got " +
                    std::to_string(width) + " x " + std::to_string(height) + ", " +
                    std::to_string(nx) + " x " + std::to_string(ny));
  }
  coupler::CouplingMesh mesh;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      mesh.xy.push_back(width * i / nx);
      mesh.xy.push_back(height * j / ny);
    }
  }
  auto node = [&](int i, int j) { return static_cast<std::int32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const std::int32_t a = node(i, j), b = node(i + 1, j), c = node(i + 1, j + 1),
                         d = node(i, j + 1);
      mesh.triangles.insert(mesh.triangles.end(), {a, b, c, a, c, d});
    }
  }
  mesh.tag_names = {"left", "right", "bottom", "top"};
  for (int j = 0; j < ny; ++j) {
    mesh.boundary_edges.insert(mesh.boundary_edges.end(), {node(0, j + 1), node(0, j)});
    mesh.edge_tags.push_back(0);
    mesh.boundary_edges.insert(mesh.boundary_edges.end(), {node(nx, j), node(nx, j + 1)});
    mesh.edge_tags.push_back(1);
  }
  for (int i = 0; i < nx; ++i) {
    mesh.boundary_edges.insert(mesh.boundary_edges.end(), {node(i, 0), node(i + 1, 0)});
    mesh.edge_tags.push_back(2);
    mesh.boundary_edges.insert(mesh.boundary_edges.end(), {node(i + 1, ny), node(i, ny)});
    mesh.edge_tags.push_back(3);
  }
  return mesh;
}

std::vector<double> signed_areas(const coupler::CouplingMesh& mesh) {
  std::vector<double> a(mesh.n_triangles());
  for (std::size_t e = 0; e < a.size(); ++e) {
    const std::int32_t* t = &mesh.triangles[3 * e];
    a[e] = signed_area(&mesh.xy[2 * t[0]], &mesh.xy[2 * t[1]], &mesh.xy[2 * t[2]]);
  }
  return a;
}

int find_tag(const coupler::CouplingMesh& mesh, const std::string& name) {
  auto it = std::find(mesh.tag_names.begin(), mesh.tag_names.end(), name);
  return it == mesh.tag_names.end() ? -1 : static_cast<int>(it - mesh.tag_names.begin());
}

void check_mesh(const coupler::CouplingMesh& mesh, const MeshRequirements& req) {
  const std::string src = req.source.empty() ? std::string("mesh") : req.source;
  const std::size_t n = mesh.n_nodes();
  if (mesh.xy.size() % 2 != 0 || mesh.triangles.size() % 3 != 0 ||
      mesh.boundary_edges.size() != 2 * mesh.edge_tags.size()) {
    throw MeshError(src + ": array lengths do not match (xy " + std::to_string(mesh.xy.size()) +
                    ", triangles " + std::to_string(mesh.triangles.size()) + ", boundary_edges " +
                    std::to_string(mesh.boundary_edges.size()) + ", edge_tags " +
                    std::to_string(mesh.edge_tags.size()) + ")");
  }
  if (mesh.n_triangles() == 0) {
    throw MeshError(src + ": the mesh has no triangles");
  }
  if (req.max_nodes != 0 && n > req.max_nodes) {
    throw MeshError(src + ": " + std::to_string(n) +
                    " nodes exceed flow.max_nodes = " + std::to_string(req.max_nodes));
  }
  for (std::size_t i = 0; i < mesh.xy.size(); ++i) {
    if (!std::isfinite(mesh.xy[i])) {
      throw MeshError(src + ": node " + std::to_string(i / 2) + " has a non-finite coordinate");
    }
  }
  for (std::size_t k = 0; k < mesh.triangles.size(); ++k) {
    if (mesh.triangles[k] < 0 || static_cast<std::size_t>(mesh.triangles[k]) >= n) {
      throw MeshError(src + ": triangle " + std::to_string(k / 3) + " refers to node " +
                      std::to_string(mesh.triangles[k]) + " (mesh has " + std::to_string(n) +
                      " nodes)");
    }
  }
  const std::vector<double> area = signed_areas(mesh);
  double mean = 0.0;
  for (double a : area) {
    mean += std::abs(a);
  }
  mean /= static_cast<double>(area.size());
  for (std::size_t e = 0; e < area.size(); ++e) {
    // Relative to the mean so the check is scale-free; 1e-12 is far below any graded mesh's
    // size ratio and far above round-off of a genuine triangle.
    if (area[e] < 0.0 && std::abs(area[e]) > 1e-12 * mean) {
      throw MeshError(src + ": triangle " + std::to_string(e) + " is inverted (signed area " +
                      std::to_string(area[e]) + " m^2)");
    }
    if (std::abs(area[e]) <= 1e-12 * mean) {
      throw MeshError(src + ": triangle " + std::to_string(e) + " is degenerate (area " +
                      std::to_string(area[e]) + " m^2)");
    }
  }
  for (std::size_t k = 0; k < mesh.edge_tags.size(); ++k) {
    const auto t = mesh.edge_tags[k];
    if (t < 0 || static_cast<std::size_t>(t) >= mesh.tag_names.size()) {
      throw MeshError(src + ": boundary edge " + std::to_string(k) + " has tag " +
                      std::to_string(t) + " (mesh has " + std::to_string(mesh.tag_names.size()) +
                      " tags)");
    }
    for (int s = 0; s < 2; ++s) {
      const auto v = mesh.boundary_edges[2 * k + s];
      if (v < 0 || static_cast<std::size_t>(v) >= n) {
        throw MeshError(src + ": boundary edge " + std::to_string(k) + " refers to node " +
                        std::to_string(v));
      }
    }
  }
  if (!req.allow_untagged) {
    // The mesh's boundary is the edges one triangle uses; each must be tagged, or the case
    // would silently get a no-flow wall where the mesh's author meant something else.
    auto key = [](std::int32_t a, std::int32_t b) {
      return (static_cast<std::uint64_t>(std::min(a, b)) << 32) |
             static_cast<std::uint32_t>(std::max(a, b));
    };
    std::vector<std::uint64_t> edges;
    edges.reserve(mesh.triangles.size());
    for (std::size_t e = 0; e < mesh.n_triangles(); ++e) {
      for (int i = 0; i < 3; ++i) {
        edges.push_back(key(mesh.triangles[3 * e + i], mesh.triangles[3 * e + (i + 1) % 3]));
      }
    }
    std::sort(edges.begin(), edges.end());
    std::vector<std::uint64_t> tagged;
    tagged.reserve(mesh.edge_tags.size());
    for (std::size_t k = 0; k < mesh.edge_tags.size(); ++k) {
      tagged.push_back(key(mesh.boundary_edges[2 * k], mesh.boundary_edges[2 * k + 1]));
    }
    std::sort(tagged.begin(), tagged.end());
    std::size_t untagged = 0;
    std::uint64_t first = 0;
    for (std::size_t i = 0; i < edges.size();) {
      std::size_t j = i + 1;
      while (j < edges.size() && edges[j] == edges[i]) {
        ++j;
      }
      if (j - i == 1 && !std::binary_search(tagged.begin(), tagged.end(), edges[i])) {
        if (untagged++ == 0) {
          first = edges[i];
        }
      }
      i = j;
    }
    if (untagged > 0) {
      const auto a = static_cast<std::size_t>(first >> 32),
                 b = static_cast<std::size_t>(first & 0xffffffffu);
      char where[160];
      std::snprintf(where, sizeof where, "(%.6g, %.6g) - (%.6g, %.6g)", mesh.xy[2 * a],
                    mesh.xy[2 * a + 1], mesh.xy[2 * b], mesh.xy[2 * b + 1]);
      throw MeshError(src + ": " + std::to_string(untagged) +
                      " boundary edges belong to no tagged boundary (the first " + where +
                      " m); name them with a physical group, or set flow.mesh.untagged_boundary "
                      "= \"no_flow\" to make them no-flow walls");
    }
  }
  auto tag_has_edges = [&](int tag) {
    return std::find(mesh.edge_tags.begin(), mesh.edge_tags.end(), tag) != mesh.edge_tags.end();
  };
  std::string names;
  for (const auto& t : mesh.tag_names) {
    names += (names.empty() ? "" : ", ") + t;
  }
  for (const auto& name : req.required_tags) {
    const int tag = find_tag(mesh, name);
    if (tag < 0 || !tag_has_edges(tag)) {
      throw MeshError(src + ": the case names boundary '" + name +
                      "' but the mesh has no such boundary (it has: " + names + ")");
    }
  }
  bool any_dirichlet = false;
  for (const auto& name : req.dirichlet_tags) {
    const int tag = find_tag(mesh, name);
    if (tag < 0 || !tag_has_edges(tag)) {
      throw MeshError(src + ": Dirichlet boundary '" + name +
                      "' is not in the mesh (it has: " + names + ")");
    }
    any_dirichlet = true;
  }
  if (!any_dirichlet) {
    throw MeshError(src + ": no boundary holds a pressure (flow.boundary.<tag>.pressure): the "
                          "pressure is then defined only up to a constant");
  }
}

void write_msh(const coupler::CouplingMesh& mesh, const std::filesystem::path& file) {
  GmshSession session;
  gmsh::model::add("refined");
  const int surface = gmsh::model::addDiscreteEntity(2);
  const std::size_t n = mesh.n_nodes();
  std::vector<std::size_t> node_tags(n);
  std::iota(node_tags.begin(), node_tags.end(), std::size_t{1});
  std::vector<double> coords(3 * n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    coords[3 * i] = mesh.xy[2 * i];
    coords[3 * i + 1] = mesh.xy[2 * i + 1];
  }
  gmsh::model::mesh::addNodes(2, surface, node_tags, coords);
  std::vector<std::size_t> tri(mesh.triangles.size()), tri_tags(mesh.n_triangles());
  for (std::size_t k = 0; k < tri.size(); ++k) {
    tri[k] = static_cast<std::size_t>(mesh.triangles[k]) + 1;
  }
  std::iota(tri_tags.begin(), tri_tags.end(), std::size_t{1});
  gmsh::model::mesh::addElementsByType(surface, 2, tri_tags, tri);
  std::size_t next_element = tri_tags.size() + 1;
  for (std::size_t t = 0; t < mesh.tag_names.size(); ++t) {
    const int curve = gmsh::model::addDiscreteEntity(1);
    std::vector<std::size_t> lines, line_tags;
    for (std::size_t k = 0; k < mesh.edge_tags.size(); ++k) {
      if (mesh.edge_tags[k] == static_cast<std::int32_t>(t)) {
        lines.push_back(static_cast<std::size_t>(mesh.boundary_edges[2 * k]) + 1);
        lines.push_back(static_cast<std::size_t>(mesh.boundary_edges[2 * k + 1]) + 1);
        line_tags.push_back(next_element++);
      }
    }
    gmsh::model::mesh::addElementsByType(curve, 1, line_tags, lines);
    gmsh::model::addPhysicalGroup(1, {curve}, static_cast<int>(t) + 1);
    gmsh::model::setPhysicalName(1, static_cast<int>(t) + 1, mesh.tag_names[t]);
  }
  const int domain = static_cast<int>(mesh.tag_names.size()) + 1;
  gmsh::model::addPhysicalGroup(2, {surface}, domain);
  gmsh::model::setPhysicalName(2, domain, "domain");
  if (file.has_parent_path()) {
    std::filesystem::create_directories(file.parent_path());
  }
  gmsh::option::setNumber("Mesh.MshFileVersion", 4.1);
  gmsh::option::setNumber("Mesh.Binary", 1);
  gmsh::write(file.string());
  gmsh::option::setNumber("Mesh.Binary", 0);
}

} // namespace flow
