#include "coupler/case_file.hpp"

#include "case_schema.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>

#include <toml++/toml.h>

namespace coupler {

using detail::describe;
using detail::format_float;
using detail::format_number;
using detail::KeySpec;
using detail::noun;
using detail::quote;
using detail::Schema;
using detail::Section;

namespace {

std::string format_what(const std::string& file, int line, const std::string& key,
                        const std::string& message) {
  std::string out = file + ":" + std::to_string(line) + ": ";
  if (!key.empty()) {
    out += "key '" + key + "': ";
  }
  return out + message;
}

std::string join_key(const std::string& prefix, const std::string& rest) {
  if (prefix.empty()) {
    return rest;
  }
  if (rest.empty()) {
    return prefix;
  }
  return prefix + "." + rest;
}

int line_of(const toml::node& n) {
  return static_cast<int>(n.source().begin.line);
}

struct Problem {
  std::string code, message;
};

bool in_choices(const KeySpec& spec, const toml::node& v) {
  if (!spec.number_choices) {
    return true;
  }
  for (const auto& c : *spec.number_choices) {
    if (auto i = v.as_integer()) {
      if (c.is_integer ? c.i == i->get() : c.d == static_cast<double>(i->get())) {
        return true;
      }
    } else if (auto d = v.as_floating_point()) {
      if (c.d == d->get()) {
        return true;
      }
    }
  }
  return false;
}

bool below(const detail::Number& bound, const toml::node& v, bool exclusive) {
  // v < bound (or v <= bound when exclusive), comparing integers exactly.
  if (auto i = v.as_integer(); i && bound.is_integer) {
    return exclusive ? i->get() <= bound.i : i->get() < bound.i;
  }
  const double x =
      v.as_integer() ? static_cast<double>(v.as_integer()->get()) : v.as_floating_point()->get();
  return exclusive ? x <= bound.d : x < bound.d;
}

bool above(const detail::Number& bound, const toml::node& v, bool exclusive) {
  if (auto i = v.as_integer(); i && bound.is_integer) {
    return exclusive ? i->get() >= bound.i : i->get() > bound.i;
  }
  const double x =
      v.as_integer() ? static_cast<double>(v.as_integer()->get()) : v.as_floating_point()->get();
  return exclusive ? x >= bound.d : x > bound.d;
}

std::optional<Problem> scalar_problem(const KeySpec& spec, const std::string& type,
                                      const toml::node& v, const std::string& index = "") {
  const std::string at = index.empty() ? "" : " at index " + index;
  const std::string got = ", got " + describe(v) + at;
  std::string type_noun = noun(spec.type, spec.length);
  if ((type == "integer" || type == "float") && v.is_string() &&
      std::find(spec.also.begin(), spec.also.end(), std::string(v.as_string()->get())) !=
          spec.also.end()) {
    return std::nullopt;
  }
  for (const std::string& a : spec.also) {
    type_noun += " or " + quote(a);
  }
  if (type == "integer") {
    if (!v.is_integer()) {
      return Problem{"wrong_type", "expected " + type_noun + got};
    }
  } else if (type == "float") {
    if (!v.is_integer() && !v.is_floating_point()) {
      return Problem{"wrong_type", "expected " + type_noun + got};
    }
    if (v.is_floating_point() && !std::isfinite(v.as_floating_point()->get())) {
      return Problem{"out_of_range", "expected a finite float" + got};
    }
  } else if (type == "string") {
    if (!v.is_string()) {
      return Problem{"wrong_type", "expected " + type_noun + got};
    }
    const std::string s(v.as_string()->get());
    if (spec.string_choices && std::find(spec.string_choices->begin(), spec.string_choices->end(),
                                         s) == spec.string_choices->end()) {
      std::string opts;
      for (std::size_t i = 0; i < spec.string_choices->size(); ++i) {
        opts += (i ? ", " : "") + quote((*spec.string_choices)[i]);
      }
      return Problem{"bad_choice", "expected one of " + opts + got};
    }
    if (spec.pattern_re && !std::regex_match(s, std::regex(*spec.pattern_re))) {
      return Problem{"bad_choice", "expected a string matching " + *spec.pattern_re + got};
    }
    return std::nullopt;
  } else if (type == "bool") {
    if (!v.is_boolean()) {
      return Problem{"wrong_type", "expected " + noun(spec.type) + got};
    }
    return std::nullopt;
  }
  bool bad = false;
  if (spec.min && below(*spec.min, v, spec.min_exclusive)) {
    bad = true;
  }
  if (spec.max && above(*spec.max, v, spec.max_exclusive)) {
    bad = true;
  }
  if (bad) {
    return Problem{"out_of_range", "expected " + spec.expected() + got};
  }
  if (!in_choices(spec, v)) {
    std::string opts;
    for (std::size_t i = 0; i < spec.number_choices->size(); ++i) {
      opts += (i ? ", " : "") + format_number((*spec.number_choices)[i]);
    }
    return Problem{"bad_choice", "expected one of " + opts + got};
  }
  return std::nullopt;
}

std::optional<Problem> check_value(const KeySpec& spec, const toml::node& v) {
  if (spec.type == "table") {
    if (!v.is_table()) {
      return Problem{"wrong_type", "expected a table, got " + describe(v)};
    }
    return std::nullopt;
  }
  if (spec.type == "table_array") {
    const toml::array* a = v.as_array();
    if (a == nullptr) {
      return Problem{"wrong_type", "expected an array of tables, got " + describe(v)};
    }
    for (std::size_t i = 0; i < a->size(); ++i) {
      if (!(*a)[i].is_table()) {
        return Problem{"wrong_type", "expected an array of tables, got " + describe((*a)[i]) +
                                         " at index " + std::to_string(i)};
      }
    }
    return std::nullopt;
  }
  const std::string et = spec.element_type();
  if (et.empty()) {
    return scalar_problem(spec, spec.type, v);
  }
  const toml::array* a = v.as_array();
  const std::string expected = noun(spec.type, spec.length);
  if (a == nullptr || (spec.length && static_cast<std::int64_t>(a->size()) != *spec.length)) {
    return Problem{"wrong_type", "expected " + expected + ", got " + describe(v)};
  }
  for (std::size_t i = 0; i < a->size(); ++i) {
    if (auto p = scalar_problem(spec, et, (*a)[i], std::to_string(i))) {
      return p;
    }
  }
  return std::nullopt;
}

/// A copy of a valid value with integers turned into floats where the schema says float.
void insert_converted(toml::table& out, const std::string& key, const KeySpec& spec,
                      const toml::node& v) {
  if (spec.type == "float") {
    const double d =
        v.is_integer() ? static_cast<double>(v.as_integer()->get()) : v.as_floating_point()->get();
    out.insert_or_assign(key, d);
  } else if (spec.type == "array_float") {
    toml::array a;
    for (const toml::node& e : *v.as_array()) {
      a.push_back(e.is_integer() ? static_cast<double>(e.as_integer()->get())
                                 : e.as_floating_point()->get());
    }
    out.insert_or_assign(key, std::move(a));
  } else {
    out.insert_or_assign(key, v);
  }
}

const toml::node* get_path(const toml::table& root, const std::string& dotted) {
  const toml::node* cur = &root;
  std::size_t start = 0;
  while (cur != nullptr) {
    const std::size_t dot = dotted.find('.', start);
    std::string part =
        dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    // "groups[2]" picks an element of an array.
    std::vector<std::size_t> indices;
    while (part.ends_with("]")) {
      const std::size_t open = part.rfind('[');
      if (open == std::string::npos) {
        return nullptr;
      }
      try {
        indices.insert(indices.begin(), std::stoul(part.substr(open + 1)));
      } catch (const std::exception&) {
        return nullptr;
      }
      part.erase(open);
    }
    const toml::table* t = cur->as_table();
    cur = t ? t->get(part) : nullptr;
    for (std::size_t i : indices) {
      const toml::array* a = cur ? cur->as_array() : nullptr;
      cur = (a && i < a->size()) ? a->get(i) : nullptr;
    }
    if (dot == std::string::npos) {
      return cur;
    }
    start = dot + 1;
  }
  return nullptr;
}

/// Levenshtein distance (insert, delete, substitute), for "did you mean" hints.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) {
    prev[j] = j;
  }
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

/// The known name nearest a mistyped one (at most 2 edits and fewer than its length), the
/// first in sorted order on a tie; as closest() in case_file.py.
std::optional<std::string> closest(const std::string& name, const std::vector<std::string>& known) {
  std::optional<std::string> best;
  std::size_t best_d = 0;
  for (const std::string& k : known) {
    const std::size_t d = edit_distance(name, k);
    if (d <= 2 && d < name.size() && (!best || d < best_d)) {
      best = k;
      best_d = d;
    }
  }
  return best;
}

struct Error {
  int line;
  std::string key, code, message;
};

/// One pass over a parsed case, the same walk as _Validator in case_file.py.
class Validator {
public:
  Validator(const Schema& schema, const toml::table& doc) : schema_(schema), doc_(doc) {}

