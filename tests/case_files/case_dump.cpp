// Reads a case with the C++ reader and prints the filled-in case as canonical JSON (exit 0), or
// the error as one JSON object {"code","file","key","line","message","what"} (exit 2). The
// Python cross-check test (cross_check.py) compares this with the Python reader.

#include "coupler/case_file.hpp"

#include <iostream>

namespace {
std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\')
      out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}
} // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: case_dump CASE.toml\n";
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
