#include "case_schema.hpp"

#include "coupler/case_file.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <set>
#include <sstream>

#ifndef SANDCOSIM_SCHEMA_DIR
#define SANDCOSIM_SCHEMA_DIR "coupler/case/schema"
#endif

namespace coupler::detail {

namespace {

const std::vector<std::string> k_types = {"integer",      "float",       "string",
                                          "bool",         "array_float", "array_integer",
                                          "array_string", "table_array", "table"};
const std::set<std::string> k_spec_fields = {
    "type",        "required", "default",        "min",   "max",  "min_exclusive", "max_exclusive",
    "choices",     "pattern",  "length",         "names", "unit", "doc",           "default_from",
    "default_map", "also",     "required_unless"};
const std::set<std::string> k_section_fields = {"name", "required", "doc"};

[[noreturn]] void bad(const std::string& file, const std::string& key, const std::string& msg) {
  throw CaseError(file, 0, key, "invalid_schema", msg);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

bool ends_with_brackets(const std::string& s) {
  return s.size() >= 2 && s.ends_with("[]");
}

std::optional<Number> number_of(const toml::node* n) {
  if (n == nullptr) {
    return std::nullopt;
  }
  if (auto i = n->as_integer()) {
    return Number{true, i->get(), static_cast<double>(i->get())};
  }
  if (auto d = n->as_floating_point()) {
    return Number{false, 0, d->get()};
  }
  return std::nullopt;
}

std::string string_field(const toml::table& t, const char* key, const std::string& file,
                         const std::string& where) {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    return "";
  }
  if (!n->is_string()) {
    bad(file, where + "." + key, "expected a string");
  }
  return std::string(n->as_string()->get());
}

std::vector<std::string> string_list(const toml::node& n, const std::string& file,
                                     const std::string& where) {
  const toml::array* a = n.as_array();
  if (a == nullptr) {
    bad(file, where, "expected an array of strings");
  }
  std::vector<std::string> out;
  for (const toml::node& e : *a) {
    if (!e.is_string()) {
      bad(file, where, "expected an array of strings");
    }
    out.emplace_back(e.as_string()->get());
  }
  return out;
}

bool matches(const std::vector<std::string>& spec, const std::vector<std::string>& parts,
             std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    if (spec[i] == parts[i]) {
      continue;
    }
    if (spec[i] == "*" && !ends_with_brackets(parts[i])) {
      continue;
    }
    return false;
  }
  return true;
}

KeySpec parse_spec(const std::string& section, const std::string& pattern,
                   const toml::table& fields, const std::string& file) {
  const std::string where = "keys." + pattern;
  for (auto&& [k, v] : fields) {
    (void)v;
    if (!k_spec_fields.count(std::string(k.str()))) {
      bad(file, where + "." + std::string(k.str()), "unknown field");
    }
  }
  KeySpec s;
  s.section = section;
  s.pattern = pattern;
  s.parts = split(pattern, '.');
  s.file = file;
  s.fields = fields;
  s.type = string_field(fields, "type", file, where);
  if (std::find(k_types.begin(), k_types.end(), s.type) == k_types.end()) {
    bad(file, where + ".type",
        "expected one of integer, float, string, bool, array_float, "
        "array_integer, array_string, table_array, table");
  }
  s.required = fields["required"].value_or(false);
  s.min = number_of(fields.get("min"));
  s.max = number_of(fields.get("max"));
  s.min_exclusive = fields["min_exclusive"].value_or(false);
  s.max_exclusive = fields["max_exclusive"].value_or(false);
  if (const toml::node* c = fields.get("choices")) {
    const toml::array* a = c->as_array();
    if (a == nullptr) {
      bad(file, where + ".choices", "expected an array");
    }
    if (s.type == "string" || s.type == "array_string") {
      s.string_choices = string_list(*c, file, where + ".choices");
    } else {
      std::vector<Number> nums;
      for (const toml::node& e : *a) {
        auto n = number_of(&e);
        if (!n) {
          bad(file, where + ".choices", "expected an array of numbers");
        }
        nums.push_back(*n);
      }
      s.number_choices = nums;
    }
  }
  if (fields.contains("pattern")) {
    s.pattern_re = string_field(fields, "pattern", file, where);
  }
  if (const toml::node* l = fields.get("length")) {
    if (!l->is_integer()) {
      bad(file, where + ".length", "expected an integer");
    }
    s.length = l->as_integer()->get();
  }
  if (const toml::node* n = fields.get("names")) {
    s.names = string_list(*n, file, where + ".names");
  }
  s.unit = string_field(fields, "unit", file, where);
  s.doc = string_field(fields, "doc", file, where);
  if (const toml::node* m = fields.get("required_unless")) {
    if (!m->is_table() || !s.required) {
      bad(file, where + ".required_unless", "expected a table of strings, on a required key");
    }
    for (auto&& [k, v] : *m->as_table()) {
      if (!v.is_string()) {
        bad(file, where + ".required_unless", "expected a table of strings");
      }
      s.required_unless[std::string(k.str())] = std::string(v.as_string()->get());
    }
  }
  if (const toml::node* a = fields.get("also")) {
    s.also = string_list(*a, file, where + ".also");
    if (s.type != "integer" && s.type != "float") {
      bad(file, where + ".also", "expected strings, on an integer or float key");
    }
  }
  if (fields.contains("default_from")) {
    s.default_from = string_field(fields, "default_from", file, where);
  }
  if (const toml::node* m = fields.get("default_map")) {
    if (!m->is_table()) {
      bad(file, where + ".default_map", "expected a table of strings");
    }
    for (auto&& [k, v] : *m->as_table()) {
      if (!v.is_string()) {
        bad(file, where + ".default_map", "expected a table of strings");
      }
      s.default_map[std::string(k.str())] = std::string(v.as_string()->get());
    }
  }
  if (s.required && s.has_default()) {
    bad(file, where, "a key cannot be both required and defaulted");
  }
  if (s.names && s.parts.back() != "*") {
    bad(file, where, "names is only for `*` patterns");
  }
  if (s.type == "table" && s.has_default() &&
      !(s.default_node().is_table() && s.default_node().as_table()->empty())) {
    bad(file, where, "a table's default must be {}");
  }
  if (s.default_from && !fields.contains("default_map")) {
    bad(file, where, "default_from needs a default_map table");
  }
  return s;
}

void add_implied(Section& section) {
  const std::size_t declared = section.keys.size();
  for (std::size_t k = 0; k < declared; ++k) {
    const std::vector<std::string> parts_all = section.keys[k].parts;
    const std::string pattern = section.keys[k].pattern;
    for (std::size_t n = 1; n < parts_all.size(); ++n) {
      std::vector<std::string> parts(parts_all.begin(), parts_all.begin() + n);
      if (ends_with_brackets(parts.back())) {
        std::vector<std::string> base = parts;
        base.back() = base.back().substr(0, base.back().size() - 2);
        const KeySpec* b = section.lookup(base);
        if (b == nullptr) {
          std::string joined;
          for (std::size_t i = 0; i < base.size(); ++i) {
            joined += (i ? "." : "") + base[i];
          }
          bad(section.file, pattern, joined + " must be declared as table_array");
        }
        continue;
      }
      std::string joined;
      for (std::size_t i = 0; i < parts.size(); ++i) {
        joined += (i ? "." : "") + parts[i];
      }
      const bool declared_here =
          std::any_of(section.keys.begin(), section.keys.end(),
                      [&](const KeySpec& other) { return other.pattern == joined; });
      if (!declared_here && section.lookup(parts) == nullptr) {
        KeySpec s;
        s.section = section.name;
        s.pattern = joined;
        s.parts = parts;
        s.file = section.file;
        s.implied = true;
        s.type = "table";
        section.keys.push_back(std::move(s));
      }
    }
  }
}

void load_file(Schema& schema, const std::filesystem::path& path) {
  const std::string file = path.string();
  toml::table doc;
  try {
    doc = toml::parse_file(file);
  } catch (const toml::parse_error& e) {
    bad(file, "", "TOML syntax error: " + std::string(e.description()));
  }
  for (auto&& [k, v] : doc) {
    (void)v;
    if (k.str() != "section" && k.str() != "keys") {
      bad(file, std::string(k.str()), "unknown top-level table (expected [section] and [keys.*])");
    }
  }
  const toml::table* head = doc["section"].as_table();
  if (head == nullptr) {
    bad(file, "section", "missing [section] table");
  }
  for (auto&& [k, v] : *head) {
    (void)v;
    if (!k_section_fields.count(std::string(k.str()))) {
      bad(file, "section." + std::string(k.str()), "unknown field");
    }
  }
  const toml::node* name_node = head->get("name");
  if (name_node == nullptr || !name_node->is_string()) {
    bad(file, "section.name", "expected a string");
  }
  Section section;
  section.name = std::string(name_node->as_string()->get());
  if (auto it = schema.sections.find(section.name); it != schema.sections.end()) {
    bad(file, "section.name",
        "section " + quote(section.name) + " is already described in " + it->second.file);
  }
  section.required = (*head)["required"].value_or(false);
  section.doc = string_field(*head, "doc", file, "section");
  section.file = file;
  if (const toml::node* keys = doc.get("keys")) {
    if (!keys->is_table()) {
      bad(file, "keys", "expected a table of key entries");
    }
    // toml++ tables are sorted by key; the file order only matters for the documentation,
    // which the Python generator writes.
    for (auto&& [k, v] : *keys->as_table()) {
      const std::string pattern(k.str());
      if (!v.is_table()) {
        bad(file, "keys." + pattern, "expected a table");
      }
      section.keys.push_back(parse_spec(section.name, pattern, *v.as_table(), file));
    }
  }
  add_implied(section);
  schema.sections.emplace(section.name, std::move(section));
}

} // namespace

