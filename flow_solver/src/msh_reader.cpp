// The project's own reader of gmsh .msh files (MSH 2.2 ASCII, MSH 4.1 ASCII and binary: what
// gmsh writes, and what write_msh writes), so a
// user's mesh file is checked line by line before anything trusts it: gmsh 4.8's own reader
// dereferences what a malformed file promises (a node count larger than the nodes it lists
// crashes it), which no error handling can catch. Every refusal names the file and the line.
//
// The mesh comes out in the order gmsh's API would give it (mesh_builder.cpp's
// extract_current_model, still used for the meshes gmsh generates): triangles by surface
// entity tag, then file order; nodes numbered by first use in the triangles; boundary edges
// by physical tag, then curve entity tag, then file order. tests/unit/flow_msh_reader_test.cpp
// checks both paths give the same mesh on gmsh's own files.
#include "flow/mesh_builder.hpp"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>

namespace flow {

namespace {

struct Element {
  int entity = 0;                   ///< elementary (entity) tag
  int physical = 0;                 ///< MSH 2.2's first tag (0: none)
  int nonlinear_type = 0;           ///< a curve element that is not a 2-node line: its type
  std::int64_t a = 0, b = 0, c = 0; ///< node tags (c unused for a line)
};

class Lines {
public:
  Lines(std::string text, std::string source)
      : text_(std::move(text)), source_(std::move(source)) {}

  /// The next line (without '\n' or '\r'); false at the end.
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) {
      return false;
    }
    const auto end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string::npos ? text_.size() : end;
    line = std::string_view(text_).substr(pos_, stop - pos_);
    if (!line.empty() && line.back() == '\r') {
      line.remove_suffix(1);
    }
    pos_ = stop + 1;
    ++number_;
    return true;
  }
  std::string_view need(const char* what) {
    std::string_view line;
    if (!next(line)) {
      throw MeshError(source_ + ": the file ends where " + std::string(what) + " was expected");
    }
    return line;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw MeshError(source_ + ":" + std::to_string(number_) + ": " + what);
  }
  std::size_t bytes_left() const { return text_.size() - std::min(pos_, text_.size()); }
  /// Binary MSH 4.1: `n` raw bytes at the current position (native little-endian, checked by
  /// the format's endianness word).
  void raw(void* to, std::size_t n, const char* what) {
    if (n > bytes_left()) {
      throw MeshError(source_ + ": the file ends inside " + std::string(what) +
                      " (binary section after line " + std::to_string(number_) + ")");
    }
    if (n == 0) { // an empty block: no pointer to copy to (memcpy of nullptr is undefined)
      return;
    }
    std::memcpy(to, text_.data() + pos_, n);
    pos_ += n;
  }
  template <class T> T value(const char* what) {
    T v;
    raw(&v, sizeof v, what);
    return v;
  }
  /// After a binary section: the newline before its $End line.
  void end_binary() {
    if (pos_ < text_.size() && text_[pos_] == '\n') {
      ++pos_;
    }
  }
  const std::string& source() const { return source_; }

private:
  std::string text_, source_;
  std::size_t pos_ = 0;
  int number_ = 0;
};

/// The whitespace-separated numbers of one line.
class Tokens {
public:
  Tokens(std::string_view line, Lines& lines) : rest_(line), lines_(lines) {}

  bool done() {
    skip();
    return rest_.empty();
  }
  template <class T> T number(const char* what) {
    skip();
    T v{};
    const char* first = rest_.data();
    const char* last = first + rest_.size();
    const auto [ptr, ec] = std::from_chars(first, last, v);
    if (ec != std::errc() || (ptr != last && *ptr != ' ' && *ptr != '\t')) {
      lines_.fail(
          "expected " + std::string(what) + ", got '" +
          std::string(rest_.substr(0, std::min<std::size_t>(rest_.find_first_of(" \t"), 32))) +
          "'");
    }
    rest_.remove_prefix(static_cast<std::size_t>(ptr - first));
    return v;
  }
  std::string_view rest() {
    skip();
    return rest_;
  }

private:
  void skip() {
    while (!rest_.empty() && (rest_.front() == ' ' || rest_.front() == '\t')) {
      rest_.remove_prefix(1);
    }
  }
  std::string_view rest_;
  Lines& lines_;
};

