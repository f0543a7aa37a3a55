#include "dem/checkpoint.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <type_traits>
#include <unistd.h>

namespace dem {
namespace {

constexpr char kMagic[] = "SANDCOSIM-DEM-CHECKPOINT";
constexpr std::uint32_t kVersion = 1;

// Named arrays of trivially copyable values: name, element size, count, bytes.
class Writer {
public:
  template <class T> void put(const std::string& name, const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    raw(name, sizeof(T), v.size(), v.data());
  }
  template <class T> void put1(const std::string& name, const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    raw(name, sizeof(T), 1, &v);
  }
  void str(const std::string& name, const std::string& s) { raw(name, 1, s.size(), s.data()); }
  const std::string& bytes() const { return out_; }

private:
  void raw(const std::string& name, std::size_t elem, std::size_t n, const void* data) {
    const auto len = static_cast<std::uint32_t>(name.size());
    const auto e = static_cast<std::uint32_t>(elem);
    const auto count = static_cast<std::uint64_t>(n);
    out_.append(reinterpret_cast<const char*>(&len), sizeof len);
    out_.append(name);
    out_.append(reinterpret_cast<const char*>(&e), sizeof e);
    out_.append(reinterpret_cast<const char*>(&count), sizeof count);
    out_.append(static_cast<const char*>(data), elem * n);
  }
  std::string out_;
};

class Reader {
public:
  Reader(std::string bytes, std::string where) : in_(std::move(bytes)), where_(std::move(where)) {
    while (at_ < in_.size()) {
      const auto len = take<std::uint32_t>();
      need(len);
      std::string name = in_.substr(at_, len);
      at_ += len;
      const auto elem = take<std::uint32_t>();
      const auto count = take<std::uint64_t>();
      need(elem * count);
      records_[name] = {elem, count, at_};
      at_ += elem * count;
    }
  }
  template <class T> std::vector<T> get(const std::string& name) const {
    const Record& r = find(name, sizeof(T));
    std::vector<T> v(r.count);
    if (r.count) {
      std::memcpy(v.data(), in_.data() + r.offset, r.count * sizeof(T));
    }
    return v;
  }
  template <class T> T get1(const std::string& name) const {
    const std::vector<T> v = get<T>(name);
    if (v.size() != 1) {
      throw std::runtime_error(where_ + ": record '" + name + "' is not one value");
    }
    return v[0];
  }
  std::string str(const std::string& name) const {
    const Record& r = find(name, 1);
    return in_.substr(r.offset, r.count);
  }
  bool has(const std::string& name) const { return records_.count(name) > 0; }
  const std::string& where() const { return where_; }
  std::vector<std::string> names_with(const std::string& prefix) const {
    std::vector<std::string> out;
    for (const auto& [n, r] : records_) {
      if (n.rfind(prefix, 0) == 0) {
        out.push_back(n);
      }
    }
    return out;
  }

private:
  struct Record {
    std::uint64_t elem, count, offset;
  };
  template <class T> T take() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, in_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  void need(std::uint64_t n) const {
    if (at_ + n > in_.size()) {
      throw std::runtime_error(where_ + ": truncated checkpoint (a record runs past the end)");
    }
  }
  const Record& find(const std::string& name, std::size_t elem) const {
    const auto it = records_.find(name);
    if (it == records_.end()) {
      throw std::runtime_error(where_ + ": checkpoint has no record '" + name + "'");
    }
    if (it->second.elem != elem) {
      throw std::runtime_error(where_ + ": record '" + name + "' has elements of " +
                               std::to_string(it->second.elem) + " bytes, expected " +
                               std::to_string(elem));
    }
    return it->second;
  }
  std::string in_, where_;
  std::size_t at_ = 0;
  std::map<std::string, Record> records_;
};

// Structs written field by field (no padding bytes in the file).
template <class S, class F> std::vector<F> column(const std::vector<S>& v, F S::*field) {
  std::vector<F> out;
  out.reserve(v.size());
  for (const S& s : v) {
    out.push_back(s.*field);
  }
  return out;
}

void put_history(Writer& w, const std::string& name,
                 const std::vector<NeighborList::HistoryRecord>& h) {
  w.put(name + ".key", column(h, &NeighborList::HistoryRecord::key));
  w.put(name + ".shear", column(h, &NeighborList::HistoryRecord::shear));
  w.put(name + ".dn", column(h, &NeighborList::HistoryRecord::dn));
  w.put(name + ".dt", column(h, &NeighborList::HistoryRecord::dt));
  w.put(name + ".roll", column(h, &NeighborList::HistoryRecord::roll));
}

std::vector<NeighborList::HistoryRecord> get_history(const Reader& r, const std::string& name) {
  const auto key = r.get<std::uint64_t>(name + ".key");
  const auto shear = r.get<double>(name + ".shear"), dn = r.get<double>(name + ".dn"),
             dt = r.get<double>(name + ".dt");
  // `.roll` (the last rolling torques) came after format 1's first files: absent means none.
  const auto roll =
      r.has(name + ".roll") ? r.get<double>(name + ".roll") : std::vector<double>(key.size(), 0.0);
  for (const auto* column : {&shear, &dn, &dt, &roll}) {
    if (column->size() != key.size()) {
      throw std::runtime_error(r.where() + ": the records of '" + name + "' differ in length");
    }
  }
  std::vector<NeighborList::HistoryRecord> h(key.size());
  for (std::size_t k = 0; k < h.size(); ++k) {
    h[k] = {key[k], shear[k], dn[k], dt[k], roll[k]};
  }
  return h;
}

// The particles' double arrays, by name.
struct NamedArray {
  const char* name;
  std::vector<double> Particles::*field;
};
const NamedArray kParticleArrays[] = {{"x", &Particles::x},
                                      {"y", &Particles::y},
                                      {"vx", &Particles::vx},
                                      {"vy", &Particles::vy},
                                      {"theta", &Particles::theta},
                                      {"omega", &Particles::omega},
                                      {"fx", &Particles::fx},
                                      {"fy", &Particles::fy},
                                      {"torque", &Particles::torque},
                                      {"radius", &Particles::radius},
                                      {"mass", &Particles::mass},
                                      {"inv_mass", &Particles::inv_mass},
                                      {"inv_inertia", &Particles::inv_inertia},
                                      {"fx_ext", &Particles::fx_ext},
                                      {"fy_ext", &Particles::fy_ext}};

// Every array of a Particles, its shapes included, under `prefix` (records "p.*" and
// "polygon.*" of a checkpoint have no prefix).
void put_particles(Writer& w, const std::string& prefix, const Particles& p) {
  w.put(prefix + "p.id", p.id);
  w.put(prefix + "p.shape", p.shape);
  for (const NamedArray& a : kParticleArrays) {
    w.put(prefix + "p." + a.name, p.*a.field);
  }
  w.put(prefix + "p.polygon_of_id", p.polygon_of_id);
  w.put(prefix + "p.group_of_id", p.group_of_id);
  w.put1(prefix + "p.n_polygons", static_cast<std::uint64_t>(p.polygons.size()));
  for (std::size_t k = 0; k < p.polygons.size(); ++k) {
    const Polygon& g = p.polygons[k];
    const std::string n = prefix + "polygon." + std::to_string(k);
    w.put(n + ".vx", g.vx);
    w.put(n + ".vy", g.vy);
    w.put(n + ".props", std::vector<double>{g.area, g.second_moment, g.bounding_radius});
  }
}

Particles get_particles(const Reader& r, const std::string& prefix) {
  Particles p;
  p.id = r.get<std::int64_t>(prefix + "p.id");
  p.shape = r.get<ShapeKind>(prefix + "p.shape");
  for (const NamedArray& a : kParticleArrays) {
    p.*a.field = r.get<double>(prefix + "p." + a.name);
  }
  p.polygon_of_id = r.get<std::int32_t>(prefix + "p.polygon_of_id");
  p.group_of_id = r.get<std::int32_t>(prefix + "p.group_of_id");
  const auto n_poly = r.get1<std::uint64_t>(prefix + "p.n_polygons");
  p.polygons.resize(n_poly);
  for (std::size_t k = 0; k < n_poly; ++k) {
    Polygon& g = p.polygons[k];
    const std::string n = prefix + "polygon." + std::to_string(k);
    g.vx = r.get<double>(n + ".vx");
    g.vy = r.get<double>(n + ".vy");
    const auto props = r.get<double>(n + ".props");
    if (props.size() != 3) {
      throw std::runtime_error(r.where() + ": record '" + n + ".props' is not 3 values");
    }
    g.area = props[0];
    g.second_moment = props[1];
    g.bounding_radius = props[2];
  }
  return p;
}

void put_walls(Writer& w, const std::string& prefix, const std::vector<Wall>& walls) {
  w.put(prefix + "wall.kind", column(walls, &Wall::kind));
  w.put(prefix + "wall.x0", column(walls, &Wall::x0));
  w.put(prefix + "wall.y0", column(walls, &Wall::y0));
  w.put(prefix + "wall.x1", column(walls, &Wall::x1));
  w.put(prefix + "wall.y1", column(walls, &Wall::y1));
}

std::vector<Wall> get_walls(const Reader& r, const std::string& prefix) {
  const auto kind = r.get<Wall::Kind>(prefix + "wall.kind");
  const auto x0 = r.get<double>(prefix + "wall.x0"), y0 = r.get<double>(prefix + "wall.y0"),
             x1 = r.get<double>(prefix + "wall.x1"), y1 = r.get<double>(prefix + "wall.y1");
  if (x0.size() != kind.size() || y0.size() != kind.size() || x1.size() != kind.size() ||
      y1.size() != kind.size()) {
    throw std::runtime_error(r.where() + ": the records of '" + prefix + "wall' differ in length");
  }
  std::vector<Wall> walls(kind.size());
  for (std::size_t k = 0; k < kind.size(); ++k) {
    walls[k].kind = kind[k];
    walls[k].x0 = x0[k];
    walls[k].y0 = y0[k];
    walls[k].x1 = x1[k];
    walls[k].y1 = y1[k];
  }
  return walls;
}

// The records of a file written by write_records. Throws std::runtime_error naming the file
// and what is wrong (missing, another kind of file or format version, truncated).
Reader read_records(const std::filesystem::path& path, const char* magic, std::size_t magic_size,
                    std::uint32_t version, const char* what) {
  const std::string where = path.string();
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    throw std::runtime_error(where + ": no such " + what + " file");
  }
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::size_t head = magic_size + sizeof version;
  if (bytes.size() < head || std::memcmp(bytes.data(), magic, magic_size) != 0) {
    throw std::runtime_error(where + ": not a dem_solver " + what);
  }
  std::uint32_t v = 0;
  std::memcpy(&v, bytes.data() + magic_size, sizeof v);
  if (v != version) {
    throw std::runtime_error(where + ": " + what + " format " + std::to_string(v) +
                             ", this dem_solver reads format " + std::to_string(version));
  }
  return Reader(bytes.substr(head), where);
}

void put_support(Writer& w, const std::string& prefix, const ReleasedSupport& s) {
  w.put(prefix + "support.ids", s.ids);
  w.put(prefix + "support.fx", s.fx);
  w.put(prefix + "support.fy", s.fy);
  w.put1(prefix + "support.release_time", s.release_time);
}

ReleasedSupport get_support(const Reader& r, const std::string& prefix) {
  ReleasedSupport s;
  s.ids = r.get<std::int64_t>(prefix + "support.ids");
  s.fx = r.get<double>(prefix + "support.fx");
  s.fy = r.get<double>(prefix + "support.fy");
  s.release_time = r.get1<double>(prefix + "support.release_time");
  return s;
}

// A group's force, direction, ramp and travel from v[0..7] (the order both files write).
void take_motion(BoundaryGroup& g, const std::vector<double>& v) {
  g.force_x = v[0];
  g.force_y = v[1];
  g.dir_x = v[2];
  g.dir_y = v[3];
  g.radial_force = v[4];
  g.ramp_time = v[5];
  g.travel = v[6];
  g.travelled = v[7];
}

// A file of named records: the magic, the format version, then the records (atomically: a
// temporary file renamed).
void write_records(const std::filesystem::path& path, const char* magic, std::size_t magic_size,
                   std::uint32_t version, const Writer& w, const char* what) {
  const std::filesystem::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) {
      throw std::runtime_error(std::string("cannot write ") + what + " " + tmp.string());
    }
    f.write(magic, static_cast<std::streamsize>(magic_size));
    f.write(reinterpret_cast<const char*>(&version), sizeof version);
    f.write(w.bytes().data(), static_cast<std::streamsize>(w.bytes().size()));
    if (!f.flush()) {
      throw std::runtime_error(std::string("cannot write ") + what + " " + tmp.string() +
                               " (disk full?)");
    }
  }
  std::filesystem::rename(tmp, path);
}

} // namespace

