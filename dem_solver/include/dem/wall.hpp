#pragma once
/// Rigid walls. They meet particles with the same contact law as particle pairs, with the
/// wall taken as infinitely heavy and flat (m_eff = m_i, R_eff = r_i).

#include <string>

namespace dem {

struct Wall {
  enum class Kind { Line, Segment };
  Kind kind = Kind::Line;
  /// Line: a point on it and the unit normal pointing to the side the particles are on
  /// (a one-sided half-plane: a particle whose centre crosses it is still pushed back).
  /// Segment: the two end points (two-sided, rounded ends).
  double x0 = 0.0, y0 = 0.0; ///< m
  double x1 = 0.0, y1 = 0.0; ///< m (Segment: second end; Line: unit normal nx, ny)

  static Wall line(double px, double py, double nx, double ny);
  static Wall segment(double ax, double ay, double bx, double by);

  /// Closest point of the wall to (px, py) and the signed distance along the contact normal
  /// (positive on the particle side); the contact normal points from the wall to the point.
  void closest(double px, double py, double& dist, double& nx, double& ny) const;
};

} // namespace dem