/// A count read from a header, checked against what the rest of the file can hold (a line per
/// item at least), so a forged count allocates nothing.
std::size_t count(Tokens& t, Lines& lines, const char* what) {
  const auto n = t.number<std::int64_t>(what);
  if (n < 0) {
    lines.fail(std::string(what) + " is negative: " + std::to_string(n));
  }
  if (static_cast<std::uint64_t>(n) > lines.bytes_left() / 2 + 1) {
    lines.fail(std::string(what) + " = " + std::to_string(n) + " is more than the rest of the " +
               "file can hold");
  }
  return static_cast<std::size_t>(n);
}

// gmsh element types -> dimension (0 for a point; -1: not a type this reader knows).
int dimension_of(int type) {
  switch (type) {
  case 15:
    return 0;
  case 1:
  case 8:
  case 26:
  case 27:
  case 28:
    return 1;
  case 2:
  case 3:
  case 9:
  case 10:
  case 16:
  case 20:
  case 21:
  case 22:
  case 23:
  case 24:
  case 25:
    return 2;
  case 4:
  case 5:
  case 6:
  case 7:
  case 11:
  case 12:
  case 13:
  case 14:
  case 17:
  case 18:
  case 19:
    return 3;
  default:
    return -1;
  }
}

// Nodes per element of each gmsh element type (binary MSH 4.1 lists them without a line
// break; 0: a type this reader does not know).
std::size_t nodes_of(int type) {
  static constexpr std::size_t n[] = {0, 2, 3,  4,  4,  8, 6,  5,  3,  6,  9,  10, 27, 18, 14,
                                      1, 8, 20, 15, 13, 9, 10, 12, 15, 15, 21, 4,  5,  6};
  return type > 0 && type < static_cast<int>(std::size(n)) ? n[type] : 0;
}

struct Parsed {
  std::map<std::pair<int, int>, std::string> names; ///< (dim, physical tag) -> name
  std::map<int, std::vector<int>> curve_physicals;  ///< MSH 4.1 curve entity -> physical tags
  std::unordered_map<std::int64_t, std::pair<double, double>> nodes;
  std::vector<Element> triangles, lines;
  int version = 0;     ///< 2 or 4
  bool binary = false; ///< MSH 4.1 binary: sizes of 8 bytes, ints of 4
};

void expect_end(Lines& lines, std::string_view end) {
  const std::string_view l = lines.need(std::string(end).c_str());
  if (l != end) {
    lines.fail("expected " + std::string(end) + ", got '" + std::string(l.substr(0, 40)) + "'");
  }
}

void read_format(Lines& lines, Parsed& p) {
  Tokens t(lines.need("the format line"), lines);
  const auto v = t.number<double>("the format version");
  const auto binary = t.number<int>("the file type (0 ASCII, 1 binary)");
  const auto size_t_bytes = t.number<int>("the data size");
  if (binary != 0 && binary != 1) {
    lines.fail("the file type is " + std::to_string(binary) + " (0 ASCII, 1 binary)");
  }
  if (v >= 2.0 && v < 3.0) {
    p.version = 2;
  } else if (v == 4.1) {
    p.version = 4;
  } else {
    lines.fail("MSH format version " + std::to_string(v) +
               ": this reader takes 2.2 and 4.1 (gmsh -format msh41 or msh22 writes them)");
  }
  p.binary = binary == 1;
  if (p.binary && p.version == 2) {
    lines.fail("a binary MSH 2 file: save it as MSH 4.1 or as ASCII (Mesh.MshFileVersion = "
               "4.1, or Mesh.Binary = 0)");
  }
  if (p.binary) {
    if (size_t_bytes != 8) {
      lines.fail("binary data size " + std::to_string(size_t_bytes) + " (this reader takes 8)");
    }
    if (lines.value<std::int32_t>("the endianness word") != 1) {
      lines.fail("a binary .msh file of the other byte order");
    }
    lines.end_binary();
  }
  expect_end(lines, "$EndMeshFormat");
}

