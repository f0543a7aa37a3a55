#pragma once
// Shared pieces of the flow verification tests: a degree-4 triangle quadrature and error norms
// of a P1 field against an exact solution.

#include "coupler/coupling_mesh.hpp"

#include <array>
#include <cmath>
#include <functional>
#include <span>
#include <vector>

namespace flow_test {

/// Dunavant's 6-point rule, exact for degree 4: barycentric points and weights (sum 1).
struct QuadPoint {
  double l0, l1, l2, w;
};
inline const std::array<QuadPoint, 6>& quadrature() {
  static const double a1 = 0.445948490915965, b1 = 1 - 2 * a1, w1 = 0.223381589678011;
  static const double a2 = 0.091576213509771, b2 = 1 - 2 * a2, w2 = 0.109951743655322;
  static const std::array<QuadPoint, 6> q = {{{a1, a1, b1, w1},
                                              {a1, b1, a1, w1},
                                              {b1, a1, a1, w1},
                                              {a2, a2, b2, w2},
                                              {a2, b2, a2, w2},
                                              {b2, a2, a2, w2}}};
  return q;
}

/// Kozeny-Carman mobility (C = 1e-10 m^2, viscosity `mu`) of the porosity wave
/// phi = 0.25 + 0.15 sin(40 x) cos(30 y) at each triangle's centroid: k spans about two decades.
inline std::vector<double> wave_mobility(const coupler::CouplingMesh& m, double mu) {
  std::vector<double> mobility(m.n_triangles());
  for (std::size_t e = 0; e < mobility.size(); ++e) {
    const std::int32_t* t = &m.triangles[3 * e];
    const double x = (m.xy[2 * t[0]] + m.xy[2 * t[1]] + m.xy[2 * t[2]]) / 3.0;
    const double y = (m.xy[2 * t[0] + 1] + m.xy[2 * t[1] + 1] + m.xy[2 * t[2] + 1]) / 3.0;
    const double phi = 0.25 + 0.15 * std::sin(40.0 * x) * std::cos(30.0 * y);
    mobility[e] = 1e-10 * phi * phi * phi / ((1 - phi) * (1 - phi)) / mu;
  }
  return mobility;
}

using Field = std::function<double(double, double)>;
using Gradient = std::function<std::array<double, 2>(double, double, std::size_t)>;

/// ||p_h - p||_L2 over the mesh; `exact(x, y, e)` may depend on the triangle e (fields with
/// jumps along element edges).
inline double l2_error(const coupler::CouplingMesh& m, std::span<const double> ph,
                       const std::function<double(double, double, std::size_t)>& exact) {
  double sum = 0.0;
  for (std::size_t e = 0; e < m.n_triangles(); ++e) {
    const std::int32_t* t = &m.triangles[3 * e];
    const double *a = &m.xy[2 * t[0]], *b = &m.xy[2 * t[1]], *c = &m.xy[2 * t[2]];
    const double area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
    for (const QuadPoint& q : quadrature()) {
      const double x = q.l0 * a[0] + q.l1 * b[0] + q.l2 * c[0];
      const double y = q.l0 * a[1] + q.l1 * b[1] + q.l2 * c[1];
      const double d = q.l0 * ph[t[0]] + q.l1 * ph[t[1]] + q.l2 * ph[t[2]] - exact(x, y, e);
      sum += q.w * area * d * d;
    }
  }
  return std::sqrt(sum);
}
inline double l2_error(const coupler::CouplingMesh& m, std::span<const double> ph,
                       const Field& exact) {
  return l2_error(m, ph, [&](double x, double y, std::size_t) { return exact(x, y); });
}

/// |p_h - p|_H1 given the P1 gradient per triangle (2 per triangle) and the exact gradient.
inline double h1_error(const coupler::CouplingMesh& m, std::span<const double> grad_h,
                       const Gradient& exact) {
  double sum = 0.0;
  for (std::size_t e = 0; e < m.n_triangles(); ++e) {
    const std::int32_t* t = &m.triangles[3 * e];
    const double *a = &m.xy[2 * t[0]], *b = &m.xy[2 * t[1]], *c = &m.xy[2 * t[2]];
    const double area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
    for (const QuadPoint& q : quadrature()) {
      const double x = q.l0 * a[0] + q.l1 * b[0] + q.l2 * c[0];
      const double y = q.l0 * a[1] + q.l1 * b[1] + q.l2 * c[1];
      const auto g = exact(x, y, e);
      const double dx = grad_h[2 * e] - g[0], dy = grad_h[2 * e + 1] - g[1];
      sum += q.w * area * (dx * dx + dy * dy);
    }
  }
  return std::sqrt(sum);
}

/// Load vector int f phi_i over the mesh (per unit thickness).
inline std::vector<double> load_vector(const coupler::CouplingMesh& m, const Field& f) {
  std::vector<double> load(m.n_nodes(), 0.0);
  for (std::size_t e = 0; e < m.n_triangles(); ++e) {
    const std::int32_t* t = &m.triangles[3 * e];
    const double *a = &m.xy[2 * t[0]], *b = &m.xy[2 * t[1]], *c = &m.xy[2 * t[2]];
    const double area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
    for (const QuadPoint& q : quadrature()) {
      const double x = q.l0 * a[0] + q.l1 * b[0] + q.l2 * c[0];
      const double y = q.l0 * a[1] + q.l1 * b[1] + q.l2 * c[1];
      const double v = q.w * area * f(x, y);
      load[t[0]] += v * q.l0;
      load[t[1]] += v * q.l1;
      load[t[2]] += v * q.l2;
    }
  }
  return load;
}

/// Observed rate between two meshes from errors and node counts (h ~ n^-1/2 in 2-D).
inline double rate(double e_coarse, double e_fine, double n_coarse, double n_fine) {
  return std::log(e_coarse / e_fine) / (0.5 * std::log(n_fine / n_coarse));
}

} // namespace flow_test