  std::vector<Error> errors;

  void run(toml::table& out) {
    const Section* root = find_section("");
    for (auto&& [k, v] : doc_) {
      const std::string key(k.str());
      if (key != "" && schema_.sections.count(key)) {
        const Section& sec = schema_.sections.at(key);
        if (!v.is_table()) {
          err(line_of(v), key, "wrong_type",
              "expected a table (section [" + key + "]), got " + describe(v));
          continue;
        }
        toml::table& child = new_table(out, key);
        table(sec, {}, v.as_table(), child, key, line_of(v));
      } else if (root != nullptr && root->lookup({key}) != nullptr) {
        value(*root, *root->lookup({key}), {key}, v, out, key, key);
      } else {
        err(line_of(v), key, "unknown_key", unknown_message(nullptr, {}, key));
      }
    }
    if (root != nullptr) {
      fill(*root, {}, &doc_, out, "", 1);
    }
    for (const auto& [name, sec] : schema_.sections) {
      if (name.empty() || doc_.contains(name)) {
        continue;
      }
      if (sec.required) {
        err(1, name, "missing_key", "missing required section: expected a [" + name + "] table");
        continue;
      }
      toml::table& child = new_table(out, name);
      table(sec, {}, nullptr, child, name, 1);
    }
  }

  void resolve_deferred(const toml::table& filled) {
    for (const auto& [container, key, spec] : deferred_) {
      const toml::node* src = get_path(filled, *spec->default_from);
      if (src != nullptr && src->is_string() &&
          spec->default_map.count(std::string(src->as_string()->get()))) {
        container->insert_or_assign(key,
                                    spec->default_map.at(std::string(src->as_string()->get())));
      } else if (spec->has_default()) {
        insert_converted(*container, key, *spec, spec->default_node());
      }
    }
  }