void read_names(Lines& lines, Parsed& p) {
  Tokens head(lines.need("the number of physical names"), lines);
  const std::size_t n = count(head, lines, "the number of physical names");
  for (std::size_t i = 0; i < n; ++i) {
    Tokens t(lines.need("a physical name"), lines);
    const int dim = t.number<int>("a dimension");
    const int tag = t.number<int>("a physical tag");
    std::string_view name = t.rest();
    if (name.size() < 2 || name.front() != '"' || name.back() != '"') {
      lines.fail("expected a quoted physical name");
    }
    name = name.substr(1, name.size() - 2);
    if (!p.names.emplace(std::pair{dim, tag}, std::string(name)).second) {
      lines.fail("physical group (" + std::to_string(dim) + ", " + std::to_string(tag) +
                 ") named twice");
    }
  }
  expect_end(lines, "$EndPhysicalNames");
}

void add_node(Lines& lines, Parsed& p, std::int64_t tag, double x, double y) {
  if (!p.nodes.emplace(tag, std::pair{x, y}).second) {
    lines.fail("node " + std::to_string(tag) + " is defined twice");
  }
}

// What the reader keeps of an element, the same for every format: 3-node triangles, 2-node
// boundary lines, and a curved line only to refuse it if a named boundary holds it.
/// The refusal of a 2-D element that is not a 3-node triangle, or empty.
std::string unsupported(int dim, int type) {
  return dim == 2 && type != 2 ? "only 3-node triangles are supported, found gmsh element type " +
                                     std::to_string(type) + " in dimension 2"
                               : std::string();
}
/// Node tags kept: 3 for a triangle, 2 for a line, 0 for anything else.
std::size_t kept_nodes(int dim, int type) {
  return dim == 2 ? 3 : dim == 1 && type == 1 ? 2 : 0;
}
/// `e` with its node tags read: to the triangles or the lines (points and volumes dropped).
void store(Parsed& p, int dim, int type, Element e) {
  if (dim == 1 && type != 1) {
    e.nonlinear_type = type;
  }
  if (dim == 1) {
    p.lines.push_back(e);
  } else if (dim == 2) {
    p.triangles.push_back(e);
  }
}

// The rest of an ASCII element line after its tags: the node tags.
void add_element(Lines& lines, Parsed& p, int dim, int type, Element e, Tokens& t) {
  if (const std::string why = unsupported(dim, type); !why.empty()) {
    lines.fail(why);
  }
  const std::size_t n = kept_nodes(dim, type);
  std::int64_t* v[3] = {&e.a, &e.b, &e.c};
  for (std::size_t k = 0; k < n; ++k) {
    *v[k] = t.number<std::int64_t>("a node tag");
  }
  if (n > 0 && !t.done()) {
    lines.fail("more node tags than a " + std::string(dim == 2 ? "triangle" : "line") + " has");
  }
  store(p, dim, type, e);
}

void read_v2_nodes(Lines& lines, Parsed& p) {
  Tokens head(lines.need("the number of nodes"), lines);
  const std::size_t n = count(head, lines, "the number of nodes");
  p.nodes.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    Tokens t(lines.need("a node"), lines);
    const auto tag = t.number<std::int64_t>("a node tag");
    const auto x = t.number<double>("x"), y = t.number<double>("y");
    (void)t.number<double>("z");
    add_node(lines, p, tag, x, y);
  }
  expect_end(lines, "$EndNodes");
}