void write_checkpoint(const std::filesystem::path& path, const System& s,
                      const std::map<std::string, double>& extra) {
  const RunState st = s.state();
  Writer w;
  put_particles(w, "", st.particles);
  put_walls(w, "", st.walls);
  put_history(w, "history.pair", st.pair_history);
  put_history(w, "history.wall", st.wall_history);
  w.put("bond.id_i", column(st.bonds, &Bond::id_i));
  w.put("bond.id_j", column(st.bonds, &Bond::id_j));
  w.put("bond.rest_length", column(st.bonds, &Bond::rest_length));
  w.put("bond.rest_angle", column(st.bonds, &Bond::rest_angle));
  w.put("bond.shear", column(st.bonds, &Bond::shear));
  w.put("break.time", column(st.breaks, &BondBreak::time));
  w.put("break.id_i", column(st.breaks, &BondBreak::id_i));
  w.put("break.id_j", column(st.breaks, &BondBreak::id_j));
  w.put("break.mode", column(st.breaks, &BondBreak::mode));
  w.put("break.force", column(st.breaks, &BondBreak::force));
  w.put1("groups.n", static_cast<std::uint64_t>(st.groups.size()));
  for (std::size_t k = 0; k < st.groups.size(); ++k) {
    const BoundaryGroup& g = st.groups[k];
    const std::string n = "group." + std::to_string(k);
    w.str(n + ".name", g.name);
    w.put(n + ".ids", g.ids);
    w.put(n + ".values",
          std::vector<double>{g.force_x, g.force_y, g.dir_x, g.dir_y, g.radial_force, g.ramp_time,
                              g.travel, g.travelled, g.region.angle_min, g.region.angle_max});
  }
  put_support(w, "", st.support);
  w.put("removal.time", column(st.removals, &Removal::time));
  w.put("removal.id", column(st.removals, &Removal::id));
  w.put("removal.mass", column(st.removals, &Removal::mass));
  w.put("removal.radius", column(st.removals, &Removal::radius));
  w.put("removal.shape", column(st.removals, &Removal::shape));
  w.put("removal.reason", column(st.removals, &Removal::reason));
  const EnergyLedger& l = st.ledger;
  w.put("ledger",
        std::vector<double>{l.kinetic, l.elastic_normal, l.elastic_tangential, l.dissipated_normal,
                            l.dissipated_tangential, l.dissipated_rolling, l.dissipated_local,
                            l.external_work, l.initial, l.elastic_bond, l.removed});
  w.put1("time", st.time);
  w.put1("dt", st.dt);
  w.put1("step", st.step);
  w.put1("n_initial", st.n_initial);
  w.put1("initial_mass", st.initial_mass);
  for (const auto& [k, v] : extra) {
    w.put1("extra." + k, v);
  }

  write_records(path, kMagic, sizeof kMagic, kVersion, w, "checkpoint");
}