  void err(int line, const std::string& key, const std::string& code, const std::string& msg) {
    errors.push_back(Error{line, key, code, msg});
  }

private:
  const Section* find_section(const std::string& name) const {
    auto it = schema_.sections.find(name);
    return it == schema_.sections.end() ? nullptr : &it->second;
  }

  static toml::table& new_table(toml::table& parent, const std::string& key) {
    auto [it, inserted] = parent.insert_or_assign(key, toml::table{});
    (void)inserted;
    return *it->second.as_table();
  }

  std::string unknown_message(const Section* section, const std::vector<std::string>& parts,
                              const std::string& name) {
    std::vector<std::string> known;
    if (section == nullptr) {
      for (const auto& [name, sec] : schema_.sections) {
        if (!name.empty()) {
          known.push_back(name);
        }
      }
      if (const Section* root = find_section("")) {
        for (const KeySpec& s : root->keys) {
          if (s.parts.size() == 1) {
            known.push_back(s.pattern);
          }
        }
      }
    } else {
      for (const KeySpec* spec : section->children(parts)) {
        const std::string& last = spec->parts.back();
        if (last == "*") {
          if (spec->names) {
            known.insert(known.end(), spec->names->begin(), spec->names->end());
          }
        } else {
          known.push_back(last);
        }
      }
    }
    std::sort(known.begin(), known.end());
    known.erase(std::unique(known.begin(), known.end()), known.end());
    if (known.empty()) {
      return "unknown key; this table takes no keys";
    }
    std::string out = "unknown key";
    if (auto near = closest(name, known)) {
      out += " (did you mean '" + *near + "'?)";
    }
    out += "; expected one of: ";
    for (std::size_t i = 0; i < known.size(); ++i) {
      out += (i ? ", " : "") + known[i];
    }
    return out;
  }