void read_v2_elements(Lines& lines, Parsed& p) {
  Tokens head(lines.need("the number of elements"), lines);
  const std::size_t n = count(head, lines, "the number of elements");
  for (std::size_t i = 0; i < n; ++i) {
    Tokens t(lines.need("an element"), lines);
    (void)t.number<std::int64_t>("an element tag");
    const int type = t.number<int>("an element type");
    const int dim = dimension_of(type);
    if (dim < 0) {
      lines.fail("unknown gmsh element type " + std::to_string(type));
    }
    const int ntags = t.number<int>("the number of tags");
    if (ntags < 0 || ntags > 64) {
      lines.fail("the number of tags is " + std::to_string(ntags));
    }
    Element e{};
    for (int k = 0; k < ntags; ++k) {
      const int tag = t.number<int>("a tag");
      if (k == 0) {
        e.physical = tag;
      } else if (k == 1) {
        e.entity = tag;
      }
    }
    add_element(lines, p, dim, type, e, t);
  }
  expect_end(lines, "$EndElements");
}

void read_v4_entities(Lines& lines, Parsed& p) {
  Tokens head(lines.need("the entity counts"), lines);
  std::size_t n[4];
  for (auto& k : n) {
    k = count(head, lines, "an entity count");
  }
  for (int dim = 0; dim < 4; ++dim) {
    for (std::size_t i = 0; i < n[dim]; ++i) {
      Tokens t(lines.need("an entity"), lines);
      const int tag = t.number<int>("an entity tag");
      for (int k = 0; k < (dim == 0 ? 3 : 6); ++k) {
        (void)t.number<double>("a bounding-box coordinate");
      }
      const std::size_t np = count(t, lines, "the number of physical tags");
      std::vector<int> phys;
      for (std::size_t k = 0; k < np; ++k) {
        phys.push_back(t.number<int>("a physical tag"));
      }
      if (dim == 1 && !p.curve_physicals.emplace(tag, std::move(phys)).second) {
        lines.fail("curve " + std::to_string(tag) + " is defined twice");
      }
      // The bounding entities that follow are not needed.
    }
  }
  expect_end(lines, "$EndEntities");
}

void read_v4_nodes(Lines& lines, Parsed& p) {
  Tokens head(lines.need("the node counts"), lines);
  const std::size_t blocks = count(head, lines, "the number of node blocks");
  p.nodes.reserve(count(head, lines, "the number of nodes"));
  for (std::size_t b = 0; b < blocks; ++b) {
    Tokens t(lines.need("a node block"), lines);
    (void)t.number<int>("an entity dimension");
    (void)t.number<int>("an entity tag");
    (void)t.number<int>("the parametric flag");
    const std::size_t n = count(t, lines, "the number of nodes in the block");
    std::vector<std::int64_t> tags(n);
    for (auto& tag : tags) {
      tag = Tokens(lines.need("a node tag"), lines).number<std::int64_t>("a node tag");
    }
    for (const auto tag : tags) {
      Tokens c(lines.need("node coordinates"), lines);
      const auto x = c.number<double>("x"), y = c.number<double>("y");
      (void)c.number<double>("z"); // parametric coordinates may follow
      add_node(lines, p, tag, x, y);
    }
  }
  expect_end(lines, "$EndNodes");
}

void read_v4_elements(Lines& lines, Parsed& p) {
  Tokens head(lines.need("the element counts"), lines);
  const std::size_t blocks = count(head, lines, "the number of element blocks");
  for (std::size_t b = 0; b < blocks; ++b) {
    Tokens t(lines.need("an element block"), lines);
    const int dim = t.number<int>("an entity dimension");
    const int entity = t.number<int>("an entity tag");
    const int type = t.number<int>("an element type");
    const std::size_t n = count(t, lines, "the number of elements in the block");
    if (dimension_of(type) != dim) {
      lines.fail("element type " + std::to_string(type) + " in a block of dimension " +
                 std::to_string(dim));
    }
    for (std::size_t i = 0; i < n; ++i) {
      Tokens e(lines.need("an element"), lines);
      (void)e.number<std::int64_t>("an element tag");
      Element el{};
      el.entity = entity;
      add_element(lines, p, dim, type, el, e);
    }
  }
  expect_end(lines, "$EndElements");
}

