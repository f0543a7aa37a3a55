// WallGrid (neighbor_list.hpp): the walls a neighbour build measures against a particle must
// include every wall within reach of it, in increasing index, whatever the walls are.
#include "dem/neighbor_list.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

namespace {

// Within reach by the wall's own distance (what the build then tests).
bool within(const dem::Wall& w, double x, double y, double reach) {
  double d, nx, ny;
  w.closest(x, y, d, nx, ny);
  return d < reach;
}

void expect_superset(const dem::WallGrid& g, const std::vector<dem::Wall>& walls, double x,
                     double y, double reach) {
  const auto c = g.candidates(x, y);
  ASSERT_TRUE(std::is_sorted(c.begin(), c.end())) << x << " " << y;
  for (std::uint32_t w = 0; w < walls.size(); ++w) {
    if (within(walls[w], x, y, reach)) {
      EXPECT_TRUE(std::binary_search(c.begin(), c.end(), w))
          << "wall " << w << " within reach of (" << x << ", " << y << ") is missing";
    }
  }
}

} // namespace

TEST(WallGrid, AnnulusChordsAndLinesAreAllFoundAndFarWallsLeftOut) {
  // The coupled benches' annulus: 2 x 128 chords (r = 10 and 61 mm), plus a floor line and a
  // long diagonal segment, against points everywhere, on and beyond the walls.
  std::vector<dem::Wall> walls;
  for (const double r : {0.01, 0.061}) {
    for (int k = 0; k < 128; ++k) {
      const double a0 = 2 * std::numbers::pi * k / 128, a1 = 2 * std::numbers::pi * (k + 1) / 128;
      walls.push_back(dem::Wall::segment(r * std::cos(a0), r * std::sin(a0), r * std::cos(a1),
                                         r * std::sin(a1)));
    }
  }
  walls.push_back(dem::Wall::line(0.0, -0.07, 0.0, 1.0));
  walls.push_back(dem::Wall::segment(-0.08, -0.08, 0.08, 0.05));
  const double reach = 0.6e-3 + 1e-4; // rmax + skin of the bench
  dem::WallGrid g;
  g.build(walls, reach, 2 * 0.6e-3 + 1e-4, 10000);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.09, 0.09);
  std::size_t tested = 0;
  for (int k = 0; k < 20000; ++k) {
    const double x = u(rng), y = u(rng);
    expect_superset(g, walls, x, y, reach);
    tested += g.candidates(x, y).size();
  }
  // Points on the walls themselves (the contacts that matter), at +-reach/2 off them.
  for (const dem::Wall& w : walls) {
    if (w.kind == dem::Wall::Kind::Segment) {
      for (const double s : {0.0, 0.3, 1.0}) {
        for (const double off : {-0.5 * reach, 0.0, 0.5 * reach}) {
          const double ex = w.x1 - w.x0, ey = w.y1 - w.y0, len = std::hypot(ex, ey);
          expect_superset(g, walls, w.x0 + s * ex - off * ey / len, w.y0 + s * ey + off * ex / len,
                          reach);
        }
      }
    }
  }
  // The point of the grid: a particle sees a handful of the 258 walls, not all of them.
  EXPECT_LT(static_cast<double>(tested) / 20000.0, 10.0);
}

TEST(WallGrid, LinesOnlyOrNoWalls) {
  dem::WallGrid g;
  g.build({}, 1e-3, 1e-3, 100);
  EXPECT_TRUE(g.candidates(0.0, 0.0).empty());
  const std::vector<dem::Wall> lines = {dem::Wall::line(0, 0, 0, 1), dem::Wall::line(1, 0, -1, 0)};
  g.build(lines, 1e-3, 1e-3, 100);
  const auto c = g.candidates(5.0, -3.0);
  ASSERT_EQ(c.size(), 2u); // lines are unbounded: always candidates
  EXPECT_EQ(c[0], 0u);
  EXPECT_EQ(c[1], 1u);
}