void read_checkpoint(const std::filesystem::path& path, RunState& st,
                     std::map<std::string, double>& extra) {
  const Reader r = read_records(path, kMagic, sizeof kMagic, kVersion, "checkpoint");
  const std::string& where = r.where();
  st.particles = get_particles(r, "");
  st.walls = get_walls(r, "");
  st.pair_history = get_history(r, "history.pair");
  st.wall_history = get_history(r, "history.wall");
  {
    const auto i = r.get<std::int64_t>("bond.id_i"), j = r.get<std::int64_t>("bond.id_j");
    const auto len = r.get<double>("bond.rest_length"), ang = r.get<double>("bond.rest_angle"),
               sh = r.get<double>("bond.shear");
    st.bonds.resize(i.size());
    for (std::size_t k = 0; k < i.size(); ++k) {
      st.bonds[k] = Bond{i[k], j[k], 0, 0, len[k], ang[k], sh[k]};
    }
  }
  {
    const auto t = r.get<double>("break.time"), f2 = r.get<double>("break.force");
    const auto i = r.get<std::int64_t>("break.id_i"), j = r.get<std::int64_t>("break.id_j");
    const auto m = r.get<BreakMode>("break.mode");
    st.breaks.resize(t.size());
    for (std::size_t k = 0; k < t.size(); ++k) {
      st.breaks[k] = BondBreak{t[k], i[k], j[k], m[k], f2[k]};
    }
  }
  const auto n_groups = r.get1<std::uint64_t>("groups.n");
  st.groups.resize(n_groups);
  for (std::size_t k = 0; k < n_groups; ++k) {
    BoundaryGroup& g = st.groups[k];
    const std::string n = "group." + std::to_string(k);
    g.name = r.str(n + ".name");
    g.ids = r.get<std::int64_t>(n + ".ids");
    const auto v = r.get<double>(n + ".values");
    if (v.size() != 10) {
      throw std::runtime_error(where + ": record '" + n + ".values' has " +
                               std::to_string(v.size()) + " values, expected 10");
    }
    take_motion(g, v);
    g.region.angle_min = v[8];
    g.region.angle_max = v[9];
  }
  st.support = get_support(r, "");
  {
    const auto t = r.get<double>("removal.time"), m = r.get<double>("removal.mass"),
               rad = r.get<double>("removal.radius");
    const auto id = r.get<std::int64_t>("removal.id");
    const auto shape = r.get<ShapeKind>("removal.shape");
    const auto why = r.get<RemovalReason>("removal.reason");
    st.removals.resize(t.size());
    for (std::size_t k = 0; k < t.size(); ++k) {
      st.removals[k] = Removal{t[k], id[k], m[k], rad[k], shape[k], why[k]};
    }
  }
  const auto l = r.get<double>("ledger");
  if (l.size() != 11) {
    throw std::runtime_error(where + ": record 'ledger' has " + std::to_string(l.size()) +
                             " values, expected 11");
  }
  st.ledger = EnergyLedger{l[0], l[1], l[2], l[3], l[4], l[5], l[6], l[7], l[8], l[9], l[10]};
  st.time = r.get1<double>("time");
  st.dt = r.get1<double>("dt");
  st.step = r.get1<std::int64_t>("step");
  st.n_initial = r.get1<std::uint64_t>("n_initial");
  st.initial_mass = r.get1<double>("initial_mass");
  extra.clear();
  for (const std::string& n : r.names_with("extra.")) {
    extra[n.substr(6)] = r.get1<double>(n);
  }
}

