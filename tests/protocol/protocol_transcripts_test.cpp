// Replays tests/protocol/transcripts/*.scpt against the C++ codec: the same files the Python
// codec replays (test_transcripts.py), so both read and reject the same bytes the same way.
#include "coupler/codec.hpp"
#include "coupler/coupling_mesh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

namespace {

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

std::string unescape(const std::string& s) {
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

std::string unhex(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i + 1 < s.size(); i += 2)
    out += static_cast<char>(std::stoi(s.substr(i, 2), nullptr, 16));
  return out;
}

std::vector<Entry> read_transcript(const std::string& file) {
  std::ifstream in(std::string(SANDCOSIM_SOURCE_DIR) + "/tests/protocol/transcripts/" + file);
  if (!in)
    throw std::runtime_error("cannot open transcript " + file);
  std::vector<Entry> entries;
  Entry e;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#')
      continue;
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

void read_against_mesh(const Entry& e, const Message& m) {
  if (e.read_kind == "MESH") {
    auto mesh = read_mesh_message(m);
    EXPECT_EQ(mesh.n_nodes(), e.n_nodes);
    EXPECT_EQ(mesh.n_triangles(), e.n_triangles);
    EXPECT_EQ(mesh.n_tags(), e.n_tags);
  } else if (e.read_kind == "POROSITY") {
    read_porosity_message(m, e.n_triangles);
  } else if (e.read_kind == "PRESSURE") {
    read_pressure_message(m, e.n_nodes, e.n_tags);
  }
}

std::vector<std::string> tokens(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  for (std::string t; is >> t;)
    out.push_back(t);
  return out;
}

// Bit-exact: the printed values are %.17g, which round-trips every double (NaN as NaN).
bool same_bits(const Array& a, const std::vector<std::string>& values) {
  if (a.size() != values.size())
    return false;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (a.dtype == DType::F64) {
      double got;
      std::memcpy(&got, a.bytes.data() + 8 * i, 8);
      double want = std::strtod(values[i].c_str(), nullptr);
      if (std::isnan(want) ? !std::isnan(got) : std::memcmp(&got, &want, 8) != 0)
        return false;
    } else {
      std::int64_t got = 0;
      if (a.dtype == DType::I32)
        got = a.to_i32()[i];
      else if (a.dtype == DType::I64)
        got = a.to_i64()[i];
      else
        got = a.to_u8()[i];
      if (got != std::stoll(values[i]))
        return false;
    }
  }
  return true;
}

TEST(Transcripts, GoodOnesCoverEveryMessageType) {
  std::set<std::string> types;
  for (const auto& e : read_transcript("good.scpt"))
    for (const auto& c : e.checks)
      if (c.rfind("type ", 0) == 0)
        types.insert(c.substr(5));
  EXPECT_EQ(types.size(), 9u);
  for (auto t :
       {"HELLO", "WELCOME", "MESH", "READY", "POROSITY", "PRESSURE", "HEARTBEAT", "ERROR", "BYE"})
    EXPECT_TRUE(types.count(t)) << t;
}

TEST(Transcripts, GoodOnesDecodeToTheirChecksAndReencodeByteIdentically) {
  for (const auto& e : read_transcript("good.scpt")) {
    SCOPED_TRACE(e.name);
    Message m = decode(e.frames, e.limits.value_or(Limits{}));
    read_against_mesh(e, m);
    std::size_t n_fields = 0, n_arrays = 0;
    for (const auto& c : e.checks) {
      auto t = tokens(c);
      if (t[0] == "type") {
        EXPECT_EQ(to_string(m.type), t[1]);
      } else if (t[0] == "sender") {
        EXPECT_EQ(m.sender, t[1]);
      } else if (t[0] == "window") {
        EXPECT_EQ(m.window, std::stoll(t[1]));
      } else if (t[0] == "time") {
        double want = std::strtod(t[1].c_str(), nullptr);
        EXPECT_EQ(std::memcmp(&m.time, &want, 8), 0) << t[1];
      } else if (t[0] == "field") {
        ++n_fields;
        // "field KEY VALUE": the value is the rest of the line.
        std::string key = t[1];
        std::size_t at = 6 + key.size() + 1;
        std::string value = at <= c.size() ? c.substr(at) : "";
        EXPECT_EQ(m.get(key), value) << key;
      } else if (t[0] == "array") {
        ++n_arrays;
        const Array& a = m.array(t[1]);
        EXPECT_EQ(to_string(a.dtype), t[2]);
        EXPECT_TRUE(same_bits(a, {t.begin() + 3, t.end()})) << t[1];
      }
    }
    EXPECT_EQ(m.fields.size(), n_fields);
    EXPECT_EQ(m.arrays.size(), n_arrays);
    EXPECT_EQ(encode(m), e.frames);
  }
}

TEST(Transcripts, BadOnesAreRejectedWithTheirCode) {
  auto entries = read_transcript("bad.scpt");
  EXPECT_GE(entries.size(), 40u);
  for (const auto& e : entries) {
    SCOPED_TRACE(e.name);
    try {
      Message m = decode(e.frames, e.limits.value_or(Limits{}));
      read_against_mesh(e, m);
      ADD_FAILURE() << "accepted";
    } catch (const ProtocolError& err) {
      EXPECT_EQ(err.code(), e.expect) << err.what();
    }
  }
}

} // namespace
