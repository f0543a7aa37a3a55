// Reads a case with the C++ reader and prints the filled-in case as canonical JSON (exit 0), or
// the error as one JSON object {"code","file","key","line","message","what"} (exit 2). The
// Python cross-check test (cross_check.py) compares this with the Python reader.
//   case_dump CASE.toml           the reader's verdict
//   case_dump --lines FILE.toml   the line toml++ gives every table, key and array element, as
//                                 JSON [[path, line], ...] (path: keys and indices), so the
//                                 Python reader's own line finder can be checked against it

#include "coupler/case_file.hpp"

#include <iostream>

#include <toml++/toml.h>

namespace {
std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
    }
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}
void walk(const toml::node& n, const std::string& path, bool& first) {
  if (!path.empty()) {
    std::cout << (first ? "" : ",") << "[[" << path << "]," << n.source().begin.line << "]";
    first = false;
  }
  const std::string sep = path.empty() ? "" : ",";
  if (auto t = n.as_table()) {
    for (auto&& [k, v] : *t) {
      walk(v, path + sep + quote(std::string(k.str())), first);
    }
  }
  if (auto a = n.as_array()) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      walk((*a)[i], path + sep + std::to_string(i), first);
    }
  }
}

int dump_lines(const char* file) {
  try {
    const toml::table t = toml::parse_file(file);
    bool first = true;
    std::cout << "[";
    walk(t, "", first);
    std::cout << "]\n";
    return 0;
  } catch (const toml::parse_error& e) {
    std::cerr << file << ": " << e.description() << "\n";
    return 2;
  }
}

} // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--lines") {
    return dump_lines(argv[2]);
  }
  if (argc != 2) {
    std::cerr << "usage: case_dump CASE.toml | case_dump --lines FILE.toml\n";
    return 64;
  }
  try {
    const coupler::Case c = coupler::Case::load(argv[1]);
    std::cout << c.to_json() << "\n";
    return 0;
  } catch (const coupler::CaseError& e) {
    std::cout << "{\"code\":" << quote(e.code()) << ",\"file\":" << quote(e.file())
              << ",\"key\":" << quote(e.key()) << ",\"line\":" << e.line()
              << ",\"message\":" << quote(e.message()) << ",\"what\":" << quote(e.what()) << "}\n";
    return 2;
  }
}
