// The C++ codec on its own: round trips, the number grammar, encoder refusals, size limits.
#include "coupler/codec.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace {

using namespace coupler;

std::string code_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ProtocolError& e) {
    return e.code();
  }
  return "accepted";
}

TEST(Fnv1a64, MatchesTheReferenceVectors) {
  // Published FNV-1a 64 test vectors (Fowler/Noll/Vo).
  EXPECT_EQ(fnv1a64("", 0), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a", 1), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fnv1a64("foobar", 6), 0x85944171f73967e8ULL);
  // Chaining through the seed equals hashing the concatenation.
  EXPECT_EQ(fnv1a64("bar", 3, fnv1a64("foo", 3)), fnv1a64("foobar", 6));
}

TEST(Codec, RoundTripsEveryDtypeBitForBit) {
  std::mt19937_64 rng(7);
  std::vector<double> f(1000);
  for (auto& v : f) {
    std::uint64_t bits = rng();
    std::memcpy(&v, &bits, 8);
    if (!std::isfinite(v)) {
      v = 0.5; // arrays may carry NaN at the codec level, but bit-compare needs a fixed NaN
    }
  }
  std::vector<std::int32_t> i32 = {std::numeric_limits<std::int32_t>::min(), -1, 0, 1,
                                   std::numeric_limits<std::int32_t>::max()};
  std::vector<std::int64_t> i64 = {std::numeric_limits<std::int64_t>::min(), 42};
  std::vector<std::uint8_t> u8 = {0, 127, 255};
  Message m(MessageType::Pressure, "fluid");
  m.window = 12;
  m.time = 0.1 + 0.2;
  m.add(Array::f64("a", f));
  m.add(Array::i32("b", i32));
  m.add(Array::i64("c", i64));
  m.add(Array::u8("d", u8));
  m.add(Array::f64("empty", {}));
  m.set("stats.residual", 1e-300);
  m.set("text", std::string("UTF-8 \xc3\xbc and = signs"));

  Message r = decode(encode(m));

  EXPECT_EQ(r.type, MessageType::Pressure);
  EXPECT_EQ(r.sender, "fluid");
  EXPECT_EQ(r.window, 12);
  EXPECT_EQ(r.time, 0.1 + 0.2);
  EXPECT_EQ(r.fields, m.fields);
  ASSERT_EQ(r.arrays.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(r.arrays[i].name, m.arrays[i].name);
    EXPECT_EQ(r.arrays[i].dtype, m.arrays[i].dtype);
    EXPECT_EQ(r.arrays[i].bytes, m.arrays[i].bytes);
  }
  EXPECT_EQ(r.array("b").to_i32(), i32);
  EXPECT_EQ(r.array("d").to_u8(), u8);
  EXPECT_EQ(r.get_f64("stats.residual"), 1e-300);
}

TEST(Codec, TimeTextRoundTripsEveryDouble) {
  std::mt19937_64 rng(11);
  for (int i = 0; i < 20000; ++i) {
    std::uint64_t bits = rng();
    double t;
    std::memcpy(&t, &bits, 8);
    if (!std::isfinite(t)) {
      continue;
    }
    Message m(MessageType::Heartbeat, "x");
    m.time = t;
    double back = decode(encode(m)).time;
    ASSERT_EQ(std::memcmp(&back, &t, 8), 0) << t;
  }
}

TEST(Codec, HeaderIsCanonical) {
  Message m(MessageType::Porosity, "dem");
  m.window = 3;
  m.time = 0.003;
  m.set("zeta", std::string("1"));
  m.set("alpha", std::string("2"));
  m.add(Array::f64("porosity", std::vector<double>{0.5}));
  EXPECT_EQ(encode(m)[1], "type=POROSITY\nsender=dem\nwindow=3\ntime=0.0030000000000000001\n"
                          "array=porosity f64 1\nalpha=2\nzeta=1\n");
  EXPECT_EQ(encode(m)[0], "SCP/1");
}

TEST(Codec, NumberGrammarIsStrict) {
  Message m(MessageType::Welcome, "cosim");
  auto f64 = [&](const std::string& text) {
    m.fields["x"] = text;
    return m.get_f64("x");
  };
  EXPECT_EQ(f64("1"), 1.0);
  EXPECT_EQ(f64("+1.5e3"), 1500.0);
  EXPECT_EQ(f64(".5"), 0.5);
  EXPECT_EQ(f64("5."), 5.0);
  EXPECT_EQ(f64("-inf"), -HUGE_VAL);
  EXPECT_TRUE(std::isnan(f64("nan")));
  EXPECT_EQ(f64("1e999"), HUGE_VAL); // overflow reads as infinity, as Python's float() does
  EXPECT_EQ(f64("1e-999"), 0.0);
  for (const char* bad :
       {"", " 1", "1 ", "1_0", "0x10", "infinity", "1e", "e5", ".", "1.2.3", "--1", "NaN"}) {
    EXPECT_EQ(code_of([&] { f64(bad); }), "malformed") << "'" << bad << "'";
  }
  m.fields["n"] = "-12";
  EXPECT_EQ(m.get_i64("n"), -12);
  for (const char* bad : {"+1", "1.0", "99999999999999999999", "", "1e3"}) {
    m.fields["n"] = bad;
    EXPECT_EQ(code_of([&] { m.get_i64("n"); }), "malformed") << "'" << bad << "'";
  }
  EXPECT_EQ(code_of([&] { m.get("absent"); }), "malformed");
}

TEST(Codec, EncoderRefusesWhatADecoderWouldReject) {
  auto enc = [](auto&& edit) {
    Message m(MessageType::Bye, "cosim");
    edit(m);
    return code_of([&] { encode(m); });
  };
  EXPECT_EQ(enc([](Message& m) { m.set("bad key", std::string("v")); }), "malformed");
  EXPECT_EQ(enc([](Message& m) { m.set("k", std::string("two\nlines")); }), "malformed");
  EXPECT_EQ(enc([](Message& m) { m.set("window", std::string("1")); }), "malformed");
  EXPECT_EQ(enc([](Message& m) { m.sender = ""; }), "malformed");
  EXPECT_EQ(enc([](Message& m) { m.time = std::nan(""); }), "non_finite");
  EXPECT_EQ(enc([](Message& m) { m.window = -5; }), "out_of_range");
  EXPECT_EQ(enc([](Message& m) {
              m.add(Array::f64("a", std::vector<double>{1}));
              m.add(Array::f64("a", std::vector<double>{2}));
            }),
            "bad_array");
  EXPECT_EQ(enc([](Message& m) { m.set("k", std::string("v")); }), "accepted");
}

TEST(Codec, LimitsAreEnforced) {
  Message m(MessageType::Porosity, "dem");
  m.add(Array::f64("porosity", std::vector<double>(100, 0.5)));
  auto frames = encode(m);
  Limits tight;
  tight.max_message_bytes = 800; // the array alone is 800 bytes: tag and header push it over
  EXPECT_EQ(code_of([&] { decode(frames, tight); }), "oversize");
  Limits few;
  few.max_arrays = 0;
  EXPECT_EQ(code_of([&] { decode(frames, few); }), "oversize");
  Limits small_header;
  small_header.max_header_bytes = 10;
  EXPECT_EQ(code_of([&] { decode(frames, small_header); }), "oversize");
  // A header may promise any size: the promise is checked before a byte is allocated.
  frames[1].replace(frames[1].find("f64 100"), 7, "f64 18446744073709551615");
  EXPECT_EQ(code_of([&] { decode(frames); }), "malformed"); // beyond int64: not a count
  frames = encode(m);
  frames[1].replace(frames[1].find("f64 100"), 7, "f64 9223372036854775807");
  EXPECT_EQ(code_of([&] { decode(frames); }), "oversize");
}

TEST(Codec, ArrayAccessorsCheckTheDtype) {
  Array a = Array::i32("t", std::vector<std::int32_t>{1, 2, 3});
  EXPECT_EQ(a.size(), 3u);
  EXPECT_EQ(code_of([&] { a.to_f64(); }), "bad_array");
  Message m(MessageType::Mesh, "fluid");
  EXPECT_EQ(code_of([&] { m.array("xy"); }), "bad_array");
  EXPECT_EQ(m.find_array("xy"), nullptr);
}

TEST(Codec, TypeAndDtypeNamesRoundTrip) {
  for (auto t : {MessageType::Hello, MessageType::Welcome, MessageType::Mesh, MessageType::Ready,
                 MessageType::Porosity, MessageType::Pressure, MessageType::Heartbeat,
                 MessageType::Error, MessageType::Bye}) {
    EXPECT_EQ(message_type_from_string(to_string(t)), t);
  }
  EXPECT_FALSE(message_type_from_string("hello"));
  for (auto d : {DType::F64, DType::I32, DType::I64, DType::U8}) {
    EXPECT_EQ(dtype_from_string(to_string(d)), d);
  }
  EXPECT_EQ(dtype_size(DType::I32), 4u);
}

} // namespace
