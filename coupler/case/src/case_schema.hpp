#pragma once
// The case schema (coupler/case/schema/*.toml) as the C++ reader holds it, and the value formatting
// both readers share. Private to coupler/case: coupler::Case is the public face. Every rule here
// has a twin in coupler/python/sandcosim/case_file.py; change both together.

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <toml++/toml.h>

namespace coupler::detail {

/// The case-format version this build reads (the `schema` key).
inline constexpr std::int64_t case_format_version = 1;

/// A number from a schema file, kept with its TOML type so messages print it as written.
struct Number {
  bool is_integer = false;
  std::int64_t i = 0;
  double d = 0.0;
};

/// One [keys."PATTERN"] entry of a schema file.
struct KeySpec {
  std::string section;
  std::string pattern;
  std::vector<std::string> parts; ///< pattern split at '.'
  std::string file;
  bool implied = false; ///< a parent table no entry declares ("a" of "a.b")
  std::string type;
  bool required = false;
  toml::table fields; ///< the entry as written; its "default" is the default value
  std::optional<Number> min, max;
  bool min_exclusive = false, max_exclusive = false;
  std::optional<std::vector<Number>> number_choices;
  std::optional<std::vector<std::string>> string_choices;
  std::optional<std::string> pattern_re;
  std::optional<std::int64_t> length;
  std::optional<std::vector<std::string>> names;
  std::string unit, doc;
  std::optional<std::string> default_from;
  std::map<std::string, std::string> default_map;
  std::vector<std::string> also; ///< strings a number key also takes (exchange_every = "auto")
  /// A required key is not required where a sibling holds this word (windows unless
  /// exchange_every = "auto").
  std::map<std::string, std::string> required_unless;

  bool has_default() const { return fields.contains("default"); }
  const toml::node& default_node() const { return *fields.get("default"); }
  /// "float", "integer" or "string" for array types, "" otherwise.
  std::string element_type() const;
  /// "an integer >= 1", "an array of 2 floats", ...
  std::string expected() const;
};

struct Section {
  std::string name, doc, file;
  bool required = false;
  std::vector<KeySpec> keys; ///< in file order, implied tables last

  /// The most specific entry matching the concrete relative path, or nullptr.
  const KeySpec* lookup(const std::vector<std::string>& parts) const;
  /// The entries one level below the concrete relative path.
  std::vector<const KeySpec*> children(const std::vector<std::string>& parts) const;
};

struct Schema {
  std::filesystem::path directory;
  std::map<std::string, Section> sections;
};

/// Loads (once per directory, then cached) every *.toml schema file. Throws CaseError with code
/// invalid_schema.
const Schema& load_schema(const std::filesystem::path& directory);
/// SANDCOSIM_SCHEMA_DIR from the environment, else the compiled-in source folder.
std::filesystem::path default_schema_dir();

std::string format_float(double x); ///< as Python's repr()
std::string format_number(const Number& n);
std::string quote(std::string_view s); ///< a JSON string literal
std::string noun(const std::string& type, std::optional<std::int64_t> length = std::nullopt);
/// What was found, as error messages say it.
std::string describe(const toml::node& n);

} // namespace coupler::detail