// Binary MSH 4.1 sections: the same records as the ASCII ones, as raw values.
// `item_bytes`: the least each counted item takes in the file, so a forged count allocates
// nothing beyond what the file could hold.
std::size_t binary_count(Lines& lines, const char* what, std::size_t item_bytes = 1) {
  const auto n = lines.value<std::uint64_t>(what);
  if (n > lines.bytes_left() / item_bytes) {
    throw MeshError(lines.source() + ": " + what + " = " + std::to_string(n) +
                    " is more than the rest of the file can hold");
  }
  return static_cast<std::size_t>(n);
}

void read_v4_binary_entities(Lines& lines, Parsed& p) {
  std::size_t n[4];
  for (auto& k : n) {
    k = binary_count(lines, "an entity count");
  }
  for (int dim = 0; dim < 4; ++dim) {
    for (std::size_t i = 0; i < n[dim]; ++i) {
      const auto tag = lines.value<std::int32_t>("an entity tag");
      double box[6];
      lines.raw(box, sizeof(double) * (dim == 0 ? 3 : 6), "a bounding box");
      std::vector<int> phys(binary_count(lines, "the number of physical tags", 4));
      for (auto& ph : phys) {
        ph = lines.value<std::int32_t>("a physical tag");
      }
      if (dim > 0) {
        for (std::size_t k = binary_count(lines, "the number of bounding entities"); k > 0; --k) {
          (void)lines.value<std::int32_t>("a bounding entity");
        }
      }
      if (dim == 1 && !p.curve_physicals.emplace(tag, std::move(phys)).second) {
        throw MeshError(lines.source() + ": curve " + std::to_string(tag) + " is defined twice");
      }
    }
  }
  lines.end_binary();
  expect_end(lines, "$EndEntities");
}

void read_v4_binary_nodes(Lines& lines, Parsed& p) {
  const std::size_t blocks = binary_count(lines, "the number of node blocks");
  p.nodes.reserve(binary_count(lines, "the number of nodes", 32));
  (void)lines.value<std::uint64_t>("the smallest node tag");
  (void)lines.value<std::uint64_t>("the largest node tag");
  for (std::size_t b = 0; b < blocks; ++b) {
    const auto dim = lines.value<std::int32_t>("an entity dimension");
    (void)lines.value<std::int32_t>("an entity tag");
    const auto parametric = lines.value<std::int32_t>("the parametric flag");
    const std::size_t n = binary_count(lines, "the number of nodes in the block", 32);
    std::vector<std::uint64_t> tags(n);
    lines.raw(tags.data(), 8 * n, "node tags");
    const std::size_t per = 3 + (parametric ? static_cast<std::size_t>(std::clamp(dim, 0, 3)) : 0);
    std::vector<double> xyz(per);
    for (const auto tag : tags) {
      lines.raw(xyz.data(), sizeof(double) * per, "node coordinates");
      if (tag > static_cast<std::uint64_t>(INT64_MAX)) {
        throw MeshError(lines.source() + ": node tag " + std::to_string(tag) + " out of range");
      }
      if (!p.nodes.emplace(static_cast<std::int64_t>(tag), std::pair{xyz[0], xyz[1]}).second) {
        throw MeshError(lines.source() + ": node " + std::to_string(tag) + " is defined twice");
      }
    }
  }
  lines.end_binary();
  expect_end(lines, "$EndNodes");
}

