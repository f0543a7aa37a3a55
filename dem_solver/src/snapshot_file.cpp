#include "dem/snapshot_file.hpp"

#include "dem/confinement.hpp"

#include <hdf5.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string_view>
#include <utility>

namespace dem {

namespace {

std::string snap_name(int k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d", k);
  return buf;
}

void check(herr_t status, const std::string& what) {
  if (status < 0) {
    throw std::runtime_error("HDF5: " + what + " failed");
  }
}

void write_units(hid_t set, const char* units) {
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, std::strlen(units) + 1);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(set, "units", t, space, H5P_DEFAULT, H5P_DEFAULT);
  check(H5Awrite(attr, t, units), "units");
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(t);
}

// The unit of each dataset of dem.h5 by its name (docs/OUTPUT.md), kept as the attribute
// `units` so h5py and HDFView show it; none for ids, counts and codes.
const char* units_of(std::string_view name) {
  static const std::pair<std::string_view, const char*> kUnits[] = {{"time", "s"},
                                                                    {"position", "m"},
                                                                    {"velocity", "m/s"},
                                                                    {"theta", "rad"},
                                                                    {"omega", "rad/s"},
                                                                    {"radius", "m"},
                                                                    {"mass", "kg"},
                                                                    {"fluid_force", "N"},
                                                                    {"force", "N"},
                                                                    {"fn", "N"},
                                                                    {"ft", "N"},
                                                                    {"point", "m"},
                                                                    {"vertices", "m"},
                                                                    {"area", "m^2"},
                                                                    {"second_moment", "m^4"},
                                                                    {"bounding_radius", "m"},
                                                                    {"r_min", "m"},
                                                                    {"r_max", "m"},
                                                                    {"kinetic", "J"},
                                                                    {"elastic_normal", "J"},
                                                                    {"elastic_tangential", "J"},
                                                                    {"elastic_bond", "J"},
                                                                    {"dissipated_normal", "J"},
                                                                    {"dissipated_tangential", "J"},
                                                                    {"dissipated_rolling", "J"},
                                                                    {"dissipated_local", "J"},
                                                                    {"external_work", "J"},
                                                                    {"removed", "J"},
                                                                    {"balance", "J"}};
  for (const auto& [n, u] : kUnits) {
    if (n == name) {
      return u;
    }
  }
  if (name.starts_with("radial_") || name.starts_with("hoop_")) {
    return "Pa"; // a ring's mean stress, compression positive
  }
  return nullptr;
}

void write_array(hid_t group, const char* name, hid_t type, const void* data, hsize_t n,
                 hsize_t cols = 1) {
  hsize_t dims[2] = {n, cols};
  hid_t space = H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr);
  hid_t set = H5Dcreate2(group, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (set < 0) {
    throw std::runtime_error(std::string("HDF5: cannot create dataset ") + name);
  }
  if (n > 0) {
    check(H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), name);
  }
  if (const char* u = units_of(name)) {
    write_units(set, u);
  }
  H5Dclose(set);
  H5Sclose(space);
}

void write_attribute(hid_t obj, const char* name, hid_t type, const void* value) {
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t attr = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  check(H5Awrite(attr, type, value), name);
  H5Aclose(attr);
  H5Sclose(space);
}

// Appends one value to an extensible 1-D dataset, creating it on first use.
void append(hid_t group, const char* name, double value) {
  hid_t set;
  if (H5Lexists(group, name, H5P_DEFAULT) > 0) {
    set = H5Dopen2(group, name, H5P_DEFAULT);
  } else {
    hsize_t dims = 0, max = H5S_UNLIMITED, chunk = 256;
    hid_t space = H5Screate_simple(1, &dims, &max);
    hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(plist, 1, &chunk);
    set = H5Dcreate2(group, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, plist, H5P_DEFAULT);
    H5Pclose(plist);
    H5Sclose(space);
    if (const char* u = units_of(name)) {
      write_units(set, u);
    }
  }
  hid_t space = H5Dget_space(set);
  hsize_t n;
  H5Sget_simple_extent_dims(space, &n, nullptr);
  H5Sclose(space);
  hsize_t grown = n + 1, one = 1;
  check(H5Dset_extent(set, &grown), name);
  space = H5Dget_space(set);
  H5Sselect_hyperslab(space, H5S_SELECT_SET, &n, nullptr, &one, nullptr);
  hid_t mem = H5Screate_simple(1, &one, nullptr);
  check(H5Dwrite(set, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &value), name);
  H5Sclose(mem);
  H5Sclose(space);
  H5Dclose(set);
}

