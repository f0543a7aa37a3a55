#include "flow/flow_config.hpp"

#include "coupler/case_file.hpp"

#include <hdf5.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace flow {
namespace {

/// [flow] of a validated case (coupler::Case: the schema's keys, types, ranges and defaults,
/// one source of truth), plus the messages of the checks across keys the schema cannot make,
/// in the readers' form "FILE:LINE: key 'flow.K': why".
class Reader {
public:
  Reader(const coupler::Case& c, std::filesystem::path dir) : c_(c), dir_(std::move(dir)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    std::ostringstream os;
    os << c_.path().string();
    const int line = c_.line("flow." + key);
    if (line > 0) {
      os << ":" << line;
    }
    os << ": key 'flow." << key << "': " << why;
    throw ConfigError(os.str());
  }
  bool has(const std::string& key) const { return c_.has("flow." + key); }
  double f64(const std::string& key) const { return c_.get_f64("flow." + key); }
  std::int64_t i64(const std::string& key) const { return c_.get_i64("flow." + key); }
  std::string str(const std::string& key) const { return c_.get_string("flow." + key); }
  std::vector<double> f64_array(const std::string& key) const {
    return has(key) ? c_.get_f64_array("flow." + key) : std::vector<double>{};
  }
  std::filesystem::path path(const std::string& key) const {
    if (!has(key)) {
      return {};
    }
    std::filesystem::path p(str(key));
    return p.is_absolute() ? p : dir_ / p;
  }
  const coupler::Case& source() const { return c_; }

