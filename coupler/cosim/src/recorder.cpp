#include "coupler/cosim/recorder.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace coupler::cosim {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kNameLength = 64;
// The split of transport in /timing and /summary/transport_split (PROTOCOL.md Appendix A).
constexpr std::array<const char*, 7> kSplitNames = {
    "dem_io", "cosim_before", "fluid_outside", "hop_to_dem", "hop_from_dem", "rest", "cosim_after"};
std::array<double, 7> split_of(const WindowTiming& t) {
  return {t.dem_io,       t.cosim_before, t.fluid_outside, t.hop_to_dem,
          t.hop_from_dem, t.rest,         t.cosim_after};
} // fixed-length strings: SWMR cannot write VL data
const double kNaN = std::numeric_limits<double>::quiet_NaN();

hid_t check(hid_t id, const std::string& what) {
  if (id < 0) {
    throw std::runtime_error("HDF5: cannot " + what);
  }
  return id;
}

void check_status(herr_t s, const std::string& what) {
  if (s < 0) {
    throw std::runtime_error("HDF5: cannot " + what);
  }
}

/// A fixed-length, null-padded string type of `n` bytes.
hid_t string_type(std::size_t n) {
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, n);
  H5Tset_strpad(t, H5T_STR_NULLPAD);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

void write_string_attr(hid_t obj, const std::string& name, const std::string& value) {
  const hid_t t = string_type(std::max<std::size_t>(value.size(), 1));
  const hid_t s = H5Screate(H5S_SCALAR);
  const hid_t a = check(H5Acreate2(obj, name.c_str(), t, s, H5P_DEFAULT, H5P_DEFAULT),
                        "create attribute " + name);
  std::string v = value.empty() ? std::string(1, '\0') : value;
  H5Awrite(a, t, v.data());
  H5Aclose(a);
  H5Sclose(s);
  H5Tclose(t);
}

template <class T> void write_scalar_attr(hid_t obj, const std::string& name, hid_t type, T v) {
  const hid_t s = H5Screate(H5S_SCALAR);
  const hid_t a =
      check(H5Acreate2(obj, name.c_str(), type, s, H5P_DEFAULT, H5P_DEFAULT), "attribute " + name);
  H5Awrite(a, type, &v);
  H5Aclose(a);
  H5Sclose(s);
}

