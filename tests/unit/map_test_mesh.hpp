#pragma once
// Meshes shared by the coupling-map unit tests (dem_map_*_test.cpp).

#include "coupler/coupling_mesh.hpp"

#include <array>
#include <cstddef>
#include <random>

namespace map_test {

/// A jittered n x n grid of [0, w]^2, each cell split into two counter-clockwise triangles.
/// Inner nodes move by at most 0.2 h per coordinate, so no triangle can invert (its heights
/// are >= h/sqrt 2); boundary nodes stay on the square.
inline coupler::CouplingMesh jittered_mesh(int n, double w, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jit(-0.2, 0.2);
  coupler::CouplingMesh m;
  const double h = w / n;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const bool inner = i > 0 && i < n && j > 0 && j < n;
      m.xy.push_back(i * h + (inner ? jit(rng) * h : 0.0));
      m.xy.push_back(j * h + (inner ? jit(rng) * h : 0.0));
    }
  }
  auto id = [&](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      m.triangles.insert(m.triangles.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.insert(m.triangles.end(), {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return m;
}

/// The vertices of triangle t as x0 y0 x1 y1 x2 y2.
inline std::array<double, 6> tri_of(const coupler::CouplingMesh& m, std::size_t t) {
  std::array<double, 6> v{};
  for (int k = 0; k < 3; ++k) {
    v[2 * k] = m.xy[2 * m.triangles[3 * t + k]];
    v[2 * k + 1] = m.xy[2 * m.triangles[3 * t + k] + 1];
  }
  return v;
}

} // namespace map_test