  static std::string number(double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  }

private:
  const coupler::Case& c_;
  std::filesystem::path dir_;
};

FlowConfig read(const coupler::Case& source, const std::filesystem::path& dir) {
  const Reader r(source, dir);
  FlowConfig c;
  c.case_file = source.path().string();
  c.thickness = r.f64("thickness");
  c.viscosity = r.f64("viscosity");
  c.max_nodes = static_cast<std::size_t>(r.i64("max_nodes"));
  c.update = r.str("update");
  c.update_tolerance = r.f64("update_tolerance");

  MeshConfig& m = c.mesh;
  m.kind = r.str("mesh.kind");
  m.file = r.path("mesh.file");
  if (m.kind == "file" && m.file.empty()) {
    r.fail("mesh.file", "required when flow.mesh.kind = \"file\"");
  }
  PerforationSpec& p = m.perforation;
  p.outer_shape = r.str("mesh.outer_shape");
  p.outer_radius = r.f64("mesh.outer_radius");
  p.half_width = r.f64("mesh.half_width");
  p.well_radius = r.f64("mesh.well_radius");
  p.size_well = r.f64("mesh.size_well");
  p.size_outer = r.f64("mesh.size_outer");
  p.algorithm = static_cast<int>(r.i64("mesh.algorithm"));
  m.refinements = static_cast<int>(r.i64("mesh.refinements"));
  m.untagged_boundary = r.str("mesh.untagged_boundary");
  if (m.refinements > 0 && m.kind == "file") {
    r.fail("mesh.refinements",
           "applies to generated meshes (kind = perforation, rings or rectangle), not to a file");
  }
  const double outer = p.outer_shape == "circle" ? p.outer_radius : p.half_width;
  if ((m.kind == "perforation" || m.kind == "rings") && !(outer > p.well_radius)) {
    r.fail("mesh.well_radius",
           "must be smaller than the outer boundary (" + Reader::number(outer) + " m)");
  }
  if (m.kind == "perforation" && p.size_outer < p.size_well) {
    r.fail("mesh.size_outer", "must be >= flow.mesh.size_well = " + Reader::number(p.size_well));
  }
  m.n_rings = static_cast<int>(r.i64("mesh.n_rings"));
  m.n_sectors = static_cast<int>(r.i64("mesh.n_sectors"));
  m.width = r.f64("mesh.width");
  m.height = r.f64("mesh.height");
  m.nx = static_cast<int>(r.i64("mesh.nx"));
  m.ny = static_cast<int>(r.i64("mesh.ny"));

  // [flow.boundary.<tag>] pressure = ...: the tags are the mesh's, so they are listed here.
  if (const toml::table* b = source.table().at_path("flow.boundary").as_table()) {
    for (const auto& [tag, v] : *b) {
      const std::string name(tag.str());
      c.boundary_pressure[name] = r.f64("boundary." + name + ".pressure");
    }
  }
  if (c.boundary_pressure.empty()) {
    r.fail("boundary",
           "no boundary holds a pressure: add [flow.boundary.<tag>] pressure = ... (Pa)");
  }

  c.ramp.start = r.f64("ramp.start");
  c.ramp.duration = r.f64("ramp.duration");
  double highest = -std::numeric_limits<double>::max();
  for (const auto& [tag, pressure] : c.boundary_pressure) {
    highest = std::max(highest, pressure);
  }
  c.ramp.reference = r.has("ramp.reference") ? r.f64("ramp.reference") : highest;

  PermeabilityLaw& k = c.permeability;
  k.kind = PermeabilityLaw::kind_from_string(r.str("permeability.law"));
  k.coefficient = r.f64("permeability.coefficient");
  k.value = r.f64("permeability.value");
  k.floor = r.f64("permeability.floor");
  k.cap = r.f64("permeability.cap");
  if (k.cap < k.floor) {
    r.fail("permeability.cap", "must be >= flow.permeability.floor = " + Reader::number(k.floor));
  }

  PorosityConfig& ph = c.porosity;
  ph.source = r.str("porosity.source");
  ph.value = r.f64("porosity.value");
  ph.file = r.path("porosity.file");
  ph.dataset = r.str("porosity.dataset");
  ph.direction = r.str("porosity.direction");
  ph.bounds = r.f64_array("porosity.bounds");
  ph.values = r.f64_array("porosity.values");
  if (ph.source == "hdf5" && ph.file.empty()) {
    r.fail("porosity.file", "required when flow.porosity.source = \"hdf5\"");
  }
  if (ph.source == "layers") {
    if (ph.values.empty() || ph.bounds.size() != ph.values.size() + 1) {
      r.fail("porosity.bounds", "layers need n+1 bounds for n values (got " +
                                    std::to_string(ph.bounds.size()) + " bounds, " +
                                    std::to_string(ph.values.size()) + " values)");
    }
    for (std::size_t i = 0; i + 1 < ph.bounds.size(); ++i) {
      if (!(ph.bounds[i + 1] > ph.bounds[i])) {
        r.fail("porosity.bounds", "must increase strictly");
      }
    }
    for (double v : ph.values) {
      if (!(v >= 0.0 && v <= 1.0)) {
        r.fail("porosity.values", "each must be in [0, 1]");
      }
    }
  }

  SolverOptions& s = c.solver;
  s.kind = r.str("solver.type");
  s.rtol = r.f64("solver.rtol");
  s.max_iterations = static_cast<int>(r.i64("solver.max_iterations"));
  s.amg_rebuild_tolerance = r.f64("solver.amg_rebuild_tolerance");
  s.auto_threshold = static_cast<std::size_t>(r.i64("solver.auto_threshold"));
  s.factorisation = r.str("solver.factorisation");
  return c;
}

/// The case through the schema-driven reader; its errors become ConfigError (same text).
template <typename F> coupler::Case load_case(F&& load) {
  try {
    return load();
  } catch (const coupler::CaseError& e) {
    throw ConfigError(e.what());
  }
}

} // namespace

std::vector<std::string> FlowConfig::dirichlet_tags() const {
  std::vector<std::string> tags;
  for (const auto& [tag, p] : boundary_pressure) {
    tags.push_back(tag);
  }
  return tags;
}

