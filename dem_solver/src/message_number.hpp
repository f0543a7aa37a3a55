#pragma once
// A number as the DEM's error messages print it: 6 significant digits (8 for the case
// reader's values, whose last digits a user may have typed), shortest form ("%g").

#include <cstdio>
#include <string>

namespace dem {

inline std::string message_number(double v, int digits = 6) {
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

} // namespace dem
