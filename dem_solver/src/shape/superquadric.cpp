#include "dem/superquadric.hpp"
#include "../message_number.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace dem {

void Superquadric::validate() const {
  if (!(a > 0.0) || !std::isfinite(a)) {
    throw std::invalid_argument("superquadric a = " + message_number(a) + " m: must be positive");
  }
  if (!(b > 0.0) || !std::isfinite(b)) {
    throw std::invalid_argument("superquadric b = " + message_number(b) + " m: must be positive");
  }
  if (!(m >= 1.0) || !std::isfinite(m)) {
    throw std::invalid_argument("superquadric m = " + message_number(m) +
                                ": must be >= 1 (m < 1 gives a non-convex shape, which the "
                                "polygon contact cannot handle)");
  }
  if (n < 3) {
    throw std::invalid_argument("superquadric n = " + std::to_string(n) +
                                " vertices: must be >= 3");
  }
  if (!std::isfinite(angle)) {
    throw std::invalid_argument("superquadric angle = " + message_number(angle) +
                                " rad: must be finite");
  }
}

Polygon Superquadric::polygon() const {
  validate();
  std::vector<double> x(static_cast<std::size_t>(n)), y(static_cast<std::size_t>(n));
  const double e = 2.0 / m, ca = std::cos(angle), sa = std::sin(angle);
  for (int k = 0; k < n; ++k) {
    const double t = 2.0 * std::numbers::pi * k / n;
    const double c = std::cos(t), s = std::sin(t);
    const double px = a * std::copysign(std::pow(std::abs(c), e), c);
    const double py = b * std::copysign(std::pow(std::abs(s), e), s);
    x[static_cast<std::size_t>(k)] = ca * px - sa * py;
    y[static_cast<std::size_t>(k)] = sa * px + ca * py;
  }
  return Polygon::from_vertices(std::move(x), std::move(y));
}

} // namespace dem