FlowConfig schema_defaults() {
  // The smallest case the schema accepts: the required keys, one boundary pressure (dropped:
  // the caller names its own tags).
  FlowConfig c = parse_flow_config("schema = 1\n"
                                   "[case]\nname = \"defaults\"\n"
                                   "[coupling]\nwindows = 1\n"
                                   "[flow.boundary.unset]\npressure = 0.0\n",
                                   "<the flow schema's defaults>", std::filesystem::current_path());
  c.boundary_pressure.clear();
  c.case_file.clear();
  c.ramp.reference = 0.0;
  return c;
}

FlowConfig read_flow_config(const std::filesystem::path& case_file) {
  const coupler::Case c = load_case([&] { return coupler::Case::load(case_file); });
  return read(c, std::filesystem::absolute(case_file).parent_path());
}

FlowConfig parse_flow_config(const std::string& text, const std::string& name,
                             const std::filesystem::path& dir) {
  const coupler::Case c = load_case([&] { return coupler::Case::parse(text, name); });
  return read(c, dir);
}

coupler::CouplingMesh build_mesh(const FlowConfig& c, const std::filesystem::path& out_dir) {
  return std::move(build_mesh_hierarchy(c, out_dir).levels.back());
}

namespace {

// Nodes the configured mesh will have, estimated before anything is allocated: exact for the
// structured meshes, an upper estimate for the graded perforation (every element at the well's
// size; an equilateral triangle of side h covers sqrt(3)/4 h^2, a node ~2 triangles).
double estimated_nodes(const MeshConfig& m) {
  if (m.kind == "rectangle") {
    return (static_cast<double>(m.nx) + 1.0) * (static_cast<double>(m.ny) + 1.0);
  }
  if (m.kind == "rings") {
    return (static_cast<double>(m.n_rings) + 1.0) * static_cast<double>(m.n_sectors);
  }
  if (m.kind == "perforation") {
    const PerforationSpec& p = m.perforation;
    const double r = p.outer_radius,
                 area = p.outer_shape == "circle" ? 3.14159265 * r * r : 4 * r * r;
    const double h = std::max(p.size_well, 1e-300);
    return 0.5 * area / (0.4330127 * h * h); // the sizes are the finest level's
  }
  return 0.0; // a file: counted once read
}

// A refined mesh is only as good as its coarse mesh (sizes x 2^L): where gmsh could not honour
// the coarse sizes against the geometry (a well circle of 4 chords at L = 5 on
// cases/radial_well's sizes / 4) the refinement keeps the coarse mesh's shape, and moving the
// new boundary midpoints onto the circles distorts the triangles next to it. Their shape
// (q = 4 sqrt(3) A / sum of squared edges, 1 for an equilateral triangle) says so: gmsh's own
// meshes of the project's geometries have q >= 0.74, the refined ones above fell to 0.33 at
// L = 5. Below 0.5 the P1 error is no longer the mesh size's alone: warn; below 0.1 refuse.
void check_refined_quality(const coupler::CouplingMesh& fine, int levels) {
  double worst = 1.0;
  std::size_t at = 0;
  for (std::size_t e = 0; e < fine.n_triangles(); ++e) {
    const std::int32_t* t = &fine.triangles[3 * e];
    double len2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::size_t>(t[k]), b = static_cast<std::size_t>(t[(k + 1) % 3]);
      const double dx = fine.xy[2 * a] - fine.xy[2 * b],
                   dy = fine.xy[2 * a + 1] - fine.xy[2 * b + 1];
      len2 += dx * dx + dy * dy;
    }
    const double* p0 = &fine.xy[2 * static_cast<std::size_t>(t[0])];
    const double* p1 = &fine.xy[2 * static_cast<std::size_t>(t[1])];
    const double* p2 = &fine.xy[2 * static_cast<std::size_t>(t[2])];
    const double area =
        0.5 * std::abs((p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1]));
    const double q = 4.0 * std::sqrt(3.0) * area / len2;
    if (q < worst) {
      worst = q;
      at = e;
    }
  }
  if (worst >= 0.5) {
    return;
  }
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "mesh refined %d times: triangle %zu has shape quality %.3f (1 = equilateral; "
                "gmsh's own meshes here have >= 0.74): the coarse mesh at sizes x 2^%d could not "
                "follow the geometry; lower flow.mesh.refinements or mesh directly "
                "(refinements = 0, solver cg_sa)",
                levels, at, worst, levels);
  if (worst < 0.1) {
    throw MeshError(buf);
  }
  std::fprintf(stderr, "flow_solver: warning: %s\n", buf);
}

} // namespace