namespace {

constexpr char kSceneMagic[] = "SANDCOSIM-DEM-SCENE";
constexpr std::uint32_t kSceneVersion = 1;

// Every field of a group (a checkpoint's groups are set up; a scene's go to add_group).
void put_groups(Writer& w, const std::string& prefix, const std::vector<BoundaryGroup>& groups) {
  w.put1(prefix + "groups.n", static_cast<std::uint64_t>(groups.size()));
  for (std::size_t k = 0; k < groups.size(); ++k) {
    const BoundaryGroup& g = groups[k];
    const Region& r = g.region;
    const std::string n = prefix + "group." + std::to_string(k);
    w.str(n + ".name", g.name);
    w.put(n + ".ids", g.ids);
    w.put(n + ".flags", std::vector<std::uint8_t>{static_cast<std::uint8_t>(g.by_region),
                                                  static_cast<std::uint8_t>(r.kind)});
    w.put(n + ".values",
          std::vector<double>{g.force_x, g.force_y, g.dir_x, g.dir_y, g.radial_force, g.ramp_time,
                              g.travel, g.travelled, r.xmin, r.xmax, r.ymin, r.ymax, r.cx, r.cy,
                              r.r_min, r.r_max, r.angle_min, r.angle_max});
  }
}

std::vector<BoundaryGroup> get_groups(const Reader& r, const std::string& prefix) {
  std::vector<BoundaryGroup> groups(r.get1<std::uint64_t>(prefix + "groups.n"));
  for (std::size_t k = 0; k < groups.size(); ++k) {
    BoundaryGroup& g = groups[k];
    const std::string n = prefix + "group." + std::to_string(k);
    g.name = r.str(n + ".name");
    g.ids = r.get<std::int64_t>(n + ".ids");
    const auto f = r.get<std::uint8_t>(n + ".flags");
    const auto v = r.get<double>(n + ".values");
    if (f.size() != 2 || v.size() != 18) {
      throw std::runtime_error(r.where() + ": records of '" + n + "' have the wrong length");
    }
    g.by_region = f[0] != 0;
    g.region.kind = static_cast<Region::Kind>(f[1]);
    take_motion(g, v);
    g.region.xmin = v[8];
    g.region.xmax = v[9];
    g.region.ymin = v[10];
    g.region.ymax = v[11];
    g.region.cx = v[12];
    g.region.cy = v[13];
    g.region.r_min = v[14];
    g.region.r_max = v[15];
    g.region.angle_min = v[16];
    g.region.angle_max = v[17];
  }
  return groups;
}

} // namespace