  void value(const Section& section, const KeySpec& spec, const std::vector<std::string>& parts,
             const toml::node& v, toml::table& out, const std::string& out_key,
             const std::string& key) {
    if (auto p = check_value(spec, v)) {
      err(line_of(v), key, p->code, p->message);
      return;
    }
    if (spec.type == "table") {
      toml::table& child = new_table(out, out_key);
      table(section, parts, v.as_table(), child, key, line_of(v));
    } else if (spec.type == "table_array") {
      auto [it, inserted] = out.insert_or_assign(out_key, toml::array{});
      (void)inserted;
      toml::array& arr = *it->second.as_array();
      std::vector<std::string> eparts = parts;
      eparts.back() += "[]";
      const toml::array& src = *v.as_array();
      for (std::size_t i = 0; i < src.size(); ++i) {
        arr.push_back(toml::table{});
        toml::table& elem = *arr.back().as_table();
        table(section, eparts, src[i].as_table(), elem, key + "[" + std::to_string(i) + "]",
              line_of(src[i]));
      }
    } else {
      insert_converted(out, out_key, spec, v);
    }
  }

  /// Validates `node` (nullptr: not in the file, materialised from defaults) into `out`.
  void table(const Section& section, const std::vector<std::string>& parts, const toml::table* node,
             toml::table& out, const std::string& key, int line) {
    if (node != nullptr) {
      for (auto&& [k, v] : *node) {
        const std::string name(k.str());
        std::vector<std::string> sub = parts;
        sub.push_back(name);
        const std::string subkey = join_key(key, name);
        const KeySpec* spec = section.lookup(sub);
        if (spec == nullptr) {
          err(line_of(v), subkey, "unknown_key", unknown_message(&section, parts, name));
          continue;
        }
        value(section, *spec, sub, v, out, name, subkey);
      }
    }
    fill(section, parts, node, out, key, line);
  }

  void fill(const Section& section, const std::vector<std::string>& parts, const toml::table* node,
            toml::table& out, const std::string& key, int line) {
    for (const KeySpec* spec : section.children(parts)) {
      const std::string& last = spec->parts.back();
      if (last == "*") {
        if (spec->type == "table" && spec->names && spec->has_default()) {
          for (const std::string& n : *spec->names) {
            if (node == nullptr || !node->contains(n)) {
              std::vector<std::string> sub = parts;
              sub.push_back(n);
              toml::table& child = new_table(out, n);
              table(section, sub, nullptr, child, join_key(key, n), line);
            }
          }
        }
        continue;
      }
      if (node != nullptr && node->contains(last)) {
        continue;
      }
      const std::string subkey = join_key(key, last);
      bool required = spec->required;
      for (const auto& [sibling, word] : spec->required_unless) {
        const toml::node* n = node != nullptr ? node->get(sibling) : nullptr;
        if (n != nullptr && n->is_string() && n->as_string()->get() == word) {
          required = false;
        }
      }
      if (required) {
        err(line, subkey, "missing_key", "missing required key: expected " + spec->expected());
      } else if (spec->required) {
        // excused by its sibling: absent, no default
      } else if (spec->type == "table") {
        if (spec->has_default() || spec->implied) {
          std::vector<std::string> sub = parts;
          sub.push_back(last);
          toml::table& child = new_table(out, last);
          table(section, sub, nullptr, child, subkey, line);
        }
      } else if (spec->default_from) {
        deferred_.push_back({&out, last, spec});
      } else if (spec->has_default()) {
        insert_converted(out, last, *spec, spec->default_node());
      }
    }
  }

  struct Deferred {
    toml::table* container;
    std::string key;
    const KeySpec* spec;
  };