/// A fixed-size dataset written once, before SWMR starts.
void write_fixed(hid_t loc, const std::string& name, hid_t mem_type, hid_t file_type,
                 std::vector<hsize_t> dims, const void* data, const char* units = nullptr) {
  const hid_t s = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t d =
      check(H5Dcreate2(loc, name.c_str(), file_type, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
            "create dataset " + name);
  hsize_t n = 1;
  for (auto x : dims) {
    n *= x;
  }
  if (n > 0) {
    check_status(H5Dwrite(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write " + name);
  }
  if (units) {
    write_string_attr(d, "units", units);
  }
  H5Dclose(d);
  H5Sclose(s);
}

// The unit of a check's value and reference (docs/OUTPUT.md "/checks").
const char* check_units(const std::string& check) {
  if (check == "solid_volume" || check == "clamped_solid") {
    return "m^2";
  }
  if (check == "fluid_mass") {
    return "m^3/s";
  }
  if (check == "action_reaction" || check == "boundary_force") {
    return "N";
  }
  if (check == "shadow_pressure") {
    return "Pa";
  }
  if (check == "inventory") {
    return "1"; // grains
  }
  return nullptr; // a check this table does not know yet: no attribute rather than a wrong one
}

std::vector<char> pack_names(const std::vector<std::string>& names) {
  std::vector<char> buf(std::max<std::size_t>(names.size(), 1) * kNameLength, '\0');
  for (std::size_t i = 0; i < names.size(); ++i) {
    std::memcpy(&buf[i * kNameLength], names[i].data(), std::min(names[i].size(), kNameLength));
  }
  return buf;
}

/// A dataset of rows: first dimension unlimited (one row per window), `cols` values per row
/// (0 = a 1-D dataset of scalars).
class RowDataset {
public:
  RowDataset() = default;
  RowDataset(hid_t loc, const std::string& name, hid_t type, hsize_t cols, const void* fill)
      : name_(name), type_(type), cols_(cols) {
    const int rank = cols > 0 ? 2 : 1;
    hsize_t dims[2] = {0, cols}, maxdims[2] = {H5S_UNLIMITED, cols};
    // A long row (>= 16 KiB: a field on a mesh of >= 2048 triangles or nodes) is a chunk of its
    // own (capped at ~1 MiB), so each append is one chunk write, and it bypasses the chunk
    // cache: written when appended, not all at the next H5Fflush. Shorter rows (a participant's
    // figures, a small mesh's fields) share chunks of ~64 KiB: one chunk per window of those
    // cost a B-tree insert each (9 ms at a flush of 227 windows).
    const hsize_t bytes = H5Tget_size(type) * std::max<hsize_t>(cols, 1);
    const bool field = rank == 2 && bytes >= 16384;
    hsize_t chunk[2] = {field ? 1 : std::max<hsize_t>(1, 65536 / bytes),
                        std::max<hsize_t>(1, std::min<hsize_t>(cols, 131072))};
    if (rank == 1) {
      chunk[0] = 1024;
    }
    const hid_t space = H5Screate_simple(rank, dims, maxdims);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, rank, chunk);
    if (fill) {
      H5Pset_fill_value(dcpl, type, fill);
    }
    const hid_t dapl = H5Pcreate(H5P_DATASET_ACCESS);
    if (field) {
      H5Pset_chunk_cache(dapl, 0, 0, 1.0);
    }
    id_ = check(H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, dcpl, dapl),
                "create dataset " + name);
    H5Pclose(dapl);
    H5Pclose(dcpl);
    H5Sclose(space);
  }
  /// Queues row `row` (rows come in order); flush() writes what is queued in one extent and
  /// one hyperslab write instead of one of each per window.
  void append(hsize_t row, const void* data) {
    if (id_ < 0) {
      return;
    }
    if (pending_rows_ == 0) {
      first_pending_ = row;
    } else if (row != first_pending_ + pending_rows_) {
      throw std::logic_error("RowDataset " + name_ + ": row " + std::to_string(row) +
                             " out of order");
    }
    const auto* bytes = static_cast<const unsigned char*>(data);
    pending_.insert(pending_.end(), bytes, bytes + row_bytes());
    ++pending_rows_;
  }
  /// The attribute `units` (docs/OUTPUT.md's Unit column), for h5py and HDFView.
  void set_units(const char* units) {
    if (id_ >= 0 && units) {
      write_string_attr(id_, "units", units);
    }
  }
  void flush() {
    if (id_ < 0 || pending_rows_ == 0) {
      return;
    }
    const int rank = cols_ > 0 ? 2 : 1;
    hsize_t dims[2] = {first_pending_ + pending_rows_, cols_};
    check_status(H5Dset_extent(id_, dims), "extend " + name_);
    const hid_t fspace = H5Dget_space(id_);
    hsize_t start[2] = {first_pending_, 0}, count[2] = {pending_rows_, cols_};
    H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, nullptr, count, nullptr);
    const hid_t mspace = H5Screate_simple(rank, count, nullptr);
    const herr_t st = H5Dwrite(id_, type_, mspace, fspace, H5P_DEFAULT, pending_.data());
    H5Sclose(mspace);
    H5Sclose(fspace);
    check_status(st, "write " + name_);
    pending_.clear();
    pending_rows_ = 0;
  }
  void close() {
    if (id_ >= 0) {
      H5Dclose(id_);
    }
    id_ = -1;
  }

private:
  std::size_t row_bytes() const { return H5Tget_size(type_) * std::max<hsize_t>(cols_, 1); }

  std::string name_;
  hid_t id_ = -1;
  hid_t type_ = -1;
  hsize_t cols_ = 0;
  std::vector<unsigned char> pending_; ///< queued rows, in the memory type's bytes
  hsize_t first_pending_ = 0, pending_rows_ = 0;
};

/// Named figures of one participant: a (K x kMaxFields) table and the names of its columns,
/// which are learned from the messages and written into the preallocated names dataset.
struct FieldTable {
  hid_t names_id = -1;
  RowDataset values;
  std::vector<std::string> names;
};

} // namespace

