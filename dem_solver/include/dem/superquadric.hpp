#pragma once
/// The superquadric template of the paper's grains: |x/a|^m + |y/b|^m = 1, sampled at n points
/// to a convex n-gon and rotated by an angle. m = 2 is an ellipse, m -> infinity a rectangle,
/// m = 1 a rhombus; m < 1 is non-convex (star-like) and rejected.

#include "dem/polygon.hpp"

namespace dem {

struct Superquadric {
  double a = 1.0;     ///< m, half axis along x
  double b = 1.0;     ///< m, half axis along y
  double m = 2.0;     ///< exponent, >= 1 (convex)
  int n = 8;          ///< vertices, >= 3
  double angle = 0.0; ///< rad, rotation of the sampled polygon in its body frame

  /// Throws std::invalid_argument naming the parameter and its value (m < 1: non-convex).
  void validate() const;
  /// The sampled polygon (body frame, centroid at the origin). Vertex k sits at the
  /// superellipse point of parameter t_k = 2 pi k / n: (a sgn(c)|c|^(2/m), b sgn(s)|s|^(2/m)),
  /// which places vertices at the four tips for n divisible by 4 and is convex for m >= 1.
  Polygon polygon() const;
};

} // namespace dem