MeshHierarchy build_mesh_hierarchy(const FlowConfig& c, const std::filesystem::path& out_dir) {
  coupler::CouplingMesh mesh;
  MeshRequirements req;
  const MeshConfig& m = c.mesh;
  const int levels = m.refinements;
  // Refuse a mesh too large before building it (a bad_alloc, or an hour of gmsh, otherwise).
  // The perforation's estimate assumes the well's size everywhere, so it only guards the
  // absurd: 100x the limit.
  const double estimate = estimated_nodes(m);
  const double allowed = static_cast<double>(c.max_nodes) * (m.kind == "perforation" ? 100.0 : 1.0);
  if (c.max_nodes != 0 && estimate > allowed) {
    throw MeshError(m.kind + " mesh: about " + std::to_string(static_cast<long long>(estimate)) +
                    " nodes, more than flow.max_nodes = " + std::to_string(c.max_nodes) +
                    (m.kind == "perforation" ? " x 100 (the estimate takes the well's size "
                                               "everywhere): raise flow.mesh.size_well"
                                             : ": lower the cell counts (flow.mesh) or raise "
                                               "flow.max_nodes") +
                    "; nothing was built");
  }
  std::vector<BoundaryCircle> circles;
  if (levels > 0) {
    // The coarse mesh: every size x 2^L, so L refinements give the configured sizes.
    const double scale = std::ldexp(1.0, levels);
    MeshConfig coarse = m;
    coarse.perforation.size_well *= scale;
    coarse.perforation.size_outer *= scale;
    coarse.n_rings = std::max(1, m.n_rings >> levels);
    coarse.n_sectors = std::max(3, m.n_sectors >> levels);
    coarse.nx = std::max(1, m.nx >> levels);
    coarse.ny = std::max(1, m.ny >> levels);
    const PerforationSpec& p = m.perforation;
    if (m.kind == "perforation" || m.kind == "rings") {
      circles.push_back({"well", 0.0, 0.0, p.well_radius});
      if (m.kind == "rings" || p.outer_shape == "circle") {
        circles.push_back({"outer", 0.0, 0.0, p.outer_radius});
      }
    }
    if (coarse.kind == "perforation") {
      mesh = generate_perforation_mesh(coarse.perforation);
    } else if (coarse.kind == "rings") {
      mesh = make_ring_mesh(p.well_radius, p.outer_radius, coarse.n_rings, coarse.n_sectors);
    } else {
      mesh = make_rectangle_mesh(m.width, m.height, coarse.nx, coarse.ny);
    }
    req.source = m.kind + " mesh refined " + std::to_string(levels) + " times";
    MeshHierarchy h = make_hierarchy(std::move(mesh), levels, circles);
    check_refined_quality(h.finest(), levels);
    if (!out_dir.empty() && m.kind == "perforation") {
      // refine_uniformly numbers the nodes as a reader of this file meets them, and the binary
      // format keeps the coordinate bits: every reader gets this very mesh.
      write_msh(h.finest(), out_dir / "mesh.msh");
      req.source = (out_dir / "mesh.msh").string();
    }
    req.dirichlet_tags = c.dirichlet_tags();
    req.required_tags = req.dirichlet_tags;
    req.max_nodes = c.max_nodes;
    req.allow_untagged = m.untagged_boundary == "no_flow";
    check_mesh(h.finest(), req);
    return h;
  }
  if (m.kind == "perforation") {
    if (out_dir.empty()) {
      mesh = generate_perforation_mesh(m.perforation);
      req.source = "generated perforation mesh";
    } else {
      // Read back what was written, so this mesh is node for node the one every other reader
      // of mesh.msh (the FEniCSx variant) gets, and the MESH hashes agree.
      generate_perforation_mesh(m.perforation, out_dir / "mesh.msh");
      mesh = read_msh(out_dir / "mesh.msh");
      req.source = (out_dir / "mesh.msh").string();
    }
  } else if (m.kind == "file") {
    mesh = read_msh(m.file);
    req.source = m.file.string();
  } else if (m.kind == "rings") {
    const double outer = m.perforation.outer_radius;
    mesh = make_ring_mesh(m.perforation.well_radius, outer, m.n_rings, m.n_sectors);
    req.source = "ring mesh";
  } else {
    mesh = make_rectangle_mesh(m.width, m.height, m.nx, m.ny);
    req.source = "rectangle mesh";
  }
  req.dirichlet_tags = c.dirichlet_tags();
  req.required_tags = req.dirichlet_tags;
  req.max_nodes = c.max_nodes;
  req.allow_untagged = m.untagged_boundary == "no_flow";
  check_mesh(mesh, req);
  return MeshHierarchy{{std::move(mesh)}, {{}}};
}