std::string KeySpec::element_type() const {
  if (type == "array_float") {
    return "float";
  }
  if (type == "array_integer") {
    return "integer";
  }
  if (type == "array_string") {
    return "string";
  }
  return "";
}

std::string KeySpec::expected() const {
  std::string out = noun(type, length);
  if (min && max) {
    out += std::string(" in ") + (min_exclusive ? "(" : "[") + format_number(*min) + ", " +
           format_number(*max) + (max_exclusive ? ")" : "]");
  } else if (min) {
    out += std::string(min_exclusive ? " > " : " >= ") + format_number(*min);
  } else if (max) {
    out += std::string(max_exclusive ? " < " : " <= ") + format_number(*max);
  }
  for (const std::string& a : also) {
    out += " or \"" + a + "\"";
  }
  return out;
}

const KeySpec* Section::lookup(const std::vector<std::string>& parts) const {
  const KeySpec* best = nullptr;
  std::vector<int> best_score;
  for (const KeySpec& spec : keys) {
    if (spec.parts.size() != parts.size() || !matches(spec.parts, parts, parts.size())) {
      continue;
    }
    if (spec.parts.back() == "*" && spec.names &&
        std::find(spec.names->begin(), spec.names->end(), parts.back()) == spec.names->end()) {
      continue;
    }
    std::vector<int> score;
    for (std::size_t i = 0; i < parts.size(); ++i) {
      score.push_back(spec.parts[i] == parts[i] ? 0 : 1);
    }
    if (best == nullptr || score < best_score) {
      best = &spec;
      best_score = score;
    }
  }
  return best;
}