void write_scene(const std::filesystem::path& path, const std::string& key,
                 const BuiltScene& scene) {
  Writer w;
  w.str("key", key);
  const PackingResult& pk = scene.packing;
  put_particles(w, "packing.", pk.particles);
  put_walls(w, "packing.", pk.walls);
  w.put1("packing.steps", pk.steps);
  w.put("packing.figures", std::vector<double>{pk.kinetic_per_particle, pk.solid_fraction});
  w.put1("confined", static_cast<std::uint8_t>(scene.confined.has_value()));
  if (scene.confined) {
    const ConfinedState& c = *scene.confined;
    put_particles(w, "confined.", c.particles);
    put_walls(w, "confined.", c.walls);
    put_groups(w, "confined.", c.groups);
    put_support(w, "confined.", c.support);
    put_history(w, "confined.history", c.history);
    w.put("confined.figures",
          std::vector<double>{c.boundary_radius, c.arc_force, c.outer_wall_force, c.kinetic,
                              c.elastic, c.largest_overlap});
    w.put("confined.counts", std::vector<std::int64_t>{c.steps, c.overlap_id_i, c.overlap_id_j});
    std::vector<double> rings;
    for (const RingStress& q : c.stress) {
      rings.insert(rings.end(),
                   {q.r_min, q.r_max, q.radial, q.hoop, q.shear, static_cast<double>(q.grains)});
    }
    w.put("confined.stress", rings);
  }
  write_records(path, kSceneMagic, sizeof kSceneMagic, kSceneVersion, w, "scene");
}

