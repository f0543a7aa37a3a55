#pragma once
// Number <-> text as the header carries it. The grammar is strict and shared with the Python
// codec (coupler/PROTOCOL.md "Numbers"), so both sides accept and reject the same spellings.

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <string_view>

namespace coupler {

/// %.17g, so a double survives the trip through text bit for bit; "inf", "-inf", "nan".
inline std::string format_f64(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// Decimal: [-+]?(D+(.D*)?|.D+)([eE][-+]?D+)?, or [-+]?(inf|nan). Nothing else (no spaces,
/// no hex, no "infinity").
inline std::optional<double> parse_f64(std::string_view s) {
  std::size_t i = 0;
  bool negative = false;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) {
    negative = s[i++] == '-';
  }
  std::string_view rest = s.substr(i);
  if (rest == "inf") {
    return negative ? -HUGE_VAL : HUGE_VAL;
  }
  if (rest == "nan") {
    return std::nan("");
  }
  auto digits = [&](std::size_t& j) {
    std::size_t start = j;
    while (j < s.size() && s[j] >= '0' && s[j] <= '9') {
      ++j;
    }
    return j - start;
  };
  std::size_t j = i;
  std::size_t n_int = digits(j);
  std::size_t n_frac = 0;
  if (j < s.size() && s[j] == '.') {
    ++j;
    n_frac = digits(j);
  }
  if (n_int + n_frac == 0) {
    return std::nullopt;
  }
  if (j < s.size() && (s[j] == 'e' || s[j] == 'E')) {
    ++j;
    if (j < s.size() && (s[j] == '+' || s[j] == '-')) {
      ++j;
    }
    if (digits(j) == 0) {
      return std::nullopt;
    }
  }
  if (j != s.size()) {
    return std::nullopt;
  }
  // from_chars takes no '+' sign; the sign is applied here instead.
  double v = 0.0;
  auto r = std::from_chars(s.data() + i, s.data() + s.size(), v, std::chars_format::general);
  if (r.ec == std::errc::result_out_of_range) {
    // Overflow reads as infinity and underflow as zero (or a denormal), as in Python's float().
    v = std::strtod(std::string(s.substr(i)).c_str(), nullptr);
  } else if (r.ec != std::errc() || r.ptr != s.data() + s.size()) {
    return std::nullopt;
  }
  return negative ? -v : v;
}

/// -?D+ in the int64 range.
inline std::optional<std::int64_t> parse_i64(std::string_view s) {
  if (s.empty() || s[0] == '+') {
    return std::nullopt;
  }
  std::int64_t v = 0;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) {
    return std::nullopt;
  }
  return v;
}

} // namespace coupler