std::vector<const KeySpec*> Section::children(const std::vector<std::string>& parts) const {
  std::vector<const KeySpec*> out;
  for (const KeySpec& spec : keys) {
    if (spec.parts.size() == parts.size() + 1 && matches(spec.parts, parts, parts.size())) {
      out.push_back(&spec);
    }
  }
  return out;
}

std::filesystem::path default_schema_dir() {
  if (const char* env = std::getenv("SANDCOSIM_SCHEMA_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  return SANDCOSIM_SCHEMA_DIR;
}

const Schema& load_schema(const std::filesystem::path& directory) {
  static std::mutex mutex;
  static std::map<std::string, Schema> cache;
  std::lock_guard lock(mutex);
  std::error_code ec;
  const std::string key = std::filesystem::weakly_canonical(directory, ec).string();
  if (auto it = cache.find(key); it != cache.end()) {
    return it->second;
  }
  Schema schema;
  schema.directory = directory;
  std::vector<std::filesystem::path> files;
  if (std::filesystem::is_directory(directory, ec)) {
    for (const auto& entry : std::filesystem::directory_iterator(directory)) {
      if (entry.path().extension() == ".toml") {
        files.push_back(entry.path());
      }
    }
  }
  if (files.empty()) {
    bad(directory.string(), "", "no *.toml schema files");
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    load_file(schema, f);
  }
  return cache.emplace(key, std::move(schema)).first->second;
}

std::string format_float(double x) {
  if (std::isnan(x)) {
    return "nan";
  }
  if (std::isinf(x)) {
    return x > 0 ? "inf" : "-inf";
  }
  // Shortest round-trip digits, laid out as Python's repr does: exponent form when the decimal
  // point would sit before 1e-4 or after 1e16.
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::scientific);
  std::string sci(buf, res.ptr);
  bool negative = false;
  if (sci[0] == '-') {
    negative = true;
    sci.erase(0, 1);
  }
  const auto e = sci.find('e');
  std::string mantissa = sci.substr(0, e);
  const int exponent = std::stoi(sci.substr(e + 1));
  std::string digits;
  for (char c : mantissa) {
    if (c != '.') {
      digits += c;
    }
  }
  const int decpt = exponent + 1;
  const int nd = static_cast<int>(digits.size());
  std::string out;
  if (decpt <= -4 || decpt > 16) {
    out = digits.substr(0, 1);
    if (nd > 1) {
      out += "." + digits.substr(1);
    }
    char ebuf[16];
    std::snprintf(ebuf, sizeof ebuf, "e%c%02d", exponent < 0 ? '-' : '+', std::abs(exponent));
    out += ebuf;
  } else if (decpt <= 0) {
    out = "0." + std::string(-decpt, '0') + digits;
  } else if (decpt < nd) {
    out = digits.substr(0, decpt) + "." + digits.substr(decpt);
  } else {
    out = digits + std::string(decpt - nd, '0') + ".0";
  }
  return negative ? "-" + out : out;
}

std::string format_number(const Number& n) {
  return n.is_integer ? std::to_string(n.i) : format_float(n.d);
}

std::string quote(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    switch (c) {
    case '"':
      out += "\\\"";
      break;
    case '\\':
      out += "\\\\";
      break;
    case '\n':
      out += "\\n";
      break;
    case '\t':
      out += "\\t";
      break;
    case '\r':
      out += "\\r";
      break;
    case '\b':
      out += "\\b";
      break;
    case '\f':
      out += "\\f";
      break;
    default:
      if (u < 0x20) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", u);
        out += buf;
      } else {
        out += c;
      }
    }
  }
  return out + "\"";
}