  const Schema& schema_;
  const toml::table& doc_;
  std::vector<Deferred> deferred_;
};

/// Rules that involve more than one key; the same list, in the same order, as case_file.py.
void check_consistency(Validator& v, const toml::table& doc, const toml::table& filled) {
  const toml::table* c = filled["coupling"].as_table();
  if (c == nullptr) {
    return;
  }
  auto line_in_doc = [&](const std::string& path, int fallback) {
    const toml::node* n = get_path(doc, path);
    return n ? line_of(*n) : fallback;
  };
  const std::string transport = (*c)["transport"].value_or(std::string());
  const std::int64_t port = (*c)["port"].value_or(std::int64_t{0});
  if (transport == "ipc" && port != 0) {
    v.err(line_in_doc("coupling.port", 1), "coupling.port", "inconsistent",
          "expected port = 0 with transport = \"ipc\" (a port is only used with \"tcp\"), got " +
              std::to_string(port));
  }
  const toml::node* hb = c->get("heartbeat_interval");
  const toml::node* pt = c->get("peer_timeout");
  if (hb && pt && hb->is_floating_point() && pt->is_floating_point()) {
    const double h = hb->as_floating_point()->get(), p = pt->as_floating_point()->get();
    if (!(p > h)) {
      int line = line_in_doc("coupling.peer_timeout", 0);
      if (line == 0) {
        line = line_in_doc("coupling.heartbeat_interval", line_in_doc("coupling", 1));
      }
      v.err(line, "coupling.peer_timeout", "inconsistent",
            "expected peer_timeout > heartbeat_interval = " + format_float(h) + ", got " +
                format_float(p) + " (a live peer would be declared dead between two heartbeats)");
    }
  }
}

[[noreturn]] void throw_first(const std::string& file, std::vector<Error> errors) {
  std::stable_sort(errors.begin(), errors.end(), [](const Error& a, const Error& b) {
    return a.line != b.line ? a.line < b.line : a.key < b.key;
  });
  const Error& e = errors.front();
  throw CaseError(file, e.line, e.key, e.code, e.message);
}

/// The schema's own defaults must pass the schema's checks.
void check_defaults(const Schema& schema) {
  for (const auto& [name, sec] : schema.sections) {
    for (const KeySpec& spec : sec.keys) {
      if (spec.has_default() && spec.type != "table") {
        if (auto p = check_value(spec, spec.default_node())) {
          throw CaseError(spec.file, 0, "keys." + spec.pattern + ".default", "invalid_schema",
                          p->message);
        }
      }
    }
  }
}

void write_json(std::ostream& os, const toml::node& n) {
  if (auto t = n.as_table()) {
    os << '{';
    bool first = true;
    for (auto&& [k, v] : *t) { // toml++ keeps keys sorted, as the canonical form wants
      os << (first ? "" : ",") << quote(k.str()) << ':';
      write_json(os, v);
      first = false;
    }
    os << '}';
  } else if (auto a = n.as_array()) {
    os << '[';
    for (std::size_t i = 0; i < a->size(); ++i) {
      os << (i ? "," : "");
      write_json(os, (*a)[i]);
    }
    os << ']';
  } else {
    os << describe(n);
  }
}

} // namespace

CaseError::CaseError(std::string file, int line, std::string key, std::string code,
                     std::string message)
    : std::runtime_error(format_what(file, line, key, message)), file_(std::move(file)),
      key_(std::move(key)), code_(std::move(code)), message_(std::move(message)), line_(line) {}

struct Case::Impl {
  std::filesystem::path path;
  toml::table filled;
  toml::table doc; // as written: where each key stands in the file
};

Case::Case() : impl_(std::make_unique<Impl>()) {}
Case::Case(Case&&) noexcept = default;
Case& Case::operator=(Case&&) noexcept = default;
Case::~Case() = default;

Case Case::load(const std::filesystem::path& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) {
    throw CaseError(file.string(), 0, "", "syntax",
                    "cannot read the file: it is a folder, not a case file");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw CaseError(file.string(), 0, "", "syntax",
                    std::string("cannot read the file: ") + std::strerror(errno));
  }
  std::stringstream ss;
  ss << in.rdbuf();
  Case c = parse(ss.str(), file.string());
  c.impl_->path = file;
  return c;
}

Case Case::parse(std::string_view text, const std::string& name) {
  const Schema& schema = detail::load_schema(detail::default_schema_dir());
  check_defaults(schema);
  toml::table doc;
  try {
    doc = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    throw CaseError(name, static_cast<int>(e.source().begin.line), "", "syntax",
                    "TOML syntax error: " + std::string(e.description()));
  }
  // The version first: a file for another version is not worth checking key by key.
  const toml::node* ver = doc.get("schema");
  if (ver == nullptr) {
    throw CaseError(name, 1, "schema", "missing_key",
                    "missing required key: expected an integer (the case-format version, " +
                        std::to_string(detail::case_format_version) + " for this build)");
  }
  if (!ver->is_integer()) {
    throw CaseError(name, line_of(*ver), "schema", "wrong_type",
                    "expected an integer, got " + describe(*ver));
  }
  if (ver->as_integer()->get() != detail::case_format_version) {
    throw CaseError(name, line_of(*ver), "schema", "bad_schema_version",
                    "expected " + std::to_string(detail::case_format_version) +
                        " (the case-format version this build reads), got " +
                        std::to_string(ver->as_integer()->get()));
  }
  Case c;
  c.impl_->path = name;
  Validator v(schema, doc);
  v.run(c.impl_->filled);
  if (!v.errors.empty()) {
    throw_first(name, v.errors);
  }
  v.resolve_deferred(c.impl_->filled);
  check_consistency(v, doc, c.impl_->filled);
  if (!v.errors.empty()) {
    throw_first(name, v.errors);
  }
  c.impl_->doc = std::move(doc); // moved, not copied: a copy drops the source positions
  return c;
}

