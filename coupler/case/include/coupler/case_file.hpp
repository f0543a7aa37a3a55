#pragma once
/// Reading and validating a case file. One TOML file drives every participant; the schema
/// that says which keys exist, their types, ranges, defaults and units lives in
/// coupler/case/schema/*.toml and is read by this reader and by the Python one
/// (coupler/python/sandcosim/case_file.py), so both reject the same files the same way.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace toml {
inline namespace v3 {
class table;
}
} // namespace toml

namespace coupler {

/// An invalid case. what() is "FILE:LINE: key 'KEY': MESSAGE" (without the key part for a
/// syntax error); the parts are kept apart for tests. code is one of: syntax, unknown_key,
/// wrong_type, out_of_range, bad_choice, missing_key, bad_schema_version, inconsistent, and
/// invalid_schema for a broken schema file (then file is the schema file and line is 0).
/// The getters of Case throw it too (missing_key, wrong_type) when a solver asks for a key that
/// is not set or has another type; then line is 0.
class CaseError : public std::runtime_error {
public:
  CaseError(std::string file, int line, std::string key, std::string code, std::string message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }
  const std::string& code() const { return code_; }
  const std::string& message() const { return message_; }

private:
  std::string file_, key_, code_, message_;
  int line_;
};

/// A validated case with defaults filled in. Keys are dotted paths ("coupling.exchange_every");
/// an element of an array of tables is named with its index ("dem.groups[1].force").
/// The schema comes from SANDCOSIM_SCHEMA_DIR in the environment, else the source tree's
/// coupler/case/schema.
class Case {
public:
  /// Reads, validates against the schema, fills defaults. Throws CaseError.
  static Case load(const std::filesystem::path& file);
  /// As load(), from text (tests); `name` is used in error messages.
  static Case parse(std::string_view text, const std::string& name);

  const std::filesystem::path& path() const;
  /// Folder of the case file: relative paths in the case are relative to it.
  std::filesystem::path dir() const;
  std::filesystem::path resolve(const std::string& relative) const;

  bool has(std::string_view key) const;
  /// A number key that also takes a word (coupling.exchange_every = "auto") holds the word.
  bool is_string(std::string_view key) const;
  /// The line of the file where `key` is written (0: not written, its default applies), for
  /// messages a solver gives in the readers' "FILE:LINE: key 'K': ..." form.
  int line(std::string_view key) const;
  double get_f64(std::string_view key) const; ///< integers are accepted where floats are
  std::int64_t get_i64(std::string_view key) const;
  bool get_bool(std::string_view key) const;
  std::string get_string(std::string_view key) const;
  std::vector<double> get_f64_array(std::string_view key) const;
  std::vector<std::string> get_string_array(std::string_view key) const;
  /// The validated document, for sections a solver reads as a whole (arrays of tables).
  const toml::table& table() const;
  /// The filled-in case as canonical JSON (sorted keys, no spaces, floats as Python's repr);
  /// the Python reader's to_json() gives the same text for the same file.
  std::string to_json() const;

  Case(Case&&) noexcept;
  Case& operator=(Case&&) noexcept;
  ~Case();

private:
  Case();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace coupler