std::optional<BuiltScene> read_scene(const std::filesystem::path& path, const std::string& key) {
  if (!std::filesystem::exists(path)) {
    return std::nullopt;
  }
  const Reader r = read_records(path, kSceneMagic, sizeof kSceneMagic, kSceneVersion, "scene");
  if (r.str("key") != key) {
    return std::nullopt; // another scene under the same name (a hash collision)
  }
  BuiltScene scene;
  PackingResult& pk = scene.packing;
  pk.particles = get_particles(r, "packing.");
  pk.walls = get_walls(r, "packing.");
  pk.steps = r.get1<std::int64_t>("packing.steps");
  const auto pf = r.get<double>("packing.figures");
  if (pf.size() != 2) {
    throw std::runtime_error(r.where() + ": record 'packing.figures' is not 2 values");
  }
  pk.kinetic_per_particle = pf[0];
  pk.solid_fraction = pf[1];
  if (r.get1<std::uint8_t>("confined") != 0) {
    ConfinedState& c = scene.confined.emplace();
    c.particles = get_particles(r, "confined.");
    c.walls = get_walls(r, "confined.");
    c.groups = get_groups(r, "confined.");
    c.support = get_support(r, "confined.");
    c.history = get_history(r, "confined.history");
    const auto f = r.get<double>("confined.figures");
    const auto n = r.get<std::int64_t>("confined.counts");
    const auto rings = r.get<double>("confined.stress");
    if (f.size() != 6 || n.size() != 3 || rings.size() % 6 != 0) {
      throw std::runtime_error(r.where() + ": the loaded state's figures have the wrong length");
    }
    c.boundary_radius = f[0];
    c.arc_force = f[1];
    c.outer_wall_force = f[2];
    c.kinetic = f[3];
    c.elastic = f[4];
    c.largest_overlap = f[5];
    c.steps = n[0];
    c.overlap_id_i = n[1];
    c.overlap_id_j = n[2];
    for (std::size_t k = 0; k < rings.size(); k += 6) {
      RingStress q;
      q.r_min = rings[k];
      q.r_max = rings[k + 1];
      q.radial = rings[k + 2];
      q.hoop = rings[k + 3];
      q.shear = rings[k + 4];
      q.grains = static_cast<std::size_t>(rings[k + 5]);
      c.stress.push_back(q);
    }
  }
  return scene;
}

} // namespace dem