std::string noun(const std::string& type, std::optional<std::int64_t> length) {
  if (type.starts_with("array_") && type != "array_" && length) {
    const std::string what = type == "array_float"     ? "floats"
                             : type == "array_integer" ? "integers"
                                                       : "strings";
    return "an array of " + std::to_string(*length) + " " + what;
  }
  static const std::map<std::string, std::string> nouns = {
      {"integer", "an integer"},
      {"float", "a float"},
      {"string", "a string"},
      {"bool", "a boolean"},
      {"array_float", "an array of floats"},
      {"array_integer", "an array of integers"},
      {"array_string", "an array of strings"},
      {"table_array", "an array of tables"},
      {"table", "a table"}};
  return nouns.at(type);
}

std::string describe(const toml::node& n) {
  if (auto b = n.as_boolean()) {
    return b->get() ? "true" : "false";
  }
  if (auto i = n.as_integer()) {
    return std::to_string(i->get());
  }
  if (auto d = n.as_floating_point()) {
    return format_float(d->get());
  }
  if (auto s = n.as_string()) {
    return quote(s->get());
  }
  if (auto a = n.as_array()) {
    return "an array of " + std::to_string(a->size()) + (a->size() == 1 ? " element" : " elements");
  }
  if (n.is_table()) {
    return "a table";
  }
  if (n.is_date_time()) {
    return "a date-time";
  }
  if (n.is_date()) {
    return "a date";
  }
  if (n.is_time()) {
    return "a time";
  }
  return "a value";
}

} // namespace coupler::detail
