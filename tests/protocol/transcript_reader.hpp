#pragma once
// Reading SCP transcripts (format: tests/protocol/transcripts/README.md), shared by the C++
// replay test and the scp_decode tool the differential test drives.
#include "coupler/codec.hpp"
#include "coupler/coupling_mesh.hpp"

#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace scp_test {

using namespace coupler;

struct Entry {
  std::string name;
  std::string expect = "ok";
  std::optional<Limits> limits;
  std::string read_kind;
  std::size_t n_nodes = 0, n_triangles = 0, n_tags = 0;
  std::vector<std::string> frames;
  std::vector<std::string> checks;
};

inline std::string unescape(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '\\') {
      out += s[i];
    } else if (s[i + 1] == 'n') {
      out += '\n';
      ++i;
    } else if (s[i + 1] == '\\') {
      out += '\\';
      ++i;
    } else if (s[i + 1] == 'x') {
      out += static_cast<char>(std::stoi(s.substr(i + 2, 2), nullptr, 16));
      i += 3;
    } else {
      throw std::runtime_error("bad escape in " + s);
    }
  }
  return out;
}

inline std::string unhex(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i + 1 < s.size(); i += 2) {
    { out += static_cast<char>(std::stoi(s.substr(i, 2), nullptr, 16)); }
  }
  return out;
}

inline std::vector<Entry> read_transcript_file(const std::string& file) {
  std::ifstream in(file);
  if (!in) {
    { throw std::runtime_error("cannot open transcript " + file); }
  }
  std::vector<Entry> entries;
  Entry e;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      { continue; }
    }
    auto sp = line.find(' ');
    std::string word = line.substr(0, sp);
    std::string rest = sp == std::string::npos ? "" : line.substr(sp + 1);
    if (word == "message") {
      e = Entry{};
      e.name = rest;
    } else if (word == "expect") {
      e.expect = rest == "ok" ? "ok" : rest.substr(rest.find(' ') + 1);
    } else if (word == "limits") {
      std::istringstream is(rest);
      Limits l;
      is >> l.max_message_bytes >> l.max_header_bytes >> l.max_arrays;
      e.limits = l;
    } else if (word == "read") {
      std::istringstream is(rest);
      is >> e.read_kind >> e.n_nodes >> e.n_triangles >> e.n_tags;
    } else if (word == "frame") {
      auto sp2 = rest.find(' ');
      std::string kind = rest.substr(0, sp2);
      std::string data = sp2 == std::string::npos ? "" : rest.substr(sp2 + 1);
      e.frames.push_back(kind == "hex" ? unhex(data) : unescape(data));
    } else if (word == "check") {
      e.checks.push_back(rest);
    } else if (word == "end") {
      entries.push_back(e);
    } else {
      throw std::runtime_error(file + ": unknown line " + line);
    }
  }
  return entries;
}

inline void read_against_mesh_sizes(const Entry& e, const Message& m) {
  if (e.read_kind == "MESH") {
    auto mesh = read_mesh_message(m);
    if (mesh.n_nodes() != e.n_nodes || mesh.n_triangles() != e.n_triangles ||
        mesh.n_tags() != e.n_tags) {
      { throw std::runtime_error(e.name + ": mesh sizes differ from the read line"); }
    }
  } else if (e.read_kind == "POROSITY") {
    read_porosity_message(m, e.n_triangles);
  } else if (e.read_kind == "PRESSURE") {
    read_pressure_message(m, e.n_nodes, e.n_tags);
  }
}

} // namespace scp_test