void read_v4_binary_elements(Lines& lines, Parsed& p) {
  const std::size_t blocks = binary_count(lines, "the number of element blocks");
  (void)binary_count(lines, "the number of elements");
  (void)lines.value<std::uint64_t>("the smallest element tag");
  (void)lines.value<std::uint64_t>("the largest element tag");
  for (std::size_t b = 0; b < blocks; ++b) {
    const auto dim = lines.value<std::int32_t>("an entity dimension");
    const auto entity = lines.value<std::int32_t>("an entity tag");
    const auto type = lines.value<std::int32_t>("an element type");
    const std::size_t per = nodes_of(type);
    const std::size_t n = binary_count(lines, "the number of elements in the block",
                                       8 * (1 + std::max<std::size_t>(per, 1)));
    if (per == 0 || dimension_of(type) != dim) {
      throw MeshError(lines.source() + ": element type " + std::to_string(type) +
                      " in a block of dimension " + std::to_string(dim));
    }
    if (const std::string why = unsupported(dim, type); !why.empty()) {
      throw MeshError(lines.source() + ": " + why);
    }
    const std::size_t kept = kept_nodes(dim, type);
    std::vector<std::uint64_t> record(1 + per); // the element's tag, then its nodes
    for (std::size_t i = 0; i < n; ++i) {
      lines.raw(record.data(), 8 * record.size(), "an element");
      Element e{};
      e.entity = entity;
      std::int64_t* v[3] = {&e.a, &e.b, &e.c};
      for (std::size_t k = 0; k < kept; ++k) {
        if (record[1 + k] > static_cast<std::uint64_t>(INT64_MAX)) {
          throw MeshError(lines.source() + ": node tag out of range in an element");
        }
        *v[k] = static_cast<std::int64_t>(record[1 + k]);
      }
      store(p, dim, type, e);
    }
  }
  lines.end_binary();
  expect_end(lines, "$EndElements");
}

Parsed parse(Lines& lines) {
  Parsed p;
  std::string_view line;
  bool nodes = false, elements = false;
  while (lines.next(line)) {
    if (line.empty()) {
      continue;
    }
    if (line.front() != '$') {
      lines.fail("expected a section ($MeshFormat, $Nodes, ...), got '" +
                 std::string(line.substr(0, 40)) + "'");
    }
    const std::string section(line.substr(1));
    if (p.version == 0 && section != "MeshFormat") {
      lines.fail("not a .msh file: it does not start with $MeshFormat");
    }
    if (section == "MeshFormat") {
      if (p.version != 0) {
        lines.fail("a second $MeshFormat");
      }
      read_format(lines, p);
    } else if (section == "PhysicalNames") {
      read_names(lines, p);
    } else if (section == "Entities" && p.version == 4) {
      p.binary ? read_v4_binary_entities(lines, p) : read_v4_entities(lines, p);
    } else if (section == "Nodes") {
      if (nodes) {
        lines.fail("a second $Nodes section");
      }
      nodes = true;
      p.version == 2 ? read_v2_nodes(lines, p)
      : p.binary     ? read_v4_binary_nodes(lines, p)
                     : read_v4_nodes(lines, p);
    } else if (section == "Elements") {
      if (elements) {
        lines.fail("a second $Elements section");
      }
      elements = true;
      p.version == 2 ? read_v2_elements(lines, p)
      : p.binary     ? read_v4_binary_elements(lines, p)
                     : read_v4_elements(lines, p);
    } else if (p.binary && section != "PhysicalNames") {
      lines.fail("a binary $" + section +
                 " section this reader cannot skip safely: save the "
                 "mesh as ASCII (Mesh.Binary = 0)");
    } else { // $Periodic, $NodeData, comments ...: skipped to their end
      const std::string end = "$End" + section;
      while (true) {
        const std::string_view l = lines.need(end.c_str());
        if (l == end) {
          break;
        }
      }
    }
  }
  if (p.version == 0) {
    throw MeshError(lines.source() + ": an empty file, not a .msh file");
  }
  if (!nodes || !elements) {
    throw MeshError(lines.source() + ": no $" + (nodes ? "Elements" : "Nodes") + " section");
  }
  return p;
}

} // namespace