std::vector<double> initial_porosity(const FlowConfig& c, const coupler::CouplingMesh& mesh) {
  const std::size_t n = mesh.n_triangles();
  const PorosityConfig& ph = c.porosity;
  if (ph.source == "uniform") {
    return std::vector<double>(n, ph.value);
  }
  if (ph.source == "layers") {
    std::vector<double> v(n);
    const int axis = ph.direction == "x" ? 0 : 1;
    for (std::size_t e = 0; e < n; ++e) {
      double x = 0.0;
      for (int i = 0; i < 3; ++i) {
        x += mesh.xy[2 * mesh.triangles[3 * e + i] + axis] / 3.0;
      }
      auto it = std::upper_bound(ph.bounds.begin(), ph.bounds.end(), x);
      std::size_t layer =
          it == ph.bounds.begin() ? 0 : static_cast<std::size_t>(it - ph.bounds.begin()) - 1;
      layer = std::min(layer, ph.values.size() - 1);
      v[e] = ph.values[layer];
    }
    return v;
  }
  // hdf5
  const std::string where = c.case_file.string() + ": flow.porosity.file = " + ph.file.string();
  hid_t file = H5Fopen(ph.file.string().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) {
    throw ConfigError(where + ": cannot open the HDF5 file");
  }
  hid_t ds = H5Dopen2(file, ph.dataset.c_str(), H5P_DEFAULT);
  if (ds < 0) {
    H5Fclose(file);
    throw ConfigError(where + ": no dataset '" + ph.dataset + "' (flow.porosity.dataset)");
  }
  hid_t space = H5Dget_space(ds);
  const hssize_t count = H5Sget_simple_extent_npoints(space);
  std::vector<double> v;
  herr_t status = -1;
  if (count == static_cast<hssize_t>(n)) {
    v.resize(n);
    status = H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  }
  H5Sclose(space);
  H5Dclose(ds);
  H5Fclose(file);
  if (count != static_cast<hssize_t>(n)) {
    throw ConfigError(where + ": dataset '" + ph.dataset + "' has " + std::to_string(count) +
                      " values, the mesh has " + std::to_string(n) + " triangles");
  }
  if (status < 0) {
    throw ConfigError(where + ": cannot read dataset '" + ph.dataset + "' as float64");
  }
  return v;
}

} // namespace flow