struct Recorder::Impl {
  hid_t file = -1;
  RowDataset index, time, porosity, pressure, flux, shadow_pressure, shadow_flux, fluid_solved;
  RowDataset t_wall, t_dem, t_fluid, t_map, t_transport, t_handoff, t_wait;
  std::array<RowDataset, 7> t_split; // kSplitNames order
  hid_t summary_counts = -1, summary_seconds = -1, summary_shares = -1, summary_split = -1,
        summary_dem_path = -1, summary_memory = -1;
  std::vector<std::string> participant_names; // summary_memory's columns
  struct CheckSets {
    RowDataset value, reference, rel_error, status, value_xy, reference_xy;
  };
  std::map<std::string, CheckSets> checks;
  std::map<std::string, FieldTable> fields;
  std::vector<std::string> warnings;
};

Recorder::Recorder(const fs::path& h5_file, const CouplingMesh& mesh, const RunInfo& info,
                   const ConservationChecks& checks, bool shadow)
    : h5_file_(h5_file), xdmf_file_(fs::path(h5_file).replace_extension(".xdmf")),
      n_nodes_(mesh.n_nodes()), n_triangles_(mesh.n_triangles()), n_tags_(mesh.n_tags()),
      shadow_(shadow), impl_(std::make_unique<Impl>()) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); // errors become exceptions with our own text
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  // SWMR needs the latest format; it is also what keeps a killed file readable.
  H5Pset_libver_bounds(fapl, H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  impl_->file = H5Fcreate(h5_file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  check(impl_->file, "create " + h5_file.string());
  const hid_t f = impl_->file;

  write_string_attr(f, "case_name", info.case_name);
  write_string_attr(f, "case_file", info.case_file);
  write_string_attr(f, "run_id", info.run_id);
  write_scalar_attr(f, "windows", H5T_NATIVE_INT64, info.windows);
  write_scalar_attr(f, "exchange_every", H5T_NATIVE_INT64, info.exchange_every);
  write_string_attr(f, "scheme", info.scheme);
  write_string_attr(f, "endpoint", info.endpoint);
  write_string_attr(f, "security", info.curve ? "curve" : "none");
  write_scalar_attr(f, "protocol_version", H5T_NATIVE_INT64, std::int64_t{1});

  // 1. The mesh, as the fluid participant published it.
  const hid_t g_mesh = check(H5Gcreate2(f, "mesh", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "mesh");
  const hsize_t nn = n_nodes_, nt = n_triangles_, ne = mesh.edge_tags.size(), ntag = n_tags_;
  write_fixed(g_mesh, "xy", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nn, 2}, mesh.xy.data(), "m");
  write_fixed(g_mesh, "triangles", H5T_NATIVE_INT32, H5T_STD_I32LE, {nt, 3}, mesh.triangles.data());
  write_fixed(g_mesh, "boundary_edges", H5T_NATIVE_INT32, H5T_STD_I32LE, {ne, 2},
              mesh.boundary_edges.data());
  write_fixed(g_mesh, "edge_tags", H5T_NATIVE_INT32, H5T_STD_I32LE, {ne}, mesh.edge_tags.data());
  const auto areas = mesh.triangle_areas();
  write_fixed(g_mesh, "areas", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nt}, areas.data(), "m^2");
  {
    const hid_t st = string_type(kNameLength);
    const auto buf = pack_names(mesh.tag_names);
    write_fixed(g_mesh, "tag_names", st, st, {ntag}, buf.data());
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(mesh.hash()));
    const hid_t ht = string_type(16);
    const hid_t s = H5Screate(H5S_SCALAR);
    const hid_t d = H5Dcreate2(g_mesh, "hash", ht, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(d, ht, H5S_ALL, H5S_ALL, H5P_DEFAULT, hex);
    H5Dclose(d);
    H5Sclose(s);
    H5Tclose(ht);
    H5Tclose(st);
  }
  H5Gclose(g_mesh);

  // 2. Per-window fields.
  const hid_t g_win =
      check(H5Gcreate2(f, "windows", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "windows");
  const std::int64_t minus_one = -1;
  auto& m = *impl_;
  m.index = RowDataset(g_win, "index", H5T_NATIVE_INT64, 0, &minus_one);
  m.time = RowDataset(g_win, "time", H5T_NATIVE_DOUBLE, 0, &kNaN);
  m.porosity = RowDataset(g_win, "porosity", H5T_NATIVE_DOUBLE, nt, &kNaN);
  m.pressure = RowDataset(g_win, "pressure", H5T_NATIVE_DOUBLE, nn, &kNaN);
  m.flux = RowDataset(g_win, "flux", H5T_NATIVE_DOUBLE, ntag, &kNaN);
  if (shadow) {
    m.shadow_pressure = RowDataset(g_win, "shadow_pressure", H5T_NATIVE_DOUBLE, nn, &kNaN);
    m.shadow_flux = RowDataset(g_win, "shadow_flux", H5T_NATIVE_DOUBLE, ntag, &kNaN);
  }
  const int minus_one_int = -1;
  m.fluid_solved = RowDataset(g_win, "fluid_solved", H5T_NATIVE_INT, 0, &minus_one_int);
  m.time.set_units("s");
  m.porosity.set_units("1");
  for (RowDataset* d : {&m.pressure, &m.shadow_pressure}) {
    d->set_units("Pa");
  }
  for (RowDataset* d : {&m.flux, &m.shadow_flux}) {
    d->set_units("m^3/s"); // thickness included, out of the domain > 0
  }
  H5Gclose(g_win);

  // 2b. Cost of coupling: seconds per window, and the run's totals (written at the end into
  //     datasets made now, since SWMR allows no new objects later).
  const hid_t g_time =
      check(H5Gcreate2(f, "timing", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "timing");
  write_string_attr(g_time, "meaning",
                    "seconds per exchange window k (POROSITY(k) taken to POROSITY(k+1) arrived): "
                    "wall; dem, fluid, map = the participants' own compute; transport = the rest "
                    "(staggered) or the sum of its parts (pipelined, beside the DEM); handoff, "
                    "wait = the DEM's hand-over and its wait for a force (pipelined)");
  m.t_wall = RowDataset(g_time, "wall", H5T_NATIVE_DOUBLE, 0, &kNaN);
  m.t_dem = RowDataset(g_time, "dem", H5T_NATIVE_DOUBLE, 0, &kNaN);
  m.t_fluid = RowDataset(g_time, "fluid", H5T_NATIVE_DOUBLE, 0, &kNaN);
  m.t_map = RowDataset(g_time, "map", H5T_NATIVE_DOUBLE, 0, &kNaN);
  m.t_transport = RowDataset(g_time, "transport", H5T_NATIVE_DOUBLE, 0, &kNaN);
  m.t_handoff = RowDataset(g_time, "handoff", H5T_NATIVE_DOUBLE, 0, &kNaN);
  m.t_wait = RowDataset(g_time, "wait", H5T_NATIVE_DOUBLE, 0, &kNaN);
  for (std::size_t i = 0; i < kSplitNames.size(); ++i) {
    m.t_split[i] = RowDataset(g_time, kSplitNames[i], H5T_NATIVE_DOUBLE, 0, &kNaN);
    m.t_split[i].set_units("s");
  }
  for (RowDataset* d :
       {&m.t_wall, &m.t_dem, &m.t_fluid, &m.t_map, &m.t_transport, &m.t_handoff, &m.t_wait}) {
    d->set_units("s");
  }
  H5Gclose(g_time);
  const hid_t g_sum =
      check(H5Gcreate2(f, "summary", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "summary");
  write_string_attr(g_sum, "counts", "fluid_solves, fluid_skipped, timed_windows");
  write_string_attr(g_sum, "columns", "wall, dem, fluid, map, transport");
  const auto fixed_nan = [&](const char* name, hid_t type, hsize_t n, const void* fill) {
    const hid_t sp = H5Screate_simple(1, &n, nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_fill_value(dcpl, type, fill);
    H5Pset_fill_time(dcpl, H5D_FILL_TIME_ALLOC);
    const hid_t d = check(H5Dcreate2(g_sum, name, type, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                          std::string("create summary/") + name);
    H5Pclose(dcpl);
    H5Sclose(sp);
    return d;
  };
  const std::int64_t minus_one_i64 = -1;
  m.summary_counts = fixed_nan("counts", H5T_NATIVE_INT64, 3, &minus_one_i64);
  m.summary_seconds = fixed_nan("seconds", H5T_NATIVE_DOUBLE, 5, &kNaN);
  write_string_attr(m.summary_seconds, "units", "s");
  m.summary_shares = fixed_nan("shares", H5T_NATIVE_DOUBLE, 5, &kNaN);
  write_string_attr(m.summary_shares, "units", "1");
  m.summary_split = fixed_nan("transport_split", H5T_NATIVE_DOUBLE, kSplitNames.size(), &kNaN);
  write_string_attr(m.summary_split, "units", "s");
  {
    std::string cols;
    for (const char* n : kSplitNames) {
      cols += std::string(cols.empty() ? "" : ", ") + n;
    }
    write_string_attr(m.summary_split, "columns", cols);
  }
  m.summary_dem_path = fixed_nan("dem_path", H5T_NATIVE_DOUBLE, 3, &kNaN);
  write_string_attr(m.summary_dem_path, "units", "s");
  write_string_attr(m.summary_dem_path, "columns", "dem, handoff, wait");
  {
    std::string cols;
    for (const auto& p : info.participants) {
      m.participant_names.push_back(p.name);
      cols += (cols.empty() ? "" : ", ") + p.name;
    }
    m.summary_memory = fixed_nan("peak_memory", H5T_NATIVE_DOUBLE,
                                 std::max<hsize_t>(1, m.participant_names.size()), &kNaN);
    write_string_attr(m.summary_memory, "columns", cols);
    write_string_attr(m.summary_memory, "units", "MiB");
  }
  H5Gclose(g_sum);

  // 3. The conservation checks: one group per check.
  const hid_t g_chk =
      check(H5Gcreate2(f, "checks", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "checks");
  write_string_attr(g_chk, "status_codes", "0 ok, 1 warn, 2 fail, -1 n/a, -2 off");
  const int na = -1;
  for (const auto& name : ConservationChecks::check_names()) {
    const hid_t g = H5Gcreate2(g_chk, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    write_scalar_attr(g, "tolerance", H5T_NATIVE_DOUBLE, checks.setting(name).tolerance);
    write_string_attr(g, "action", to_string(checks.setting(name).action));
    auto& c = m.checks[name];
    c.value = RowDataset(g, "value", H5T_NATIVE_DOUBLE, 0, &kNaN);
    c.reference = RowDataset(g, "reference", H5T_NATIVE_DOUBLE, 0, &kNaN);
    c.rel_error = RowDataset(g, "rel_error", H5T_NATIVE_DOUBLE, 0, &kNaN);
    c.status = RowDataset(g, "status", H5T_NATIVE_INT, 0, &na);
    if (name == "action_reaction" || name == "boundary_force") {
      c.value_xy = RowDataset(g, "value_xy", H5T_NATIVE_DOUBLE, 2, &kNaN);
      c.reference_xy = RowDataset(g, "reference_xy", H5T_NATIVE_DOUBLE, 2, &kNaN);
      c.value_xy.set_units("N");
      c.reference_xy.set_units("N");
    }
    const char* unit = check_units(name);
    c.value.set_units(unit);
    c.reference.set_units(unit);
    c.rel_error.set_units("1");
    H5Gclose(g);
  }
  H5Gclose(g_chk);

  // 4. Participants and the figures they send (totals.*, stats.*).
  const hid_t g_par =
      check(H5Gcreate2(f, "participants", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "participants");
  for (const auto& p : info.participants) {
    const hid_t g = H5Gcreate2(g_par, p.name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    write_string_attr(g, "role", p.role);
    write_string_attr(g, "program", p.program);
    write_scalar_attr(g, "pid", H5T_NATIVE_INT64, p.pid);
    write_string_attr(g, "capabilities", p.capabilities);
    auto& t = m.fields[p.name];
    const hid_t st = string_type(kNameLength);
    const hsize_t dims[1] = {kMaxFields};
    const hid_t s = H5Screate_simple(1, dims, nullptr);
    t.names_id = check(H5Dcreate2(g, "field_names", st, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                       "create field_names");
    H5Sclose(s);
    H5Tclose(st);
    t.values = RowDataset(g, "fields", H5T_NATIVE_DOUBLE, kMaxFields, &kNaN);
    H5Gclose(g);
  }
  H5Gclose(g_par);

  check_status(H5Fstart_swmr_write(f), "start SWMR writing on " + h5_file.string());
  check_status(H5Fflush(f, H5F_SCOPE_GLOBAL), "flush " + h5_file.string());
  write_xdmf();
}

Recorder::~Recorder() {
  try {
    close();
  } catch (...) {
  }
}

void Recorder::close() {
  if (!impl_ || impl_->file < 0) {
    return;
  }
  flush(); // nothing queued is lost when the run ends, however it ends
  auto& m = *impl_;
  for (auto* d : {&m.index, &m.time, &m.porosity, &m.pressure, &m.flux, &m.shadow_pressure,
                  &m.shadow_flux, &m.fluid_solved, &m.t_wall, &m.t_dem, &m.t_fluid, &m.t_map,
                  &m.t_transport, &m.t_handoff, &m.t_wait}) {
    d->close();
  }
  for (auto& d : m.t_split) {
    d.close();
  }
  for (hid_t* d : {&m.summary_counts, &m.summary_seconds, &m.summary_shares, &m.summary_split,
                   &m.summary_dem_path, &m.summary_memory}) {
    if (*d >= 0) {
      H5Dclose(*d);
      *d = -1;
    }
  }
  for (auto& [n, c] : m.checks) {
    for (auto* d :
         {&c.value, &c.reference, &c.rel_error, &c.status, &c.value_xy, &c.reference_xy}) {
      d->close();
    }
  }
  for (auto& [n, t] : m.fields) {
    t.values.close();
    if (t.names_id >= 0) {
      H5Dclose(t.names_id);
    }
    t.names_id = -1;
  }
  const hid_t f = m.file;
  m.file = -1;
  H5Fflush(f, H5F_SCOPE_GLOBAL);
  check_status(H5Fclose(f), "close " + h5_file_.string());
  write_xdmf(); // every row, whatever the throttle in record() left out
}

std::vector<std::string> Recorder::take_warnings() {
  std::vector<std::string> w;
  w.swap(impl_->warnings);
  return w;
}

void Recorder::record(const WindowRecord& w) {
  auto& m = *impl_;
  if (m.file < 0) {
    throw std::logic_error("Recorder::record after close");
  }
  if (!w.porosity) {
    throw std::invalid_argument("Recorder::record without porosity");
  }
  const hsize_t row = times_.size();
  const auto nan_row = [](std::size_t n) { return std::vector<double>(n, kNaN); };

  m.time.append(row, &w.time);
  m.porosity.append(row, w.porosity->porosity.data());
  const auto blank_p = nan_row(n_nodes_), blank_q = nan_row(n_tags_);
  m.pressure.append(row, w.pressure ? w.pressure->pressure.data() : blank_p.data());
  m.flux.append(row, w.pressure ? w.pressure->flux.data() : blank_q.data());
  if (shadow_) {
    m.shadow_pressure.append(row, w.shadow ? w.shadow->pressure.data() : blank_p.data());
    m.shadow_flux.append(row, w.shadow ? w.shadow->flux.data() : blank_q.data());
  }
  m.fluid_solved.append(row, &w.fluid_solved);
  if (w.checks) {
    for (const auto& r : *w.checks) {
      auto it = m.checks.find(r.name);
      if (it == m.checks.end()) {
        continue;
      }
      auto& c = it->second;
      const int code = status_code(r.status);
      c.value.append(row, &r.value);
      c.reference.append(row, &r.reference);
      c.rel_error.append(row, &r.rel_error);
      c.status.append(row, &code);
      if (r.name == "action_reaction" || r.name == "boundary_force") {
        const bool have = r.status != CheckStatus::NotAvailable && r.status != CheckStatus::Off;
        const std::array<double, 2> none{kNaN, kNaN};
        c.value_xy.append(row, have ? r.value_xy.data() : none.data());
        c.reference_xy.append(row, have ? r.reference_xy.data() : none.data());
      }
    }
  }
  for (auto& [participant, table] : m.fields) {
    std::vector<double> values(kMaxFields, kNaN);
    const auto it = w.fields.find(participant);
    if (it != w.fields.end()) {
      bool new_names = false;
      for (const auto& [key, v] : it->second) {
        auto pos = std::find(table.names.begin(), table.names.end(), key);
        if (pos == table.names.end()) {
          if (table.names.size() == kMaxFields) {
            m.warnings.push_back("coupling.h5: participant '" + participant + "' sent more than " +
                                 std::to_string(kMaxFields) + " figures; '" + key +
                                 "' is not recorded");
            continue;
          }
          table.names.push_back(key);
          pos = table.names.end() - 1;
          new_names = true;
        }
        values[static_cast<std::size_t>(pos - table.names.begin())] = v;
      }
      if (new_names) {
        const hid_t st = string_type(kNameLength);
        auto buf = pack_names(table.names);
        buf.resize(kMaxFields * kNameLength, '\0');
        check_status(H5Dwrite(table.names_id, st, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()),
                     "write field_names");
        H5Tclose(st);
      }
    }
    table.values.append(row, values.data());
  }
  m.index.append(row, &w.window);
  times_.push_back(w.time);
  has_pressure_.push_back(w.pressure != nullptr);
  if (flush_interval_ <= 0.0) {
    flush();
  } else {
    // The per-triangle and per-node rows are most of the bytes: written each window (a chunk
    // each), so the flush at the interval is the small datasets' and never stalls a window by
    // tens of ms (214 windows of a 2,258-triangle mesh took 29 ms in one flush).
    for (auto* d : {&m.porosity, &m.pressure, &m.shadow_pressure}) {
      d->flush();
    }
    flush_if_due();
  }
}

void Recorder::flush_if_due() {
  if (!impl_ || impl_->file < 0 || flushed_rows_ == times_.size()) {
    return;
  }
  if (never_flushed_ || std::chrono::steady_clock::now() - flush_time_ >=
                            std::chrono::duration<double>(flush_interval_)) {
    flush();
  }
}

void Recorder::flush() {
  auto& m = *impl_;
  if (m.file < 0) {
    return;
  }
  flush_time_ = std::chrono::steady_clock::now();
  never_flushed_ = false;
  if (flushed_rows_ == times_.size() && timing_flushed_ == timing_rows_) {
    return;
  }
  for (auto* d : {&m.time, &m.porosity, &m.pressure, &m.flux, &m.shadow_pressure, &m.shadow_flux,
                  &m.fluid_solved, &m.t_wall, &m.t_dem, &m.t_fluid, &m.t_map, &m.t_transport,
                  &m.t_handoff, &m.t_wait}) {
    d->flush();
  }
  for (auto& d : m.t_split) {
    d.flush();
  }
  for (auto& [n, c] : m.checks) {
    for (auto* d :
         {&c.value, &c.reference, &c.rel_error, &c.status, &c.value_xy, &c.reference_xy}) {
      d->flush();
    }
  }
  for (auto& [n, t] : m.fields) {
    t.values.flush();
  }
  // The index goes last: its length is the number of completed windows, even after a kill.
  m.index.flush();
  check_status(H5Fflush(m.file, H5F_SCOPE_GLOBAL), "flush " + h5_file_.string());
  flushed_rows_ = times_.size();
  timing_flushed_ = timing_rows_;
  // The XDMF grows by a grid per row and is rewritten whole: after every row that is quadratic
  // in the windows (most of cosim's time at exchange_every = 1). At most twice a second, and
  // no sooner than 50 rewrites' time after the last (a long run's file is MBs: its rewrites
  // stay within 2 % of cosim's time), and at close(), keeps a live view current without that.
  const auto since_xdmf = flush_time_ - xdmf_time_;
  if (!xdmf_written_ ||
      (since_xdmf >= std::chrono::milliseconds(500) && since_xdmf >= 50 * xdmf_seconds_)) {
    const auto t0 = std::chrono::steady_clock::now();
    write_xdmf();
    xdmf_seconds_ = std::chrono::steady_clock::now() - t0;
    xdmf_time_ = flush_time_;
    xdmf_written_ = true;
  }
}

void Recorder::record_timing(std::int64_t window, const WindowTiming& t) {
  auto& m = *impl_;
  if (m.file < 0) {
    throw std::logic_error("Recorder::record_timing after close");
  }
  const hsize_t row = static_cast<hsize_t>(window);
  m.t_wall.append(row, &t.wall);
  m.t_dem.append(row, &t.dem);
  m.t_fluid.append(row, &t.fluid);
  m.t_map.append(row, &t.map);
  m.t_transport.append(row, &t.transport);
  m.t_handoff.append(row, &t.handoff);
  m.t_wait.append(row, &t.wait);
  const auto split = split_of(t);
  for (std::size_t i = 0; i < split.size(); ++i) {
    m.t_split[i].append(row, &split[i]);
  }
  ++timing_rows_;
  if (flush_interval_ <= 0.0) {
    flush();
  }
}

void Recorder::write_summary(const RunSummary& s) {
  auto& m = *impl_;
  if (m.file < 0) {
    throw std::logic_error("Recorder::write_summary after close");
  }
  flush();
  const std::int64_t counts[3] = {s.fluid_solves, s.fluid_skipped, s.timed_windows};
  const double secs[5] = {s.seconds.wall, s.seconds.dem, s.seconds.fluid, s.seconds.map,
                          s.seconds.transport};
  double shares[5];
  for (int i = 0; i < 5; ++i) {
    shares[i] = s.seconds.wall > 0.0 ? secs[i] / s.seconds.wall : kNaN;
  }
  check_status(H5Dwrite(m.summary_counts, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, counts),
               "write summary/counts");
  check_status(H5Dwrite(m.summary_seconds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, secs),
               "write summary/seconds");
  check_status(H5Dwrite(m.summary_shares, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, shares),
               "write summary/shares");
  const auto split = split_of(s.seconds);
  check_status(
      H5Dwrite(m.summary_split, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, split.data()),
      "write summary/transport_split");
  const double path[3] = {s.seconds.dem, s.seconds.handoff, s.seconds.wait};
  check_status(H5Dwrite(m.summary_dem_path, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, path),
               "write summary/dem_path");
  check_status(H5Fflush(m.file, H5F_SCOPE_GLOBAL), "flush " + h5_file_.string());
}

void Recorder::write_peak_memory(const std::map<std::string, double>& mib) {
  auto& m = *impl_;
  if (m.file < 0) {
    throw std::logic_error("Recorder::write_peak_memory after close");
  }
  std::vector<double> row(std::max<std::size_t>(1, m.participant_names.size()), kNaN);
  for (std::size_t i = 0; i < m.participant_names.size(); ++i) {
    if (auto it = mib.find(m.participant_names[i]); it != mib.end()) {
      row[i] = it->second;
    }
  }
  check_status(
      H5Dwrite(m.summary_memory, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, row.data()),
      "write summary/peak_memory");
}

void Recorder::write_xdmf() const {
  const std::string h5 = h5_file_.filename().string();
  const std::size_t rows = flushed_rows_; // only rows the file holds
  std::ostringstream x;
  x.precision(17);
  x << "<?xml version=\"1.0\" ?>\n"
    << "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<Xdmf Version=\"3.0\">\n  <Domain>\n"
    << "    <Grid Name=\"coupling\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  const auto slab = [&](const std::string& dataset, std::size_t row, std::size_t cols) {
    std::ostringstream s;
    s << "        <DataItem ItemType=\"HyperSlab\" Dimensions=\"1 " << cols
      << "\" Type=\"HyperSlab\">\n"
      << "          <DataItem Dimensions=\"3 2\" Format=\"XML\">" << row << " 0 1 1 1 " << cols
      << "</DataItem>\n"
      << "          <DataItem Dimensions=\"" << rows << " " << cols
      << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5 << ":" << dataset
      << "</DataItem>\n"
      << "        </DataItem>\n";
    return s.str();
  };
  for (std::size_t r = 0; r < rows; ++r) {
    x << "      <Grid Name=\"window_" << r << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << times_[r] << "\"/>\n"
      << "        <Topology TopologyType=\"Triangle\" NumberOfElements=\"" << n_triangles_
      << "\">\n"
      << "          <DataItem Dimensions=\"" << n_triangles_
      << " 3\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">" << h5
      << ":/mesh/triangles</DataItem>\n"
      << "        </Topology>\n"
      << "        <Geometry GeometryType=\"XY\">\n"
      << "          <DataItem Dimensions=\"" << n_nodes_
      << " 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5
      << ":/mesh/xy</DataItem>\n"
      << "        </Geometry>\n"
      << "        <Attribute Name=\"porosity\" AttributeType=\"Scalar\" Center=\"Cell\">\n"
      << slab("/windows/porosity", r, n_triangles_) << "        </Attribute>\n";
    if (has_pressure_[r]) {
      x << "        <Attribute Name=\"pressure\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        << slab("/windows/pressure", r, n_nodes_) << "        </Attribute>\n";
      if (shadow_) {
        x << "        <Attribute Name=\"shadow_pressure\" AttributeType=\"Scalar\" "
             "Center=\"Node\">\n"
          << slab("/windows/shadow_pressure", r, n_nodes_) << "        </Attribute>\n";
      }
    }
    x << "      </Grid>\n";
  }
  x << "    </Grid>\n  </Domain>\n</Xdmf>\n";

  // Readers see the old file or the new one, never half of one.
  const fs::path tmp = fs::path(xdmf_file_).concat(".tmp");
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << x.str();
    out.flush();
    if (!out) {
      throw std::runtime_error("cannot write " + tmp.string());
    }
  }
  fs::rename(tmp, xdmf_file_);
}

} // namespace coupler::cosim