coupler::CouplingMesh read_msh_text(std::string text, const std::string& source) {
  Lines lines(std::move(text), source);
  Parsed p = parse(lines);
  if (p.triangles.empty()) {
    throw MeshError(source + ": the mesh has no triangles");
  }

  std::stable_sort(p.triangles.begin(), p.triangles.end(),
                   [](const Element& a, const Element& b) { return a.entity < b.entity; });
  coupler::CouplingMesh mesh;
  std::unordered_map<std::int64_t, std::int32_t> index;
  index.reserve(p.triangles.size());
  auto index_of = [&](std::int64_t tag) {
    if (auto it = index.find(tag); it != index.end()) {
      return it->second;
    }
    auto node = p.nodes.find(tag);
    if (node == p.nodes.end()) {
      throw MeshError(source + ": element refers to unknown node " + std::to_string(tag));
    }
    if (mesh.xy.size() / 2 >= static_cast<std::size_t>(INT32_MAX)) {
      throw MeshError(source + ": more nodes than a mesh may have (2^31 - 1)");
    }
    const auto i = static_cast<std::int32_t>(mesh.xy.size() / 2);
    mesh.xy.push_back(node->second.first);
    mesh.xy.push_back(node->second.second);
    index.emplace(tag, i);
    return i;
  };
  mesh.triangles.reserve(3 * p.triangles.size());
  for (const Element& e : p.triangles) {
    const std::int32_t a = index_of(e.a), b = index_of(e.b), c = index_of(e.c);
    const double* pa = &mesh.xy[2 * a];
    const double* pb = &mesh.xy[2 * b];
    const double* pc = &mesh.xy[2 * c];
    const double area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pc[0] - pa[0]) * (pb[1] - pa[1]);
    // gmsh orients plane-surface triangles by the surface normal; CCW in the xy plane here.
    if (area < 0.0) {
      mesh.triangles.insert(mesh.triangles.end(), {a, c, b});
    } else {
      mesh.triangles.insert(mesh.triangles.end(), {a, b, c});
    }
  }

  // Boundary groups: physical curves by tag; each one's curve entities by tag; file order.
  std::map<int, std::vector<const Element*>> groups; // physical tag -> lines
  std::vector<const Element*> by_entity;
  for (const Element& e : p.lines) {
    by_entity.push_back(&e);
  }
  std::stable_sort(by_entity.begin(), by_entity.end(),
                   [](const Element* a, const Element* b) { return a->entity < b->entity; });
  for (const Element* e : by_entity) {
    if (p.version == 2) {
      if (e->physical != 0) {
        groups[e->physical].push_back(e);
      }
    } else if (auto it = p.curve_physicals.find(e->entity); it != p.curve_physicals.end()) {
      for (int phys : it->second) {
        groups[phys].push_back(e);
      }
    }
  }
  for (const auto& [tag, members] : groups) {
    auto named = p.names.find({1, tag});
    const std::string name = named != p.names.end() && !named->second.empty()
                                 ? named->second
                                 : "tag" + std::to_string(tag);
    const auto tag_index = static_cast<std::int32_t>(mesh.tag_names.size());
    mesh.tag_names.push_back(name);
    for (const Element* e : members) {
      if (e->nonlinear_type != 0) {
        throw MeshError(source + ": boundary '" + name +
                        "' holds non-linear line elements (gmsh type " +
                        std::to_string(e->nonlinear_type) + ")");
      }
      auto a = index.find(e->a), b = index.find(e->b);
      if (a == index.end() || b == index.end()) {
        throw MeshError(source + ": boundary '" + name + "' has an edge on node " +
                        std::to_string(a == index.end() ? e->a : e->b) + " that no triangle uses");
      }
      mesh.boundary_edges.push_back(a->second);
      mesh.boundary_edges.push_back(b->second);
      mesh.edge_tags.push_back(tag_index);
    }
  }
  return mesh;
}

coupler::CouplingMesh read_msh(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) {
    throw MeshError(file.string() + ": mesh file not found");
  }
  if (std::filesystem::is_directory(file, ec)) {
    throw MeshError(file.string() + ": is a folder, not a .msh file");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw MeshError(file.string() + ": cannot be read");
  }
  std::ostringstream text;
  text << in.rdbuf();
  return read_msh_text(std::move(text).str(), file.string());
}

} // namespace flow
