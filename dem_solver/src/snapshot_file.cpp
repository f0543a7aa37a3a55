#include "dem/snapshot_file.hpp"

#include <hdf5.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace dem {

namespace {

std::string snap_name(int k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d", k);
  return buf;
}

void check(herr_t status, const std::string& what) {
  if (status < 0)
    throw std::runtime_error("HDF5: " + what + " failed");
}

void write_array(hid_t group, const char* name, hid_t type, const void* data, hsize_t n,
                 hsize_t cols = 1) {
  hsize_t dims[2] = {n, cols};
  hid_t space = H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr);
  hid_t set = H5Dcreate2(group, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (set < 0)
    throw std::runtime_error(std::string("HDF5: cannot create dataset ") + name);
  if (n > 0)
    check(H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), name);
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
    if (H5Lexists(file, name, H5P_DEFAULT) > 0)
      H5Ldelete(file, name, H5P_DEFAULT);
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
}

std::vector<double> read_array(hid_t g, const char* name, hid_t type, std::size_t elem,
                               const std::string& where, std::size_t& rows) {
  if (H5Lexists(g, name, H5P_DEFAULT) <= 0)
    throw std::runtime_error(where + ": no dataset '" + name + "'");
  hid_t set = H5Dopen2(g, name, H5P_DEFAULT);
  hid_t space = H5Dget_space(set);
  hsize_t dims[2] = {0, 1};
  H5Sget_simple_extent_dims(space, dims, nullptr);
  rows = dims[0];
  const std::size_t count = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
  std::vector<double> out(count * elem / sizeof(double) + 1);
  if (count > 0)
    check(H5Dread(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), where + ":" + name);
  H5Sclose(space);
  H5Dclose(set);
  return out;
}

} // namespace

SnapshotFile::SnapshotFile(const std::filesystem::path& path) : path_(path) {
  file_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file_ < 0)
    throw std::runtime_error("cannot create " + path.string());
  hid_t g = H5Gcreate2(file_, "snapshots", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(g);
  g = H5Gcreate2(file_, "energy", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(g);
}

SnapshotFile::~SnapshotFile() {
  if (file_ >= 0)
    H5Fclose(file_);
}

void SnapshotFile::write(const System& s, bool with_contacts) {
  const std::string name = "snapshots/" + snap_name(n_);
  hid_t g = H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  write_particles(g, s.particles());
  const double t = s.time();
  const long long step = s.step_index();
  write_attribute(g, "time", H5T_NATIVE_DOUBLE, &t);
  write_attribute(g, "step", H5T_NATIVE_LLONG, &step);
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
  ++n_;
  write_xdmf();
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
      f << "</Grid>\n";
    }
    f << "</Grid>\n</Domain>\n</Xdmf>\n";
  }
  std::filesystem::rename(tmp, x);
}

Particles read_last_snapshot(const std::filesystem::path& path, double density, double thickness) {
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0)
    throw std::runtime_error(path.string() + ": cannot open as HDF5");
  Particles p;
  try {
    if (H5Lexists(file, "snapshots", H5P_DEFAULT) <= 0)
      throw std::runtime_error(path.string() + ": no group /snapshots");
    hid_t sg = H5Gopen2(file, "snapshots", H5P_DEFAULT);
    hsize_t count = 0;
    H5Gget_num_objs(sg, &count);
    H5Gclose(sg);
    if (count == 0)
      throw std::runtime_error(path.string() + ": /snapshots is empty");
    const std::string name = "snapshots/" + snap_name(static_cast<int>(count - 1));
    const std::string where = path.string() + ":/" + name;
    hid_t g = H5Gopen2(file, name.c_str(), H5P_DEFAULT);
    if (g < 0)
      throw std::runtime_error(where + ": missing");
    std::size_t n = 0, rows = 0;
    auto ids = read_array(g, "id", H5T_NATIVE_INT64, sizeof(std::int64_t), where, n);
    auto pos = read_array(g, "position", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    auto vel = read_array(g, "velocity", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    auto th = read_array(g, "theta", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    auto om = read_array(g, "omega", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    auto rad = read_array(g, "radius", H5T_NATIVE_DOUBLE, sizeof(double), where, rows);
    H5Gclose(g);
    const auto* id64 = reinterpret_cast<const std::int64_t*>(ids.data());
    for (std::size_t i = 0; i < n; ++i) {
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