const std::filesystem::path& Case::path() const {
  return impl_->path;
}

std::filesystem::path Case::dir() const {
  std::filesystem::path p = impl_->path.parent_path();
  return p.empty() ? std::filesystem::path(".") : p;
}

std::filesystem::path Case::resolve(const std::string& relative) const {
  const std::filesystem::path r(relative);
  if (r.is_absolute()) {
    return r;
  }
  return (std::filesystem::absolute(dir()) / r).lexically_normal();
}

namespace {
const toml::node& need(const Case& c, const toml::table& t, std::string_view key) {
  const toml::node* n = get_path(t, std::string(key));
  if (n == nullptr) {
    throw CaseError(c.path().string(), 0, std::string(key), "missing_key",
                    "not set in the case and without a default");
  }
  return *n;
}

[[noreturn]] void wrong(const Case& c, std::string_view key, const char* what,
                        const toml::node& n) {
  throw CaseError(c.path().string(), 0, std::string(key), "wrong_type",
                  std::string("expected ") + what + ", got " + describe(n));
}
} // namespace

bool Case::has(std::string_view key) const {
  return get_path(impl_->filled, std::string(key)) != nullptr;
}

int Case::line(std::string_view key) const {
  const toml::node* n = get_path(impl_->doc, std::string(key));
  return n != nullptr ? line_of(*n) : 0;
}

bool Case::is_string(std::string_view key) const {
  const toml::node* n = get_path(impl_->filled, std::string(key));
  return n != nullptr && n->is_string();
}

double Case::get_f64(std::string_view key) const {
  const toml::node& n = need(*this, impl_->filled, key);
  if (auto d = n.as_floating_point()) {
    return d->get();
  }
  if (auto i = n.as_integer()) {
    return static_cast<double>(i->get());
  }
  wrong(*this, key, "a float", n);
}

std::int64_t Case::get_i64(std::string_view key) const {
  const toml::node& n = need(*this, impl_->filled, key);
  if (auto i = n.as_integer()) {
    return i->get();
  }
  wrong(*this, key, "an integer", n);
}

bool Case::get_bool(std::string_view key) const {
  const toml::node& n = need(*this, impl_->filled, key);
  if (auto b = n.as_boolean()) {
    return b->get();
  }
  wrong(*this, key, "a boolean", n);
}

std::string Case::get_string(std::string_view key) const {
  const toml::node& n = need(*this, impl_->filled, key);
  if (auto s = n.as_string()) {
    return s->get();
  }
  wrong(*this, key, "a string", n);
}

std::vector<double> Case::get_f64_array(std::string_view key) const {
  const toml::node& n = need(*this, impl_->filled, key);
  const toml::array* a = n.as_array();
  if (a == nullptr) {
    wrong(*this, key, "an array of floats", n);
  }
  std::vector<double> out;
  for (const toml::node& e : *a) {
    if (auto d = e.as_floating_point()) {
      out.push_back(d->get());
    } else if (auto i = e.as_integer()) {
      out.push_back(static_cast<double>(i->get()));
    } else {
      wrong(*this, key, "an array of floats", n);
    }
  }
  return out;
}

std::vector<std::string> Case::get_string_array(std::string_view key) const {
  const toml::node& n = need(*this, impl_->filled, key);
  const toml::array* a = n.as_array();
  if (a == nullptr) {
    wrong(*this, key, "an array of strings", n);
  }
  std::vector<std::string> out;
  for (const toml::node& e : *a) {
    if (auto s = e.as_string()) {
      out.push_back(s->get());
    } else {
      wrong(*this, key, "an array of strings", n);
    }
  }
  return out;
}

const toml::table& Case::table() const {
  return impl_->filled;
}

std::string Case::to_json() const {
  std::ostringstream os;
  write_json(os, impl_->filled);
  return os.str();
}

} // namespace coupler