// /breaks and /removed: every bond break and every removed particle so far, rewritten whole
// at each snapshot (they are small); absent when the case has neither bonds nor removals.
void write_logs(hid_t file, const System& s) {
  auto fresh = [&](const char* name) {
    if (H5Lexists(file, name, H5P_DEFAULT) > 0) {
      H5Ldelete(file, name, H5P_DEFAULT);
    }
    return H5Gcreate2(file, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  };
  if (s.bonds().law.enabled()) {
    const auto& b = s.bonds().breaks;
    const hsize_t m = b.size();
    std::vector<double> t(m), f(m);
    std::vector<std::int64_t> ii(m), jj(m), mode(m);
    for (std::size_t k = 0; k < m; ++k) {
      t[k] = b[k].time;
      f[k] = b[k].force;
      ii[k] = b[k].id_i;
      jj[k] = b[k].id_j;
      mode[k] = static_cast<std::int64_t>(b[k].mode); // 0 tensile, 1 shear
    }
    hid_t g = fresh("breaks");
    write_array(g, "time", H5T_NATIVE_DOUBLE, t.data(), m);
    write_array(g, "id_i", H5T_NATIVE_INT64, ii.data(), m);
    write_array(g, "id_j", H5T_NATIVE_INT64, jj.data(), m);
    write_array(g, "mode", H5T_NATIVE_INT64, mode.data(), m);
    write_array(g, "force", H5T_NATIVE_DOUBLE, f.data(), m);
    const std::int64_t intact = static_cast<std::int64_t>(s.bonds().size());
    write_attribute(g, "n_intact", H5T_NATIVE_INT64, &intact);
    H5Gclose(g);
  }
  if (!s.groups().empty()) { // the boundary groups: members now, travel so far
    hid_t g = fresh("groups");
    for (const BoundaryGroup& grp : s.groups()) {
      hid_t h = H5Gcreate2(g, grp.name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      write_array(h, "ids", H5T_NATIVE_INT64, grp.ids.data(), grp.ids.size());
      write_attribute(h, "travelled", H5T_NATIVE_DOUBLE, &grp.travelled);
      write_attribute(h, "travel", H5T_NATIVE_DOUBLE, &grp.travel);
      H5Gclose(h);
    }
    H5Gclose(g);
  }
  const auto& r = s.removals();
  if (!r.empty()) {
    const hsize_t m = r.size();
    std::vector<double> t(m), mass(m), rad(m);
    std::vector<std::int64_t> id(m), shape(m), reason(m);
    for (std::size_t k = 0; k < m; ++k) {
      t[k] = r[k].time;
      mass[k] = r[k].mass;
      rad[k] = r[k].radius;
      id[k] = r[k].id;
      shape[k] = static_cast<std::int64_t>(r[k].shape);
      reason[k] = static_cast<std::int64_t>(r[k].reason); // 0 sink (produced), 1 left_domain
    }
    hid_t g = fresh("removed");
    write_array(g, "time", H5T_NATIVE_DOUBLE, t.data(), m);
    write_array(g, "id", H5T_NATIVE_INT64, id.data(), m);
    write_array(g, "mass", H5T_NATIVE_DOUBLE, mass.data(), m);
    write_array(g, "radius", H5T_NATIVE_DOUBLE, rad.data(), m);
    write_array(g, "shape", H5T_NATIVE_INT64, shape.data(), m);
    write_array(g, "reason", H5T_NATIVE_INT64, reason.data(), m);
    H5Gclose(g);
  }
}

// shape (0 disc, 1 polygon) and polygon (row of polygons/, -1 for a disc) per particle, and
// the table of the shapes this snapshot uses, compacted so removed grains' shapes are not
// carried along. Every Polygon field is stored as it is in memory (no recomputation from the
// vertices), so a reload gives bitwise the same vertices, mass and inertia. Absent in a disc
// scene, which keeps disc files as they were.
void write_shapes(hid_t g, const Particles& p) {
  const hsize_t n = p.size();
  std::vector<std::int64_t> kind(n), row(n, -1);
  std::vector<std::int64_t> row_of_shape(p.polygons.size(), -1), offset{0};
  std::vector<double> vert, area, second, bound;
  for (std::size_t i = 0; i < n; ++i) {
    kind[i] = static_cast<std::int64_t>(p.shape[i]);
    const auto pid = static_cast<std::size_t>(p.id[i]);
    if (pid >= p.polygon_of_id.size() || p.polygon_of_id[pid] < 0) {
      continue;
    }
    const auto s = static_cast<std::size_t>(p.polygon_of_id[pid]);
    if (row_of_shape[s] < 0) {
      const Polygon& q = p.polygons[s];
      row_of_shape[s] = static_cast<std::int64_t>(area.size());
      for (std::size_t v = 0; v < q.n_vertices(); ++v) {
        vert.push_back(q.vx[v]);
        vert.push_back(q.vy[v]);
      }
      offset.push_back(static_cast<std::int64_t>(vert.size() / 2));
      area.push_back(q.area);
      second.push_back(q.second_moment);
      bound.push_back(q.bounding_radius);
    }
    row[i] = row_of_shape[s];
  }
  write_array(g, "shape", H5T_NATIVE_INT64, kind.data(), n);
  write_array(g, "polygon", H5T_NATIVE_INT64, row.data(), n);
  hid_t t = H5Gcreate2(g, "polygons", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const hsize_t m = area.size();
  write_array(t, "offset", H5T_NATIVE_INT64, offset.data(), m + 1);
  write_array(t, "vertices", H5T_NATIVE_DOUBLE, vert.data(), vert.size() / 2, 2);
  write_array(t, "area", H5T_NATIVE_DOUBLE, area.data(), m);
  write_array(t, "second_moment", H5T_NATIVE_DOUBLE, second.data(), m);
  write_array(t, "bounding_radius", H5T_NATIVE_DOUBLE, bound.data(), m);
  H5Gclose(t);
}

void write_particles(hid_t g, const Particles& p) {
  const hsize_t n = p.size();
  std::vector<double> pos(2 * n), vel(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    pos[2 * i] = p.x[i];
    pos[2 * i + 1] = p.y[i];
    vel[2 * i] = p.vx[i];
    vel[2 * i + 1] = p.vy[i];
  }
  write_array(g, "id", H5T_NATIVE_INT64, p.id.data(), n);
  write_array(g, "position", H5T_NATIVE_DOUBLE, pos.data(), n, 2);
  write_array(g, "velocity", H5T_NATIVE_DOUBLE, vel.data(), n, 2);
  write_array(g, "theta", H5T_NATIVE_DOUBLE, p.theta.data(), n);
  write_array(g, "omega", H5T_NATIVE_DOUBLE, p.omega.data(), n);
  write_array(g, "radius", H5T_NATIVE_DOUBLE, p.radius.data(), n);
  if (p.has_polygons()) {
    write_shapes(g, p);
  }
}

std::vector<double> read_array(hid_t g, const char* name, hid_t type, std::size_t elem,
                               const std::string& where, std::size_t& rows) {
  if (H5Lexists(g, name, H5P_DEFAULT) <= 0) {
    throw std::runtime_error(where + ": no dataset '" + name + "'");
  }
  hid_t set = H5Dopen2(g, name, H5P_DEFAULT);
  hid_t space = H5Dget_space(set);
  hsize_t dims[2] = {0, 1};
  H5Sget_simple_extent_dims(space, dims, nullptr);
  rows = dims[0];
  const std::size_t count = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
  std::vector<double> out(count * elem / sizeof(double) + 1);
  if (count > 0) {
    check(H5Dread(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), where + ":" + name);
  }
  H5Sclose(space);
  H5Dclose(set);
  return out;
}

std::vector<std::int64_t> read_int64(hid_t g, const char* name, const std::string& where) {
  std::size_t rows = 0;
  const auto raw = read_array(g, name, H5T_NATIVE_INT64, sizeof(std::int64_t), where, rows);
  std::vector<std::int64_t> out(rows);
  std::memcpy(out.data(), raw.data(), rows * sizeof(std::int64_t));
  return out;
}

// The inverse of write_shapes: the shape table into `polygons`, each particle's row into `row`.
void read_shapes(hid_t g, const std::string& where, std::size_t n, std::vector<Polygon>& polygons,
                 std::vector<std::int64_t>& row) {
  row = read_int64(g, "polygon", where);
  if (row.size() != n) {
    throw std::runtime_error(where + "/polygon: " + std::to_string(row.size()) + " entries for " +
                             std::to_string(n) + " particles");
  }
  if (H5Lexists(g, "polygons", H5P_DEFAULT) <= 0) {
    throw std::runtime_error(where + ": no group 'polygons' beside dataset 'polygon'");
  }
  hid_t t = H5Gopen2(g, "polygons", H5P_DEFAULT);
  const std::string tw = where + "/polygons";
  std::size_t rows = 0, m = 0, nv = 0;
  std::vector<std::int64_t> offset;
  std::vector<double> vert, area, second, bound;
  try {
    offset = read_int64(t, "offset", tw);
    vert = read_array(t, "vertices", H5T_NATIVE_DOUBLE, sizeof(double), tw, nv);
    area = read_array(t, "area", H5T_NATIVE_DOUBLE, sizeof(double), tw, m);
    second = read_array(t, "second_moment", H5T_NATIVE_DOUBLE, sizeof(double), tw, rows);
    bound = read_array(t, "bounding_radius", H5T_NATIVE_DOUBLE, sizeof(double), tw, rows);
  } catch (...) {
    H5Gclose(t);
    throw;
  }
  H5Gclose(t);
  if (offset.size() != m + 1 || offset.front() != 0 ||
      offset.back() != static_cast<std::int64_t>(nv)) {
    throw std::runtime_error(tw + "/offset: " + std::to_string(offset.size()) +
                             " entries must be the " + std::to_string(m + 1) +
                             " row starts of 'vertices' (" + std::to_string(nv) + " rows)");
  }
  polygons.resize(m);
  for (std::size_t s = 0; s < m; ++s) {
    const auto b = offset[s], e = offset[s + 1];
    if (e - b < 3) {
      throw std::runtime_error(tw + "/offset: shape " + std::to_string(s) + " has " +
                               std::to_string(e - b) + " vertices (need >= 3)");
    }
    Polygon& q = polygons[s];
    for (auto v = b; v < e; ++v) {
      q.vx.push_back(vert[2 * static_cast<std::size_t>(v)]);
      q.vy.push_back(vert[2 * static_cast<std::size_t>(v) + 1]);
    }
    q.area = area[s];
    q.second_moment = second[s];
    q.bounding_radius = bound[s];
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (row[i] >= static_cast<std::int64_t>(m)) {
      throw std::runtime_error(where + "/polygon: entry " + std::to_string(i) + " = " +
                               std::to_string(row[i]) + " but the table has " + std::to_string(m) +
                               " shapes");
    }
  }
}

} // namespace

SnapshotFile::SnapshotFile(const std::filesystem::path& path) : path_(path) {
  file_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file_ < 0) {
    throw std::runtime_error("cannot create " + path.string());
  }
  hid_t g = H5Gcreate2(file_, "snapshots", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(g);
  g = H5Gcreate2(file_, "energy", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(g);
}

SnapshotFile::~SnapshotFile() {
  if (file_ >= 0) {
    H5Fclose(file_);
  }
}

void SnapshotFile::write_state(const Particles& p, double time, std::int64_t step) {
  const std::string name = "snapshots/" + snap_name(n_);
  hid_t g = H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  write_particles(g, p);
  const auto st = static_cast<long long>(step);
  write_attribute(g, "time", H5T_NATIVE_DOUBLE, &time);
  write_attribute(g, "step", H5T_NATIVE_LLONG, &st);
  H5Gclose(g);
  index_.emplace_back(time, p.size());
  ++n_;
  check(H5Fflush(file_, H5F_SCOPE_GLOBAL), "flush");
}

void SnapshotFile::write(const System& s, bool with_contacts) {
  const std::string name = "snapshots/" + snap_name(n_);
  hid_t g = H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  write_particles(g, s.particles());
  const double t = s.time();
  const long long step = s.step_index();
  write_attribute(g, "time", H5T_NATIVE_DOUBLE, &t);
  write_attribute(g, "step", H5T_NATIVE_LLONG, &step);
  if (s.bonds().law.enabled()) { // intact bonds per particle, in storage order
    const Particles& p = s.particles();
    const std::vector<std::size_t> at = p.index_of_ids();
    std::vector<std::int32_t> count(p.size(), 0);
    for (const Bond& b : s.bonds().bonds) {
      for (const std::int64_t id : {b.id_i, b.id_j}) {
        if (static_cast<std::size_t>(id) < at.size() &&
            at[static_cast<std::size_t>(id)] < p.size()) {
          ++count[at[static_cast<std::size_t>(id)]];
        }
      }
    }
    write_array(g, "bonds", H5T_NATIVE_INT32, count.data(), count.size());
  }
  if (!stress_.empty()) { // /stress: one row per snapshot, one column per ring
    const auto rs = ring_stress(s, stress_[0], stress_[1], stress_[2], stress_[3],
                                static_cast<int>(stress_[4]));
    hid_t root = H5Gopen2(file_, "/", H5P_DEFAULT);
    if (H5Lexists(root, "stress", H5P_DEFAULT) <= 0) {
      hid_t sg = H5Gcreate2(root, "stress", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      std::vector<double> lo, hi;
      for (const RingStress& r : rs) {
        lo.push_back(r.r_min);
        hi.push_back(r.r_max);
      }
      write_array(sg, "r_min", H5T_NATIVE_DOUBLE, lo.data(), lo.size());
      write_array(sg, "r_max", H5T_NATIVE_DOUBLE, hi.data(), hi.size());
      H5Gclose(sg);
    }
    hid_t sg = H5Gopen2(root, "stress", H5P_DEFAULT);
    append(sg, "time", t);
    for (std::size_t k = 0; k < rs.size(); ++k) {
      append(sg, ("radial_" + std::to_string(k)).c_str(), rs[k].radial);
      append(sg, ("hoop_" + std::to_string(k)).c_str(), rs[k].hoop);
    }
    H5Gclose(sg);
    H5Gclose(root);
  }
  if (with_contacts) {
    const auto c = s.contacts();
    const hsize_t m = c.size();
    std::vector<std::int64_t> ii(m), jj(m);
    std::vector<double> fn(m), ft(m), pt(2 * m);
    for (std::size_t k = 0; k < m; ++k) {
      ii[k] = c[k].id_i;
      jj[k] = c[k].id_j;
      fn[k] = c[k].fn;
      ft[k] = c[k].ft;
      pt[2 * k] = c[k].px;
      pt[2 * k + 1] = c[k].py;
    }
    hid_t cg = H5Gcreate2(g, "contacts", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    write_array(cg, "id_i", H5T_NATIVE_INT64, ii.data(), m);
    write_array(cg, "id_j", H5T_NATIVE_INT64, jj.data(), m);
    write_array(cg, "fn", H5T_NATIVE_DOUBLE, fn.data(), m);
    write_array(cg, "ft", H5T_NATIVE_DOUBLE, ft.data(), m);
    write_array(cg, "point", H5T_NATIVE_DOUBLE, pt.data(), m, 2);
    H5Gclose(cg);
  }
  H5Gclose(g);

  const EnergyLedger l = s.ledger();
  hid_t e = H5Gopen2(file_, "energy", H5P_DEFAULT);
  append(e, "step", static_cast<double>(step));
  append(e, "time", t);
  append(e, "kinetic", l.kinetic);
  append(e, "elastic_normal", l.elastic_normal);
  append(e, "elastic_tangential", l.elastic_tangential);
  append(e, "dissipated_normal", l.dissipated_normal);
  append(e, "dissipated_tangential", l.dissipated_tangential);
  append(e, "dissipated_rolling", l.dissipated_rolling);
  append(e, "dissipated_local", l.dissipated_local);
  append(e, "external_work", l.external_work);
  append(e, "elastic_bond", l.elastic_bond);
  append(e, "removed", l.removed);
  append(e, "balance", l.balance());
  H5Gclose(e);
  write_logs(file_, s);
  check(H5Fflush(file_, H5F_SCOPE_GLOBAL), "flush");
  index_.emplace_back(t, s.particles().size());
  has_shape_.push_back(s.particles().has_polygons() ? 1 : 0);
  ++n_;
  write_xdmf();
}

void SnapshotFile::add_fluid_force(const std::vector<double>& fx, const std::vector<double>& fy) {
  if (n_ == 0 || fx.size() != fy.size() || fx.size() != index_.back().second) {
    throw std::invalid_argument("SnapshotFile::add_fluid_force: " + std::to_string(fx.size()) +
                                " forces for the last snapshot's particles");
  }
  const std::string name = "snapshots/" + snap_name(n_ - 1);
  hid_t g = H5Gopen2(file_, name.c_str(), H5P_DEFAULT);
  const hsize_t n = fx.size();
  std::vector<double> f(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    f[2 * i] = fx[i];
    f[2 * i + 1] = fy[i];
  }
  write_array(g, "fluid_force", H5T_NATIVE_DOUBLE, f.data(), n, 2);
  H5Gclose(g);
  check(H5Fflush(file_, H5F_SCOPE_GLOBAL), "flush");
}

void SnapshotFile::write_xdmf() const {
  std::filesystem::path x = path_;
  x.replace_extension(".xdmf");
  const std::string tmp = x.string() + ".tmp";
  {
    std::ofstream f(tmp);
    const std::string h5 = path_.filename().string();
    f << "<?xml version=\"1.0\"?>\n<Xdmf Version=\"3.0\">\n<Domain>\n"
      << "<Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (std::size_t k = 0; k < index_.size(); ++k) {
      const std::string g = h5 + ":/snapshots/" + snap_name(static_cast<int>(k));
      const std::size_t n = index_[k].second;
      f.precision(17);
      f << "<Grid Name=\"step\" GridType=\"Uniform\">\n<Time Value=\"" << index_[k].first
        << "\"/>\n<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\"/>\n"
        << "<Geometry GeometryType=\"XY\"><DataItem Dimensions=\"" << n
        << " 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << g
        << "/position</DataItem></Geometry>\n";
      auto attr = [&](const char* name, const char* type, const char* dims, const char* num,
                      int prec) {
        f << "<Attribute Name=\"" << name << "\" AttributeType=\"" << type
          << "\" Center=\"Node\"><DataItem Dimensions=\"" << n << dims << "\" NumberType=\"" << num
          << "\" Precision=\"" << prec << "\" Format=\"HDF\">" << g << "/" << name
          << "</DataItem></Attribute>\n";
      };
      attr("radius", "Scalar", "", "Float", 8);
      attr("velocity", "Vector", " 2", "Float", 8);
      attr("theta", "Scalar", "", "Float", 8);
      attr("omega", "Scalar", "", "Float", 8);
      attr("id", "Scalar", "", "Int", 8);
      if (has_shape_[k]) {
        attr("shape", "Scalar", "", "Int", 8);
      }
      f << "</Grid>\n";
    }
    f << "</Grid>\n</Domain>\n</Xdmf>\n";
  }
  std::filesystem::rename(tmp, x);
}

Particles read_last_snapshot(const std::filesystem::path& path, double density, double thickness) {
  if (!std::filesystem::exists(path)) {
    throw std::runtime_error(path.string() + ": file not found");
  }
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    throw std::runtime_error(path.string() + ": not an HDF5 file");
  }
  // Our own message, not HDF5's diagnostic stack on stderr.
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) {
    throw std::runtime_error(path.string() + ": cannot open as HDF5");
  }
  Particles p;
  try {
    if (H5Lexists(file, "snapshots", H5P_DEFAULT) <= 0) {
      throw std::runtime_error(path.string() + ": no group /snapshots");
    }
    hid_t sg = H5Gopen2(file, "snapshots", H5P_DEFAULT);
    hsize_t count = 0;
    H5Gget_num_objs(sg, &count);
    H5Gclose(sg);
    if (count == 0) {
      throw std::runtime_error(path.string() + ": /snapshots is empty");
    }
    const std::string name = "snapshots/" + snap_name(static_cast<int>(count - 1));
    const std::string where = path.string() + ":/" + name;
    hid_t g = H5Gopen2(file, name.c_str(), H5P_DEFAULT);
    if (g < 0) {
      throw std::runtime_error(where + ": missing");
    }
    std::size_t n = 0, rows = 0;
    auto ids = read_array(g, "id", H5T_NATIVE_INT64, sizeof(std::int64_t), where, n);
    auto pos = read_array(g, "position", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    auto vel = read_array(g, "velocity", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    auto th = read_array(g, "theta", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    auto om = read_array(g, "omega", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    auto rad = read_array(g, "radius", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    // Files written before polygons (or by a disc scene) have no shape datasets: all discs.
    std::vector<std::int64_t> row(n, -1);
    if (H5Lexists(g, "polygon", H5P_DEFAULT) > 0) {
      try {
        read_shapes(g, where, n, p.polygons, row);
      } catch (...) {
        H5Gclose(g);
        throw;
      }
    }
    H5Gclose(g);
    const auto* id64 = reinterpret_cast<const std::int64_t*>(ids.data());
    for (std::size_t i = 0; i < n; ++i) {
      if (id64[i] < 0) {
        throw std::runtime_error(where + "/id: entry " + std::to_string(i) + " = " +
                                 std::to_string(id64[i]) + ": ids must be >= 0");
      }
      if (row[i] >= 0) {
        p.add_polygon(id64[i], static_cast<std::size_t>(row[i]), pos[2 * i], pos[2 * i + 1], th[i],
                      density, thickness, vel[2 * i], vel[2 * i + 1], om[i]);
        continue;
      }
      p.add_disc(id64[i], pos[2 * i], pos[2 * i + 1], rad[i], density, thickness, vel[2 * i],
                 vel[2 * i + 1], om[i]);
      p.theta.back() = th[i];
    }
  } catch (...) {
    H5Fclose(file);
    throw;
  }
  H5Fclose(file);
  return p;
}

void write_packing(const std::filesystem::path& path, const System& system) {
  SnapshotFile f(path);
  f.write(system, false);
}

} // namespace dem
