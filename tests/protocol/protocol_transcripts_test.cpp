// Replays tests/protocol/transcripts/*.scpt against the C++ codec: the same files the Python
// codec replays (test_transcripts.py), so both read and reject the same bytes the same way.
#include "transcript_reader.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

namespace {

using namespace coupler;

using scp_test::Entry;

std::vector<Entry> read_transcript(const std::string& file) {
  return scp_test::read_transcript_file(std::string(SANDCOSIM_SOURCE_DIR) +
                                        "/tests/protocol/transcripts/" + file);
}

void read_against_mesh(const Entry& e, const Message& m) {
  EXPECT_NO_THROW(scp_test::read_against_mesh_sizes(e, m)) << e.name;
}

std::vector<std::string> tokens(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  for (std::string t; is >> t;) {
    out.push_back(t);
  }
  return out;
}

// Bit-exact: the printed values are %.17g, which round-trips every double (NaN as NaN).
bool same_bits(const Array& a, const std::vector<std::string>& values) {
  if (a.size() != values.size()) {
    return false;
  }
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (a.dtype == DType::F64) {
      double got;
      std::memcpy(&got, a.bytes.data() + 8 * i, 8);
      double want = std::strtod(values[i].c_str(), nullptr);
      if (std::isnan(want) ? !std::isnan(got) : std::memcmp(&got, &want, 8) != 0) {
        return false;
      }
    } else {
      std::int64_t got = 0;
      if (a.dtype == DType::I32) {
        got = a.to_i32()[i];
      } else if (a.dtype == DType::I64) {
        got = a.to_i64()[i];
      } else {
        got = a.to_u8()[i];
      }
      if (got != std::stoll(values[i])) {
        return false;
      }
    }
  }
  return true;
}

TEST(Transcripts, GoodOnesCoverEveryMessageType) {
  std::set<std::string> types;
  for (const auto& e : read_transcript("good.scpt")) {
    for (const auto& c : e.checks) {
      if (c.rfind("type ", 0) == 0) {
        types.insert(c.substr(5));
      }
    }
  }
  EXPECT_EQ(types.size(), 9u);
  for (auto t :
       {"HELLO", "WELCOME", "MESH", "READY", "POROSITY", "PRESSURE", "HEARTBEAT", "ERROR", "BYE"}) {
    EXPECT_TRUE(types.count(t)) << t;
  }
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
      scp_test::read_against_mesh_sizes(e, m);
      ADD_FAILURE() << "accepted";
    } catch (const ProtocolError& err) {
      EXPECT_EQ(err.code(), e.expect) << err.what();
    }
  }
}

} // namespace
