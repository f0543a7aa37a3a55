// The neighbour list's build: the contact history carried across a re-sort by storage index
// (the usual path) is the history the id-pair path gives (the one removals and restarts use),
// entry by entry, for particle pairs and wall entries; and the list is the same whether the
// build's chunks run on one thread or on a team of two.

#include "dem/neighbor_list.hpp"
#include "dem/particles.hpp"
#include "dem/wall.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>

namespace {

using namespace dem;

// A polydisperse hex bed of nx x ny discs (radii +-20 % about 0.5 mm, touching where their
// sum exceeds the spacing), stored in a shuffled id order so the first build re-sorts it all,
// with a floor line and a left wall of segments for wall entries.
struct Scene {
  Particles p;
  Domain domain;
  std::vector<Wall> walls;
};

Scene make_scene(int nx, int ny, unsigned seed) {
  Scene s;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double a = 1.0e-3; // m, lattice spacing
  std::vector<std::int64_t> ids(static_cast<std::size_t>(nx * ny));
  std::iota(ids.begin(), ids.end(), 0);
  std::shuffle(ids.begin(), ids.end(), rng);
  std::size_t k = 0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double x = (i + 0.5 * (j % 2)) * a + 0.02 * a * u(rng);
      const double y = (j + 0.5) * a * 0.866 + 0.02 * a * u(rng);
      s.p.add_disc(ids[k++], x, y, 0.5 * a * (1.0 + 0.2 * u(rng)), 2650.0, 1.0e-3);
    }
  }
  s.domain = {-0.01, nx * a + 0.01, -0.01, ny * a + 0.01, false, false};
  s.walls.push_back(Wall::line(0.0, 0.0, 0.0, 1.0)); // the floor
  const double h = ny * a * 0.866 / 40;
  for (int q = 0; q < 40; ++q) { // the left side as 40 chords
    s.walls.push_back(Wall::segment(-0.45 * a, q * h, -0.45 * a, (q + 1) * h));
  }
  return s;
}

// A history value that names its pair, so a value carried to the wrong entry shows.
double pair_value(std::int64_t a, std::int64_t b) {
  const auto lo = std::min(a, b), hi = std::max(a, b);
  return 1.0e-9 * static_cast<double>(1 + lo) + 1.0e-15 * static_cast<double>(hi);
}

// Gives every touching entry its pair's history (shear, both dashpot forces, the rolling torque)
// and every wall entry its own; returns how many entries got one.
std::size_t mark_touching(NeighborList& nl, const Particles& p) {
  std::size_t marked = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::uint32_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
      double dx, dy;
      nl.separation(p, i, e, dx, dy);
      const double rr = p.radius[i] + p.radius[nl.other[e]];
      if (dx * dx + dy * dy < rr * rr) {
        const double v = pair_value(p.id[i], p.id[nl.other[e]]);
        nl.shear[e] = v;
        nl.dashpot[2 * e] = 2.0 * v;
        nl.dashpot[2 * e + 1] = -3.0 * v;
        nl.roll[e] = 5.0 * v;
        ++marked;
      }
    }
  }
  for (std::size_t k = 0; k < nl.wall_particle.size(); ++k) {
    const double v =
        1.0e-9 * static_cast<double>(1 + p.id[nl.wall_particle[k]] * 64 + nl.wall_index[k]);
    nl.wall_shear[k] = v;
    nl.wall_dashpot[2 * k] = v;
    nl.wall_dashpot[2 * k + 1] = -v;
    nl.wall_roll[k] = 7.0 * v;
    ++marked;
  }
  return marked;
}

// Moves every disc by up to a fifth of the skin, so the next build finds mostly the same pairs
// in another storage order.
void jiggle(Particles& p, double skin, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.2 * skin, 0.2 * skin);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.x[i] += u(rng);
    p.y[i] += u(rng);
  }
}

void build_on(int threads, NeighborList& nl, Scene& s, double skin) {
#pragma omp parallel num_threads(threads) if (threads > 1)
  {
#pragma omp single
    nl.build(s.p, s.domain, s.walls, skin, true, true);
  }
}

void expect_same_list(const NeighborList& a, const NeighborList& b) {
  EXPECT_EQ(a.offset, b.offset);
  EXPECT_EQ(a.other, b.other);
  EXPECT_EQ(a.shear, b.shear);
  EXPECT_EQ(a.dashpot, b.dashpot);
  EXPECT_EQ(a.roll, b.roll);
  EXPECT_EQ(a.wall_particle, b.wall_particle);
  EXPECT_EQ(a.wall_index, b.wall_index);
  EXPECT_EQ(a.wall_shear, b.wall_shear);
  EXPECT_EQ(a.wall_dashpot, b.wall_dashpot);
  EXPECT_EQ(a.wall_roll, b.wall_roll);
  EXPECT_EQ(a.reach(), b.reach());
}

// 160 x 60 discs: 9,600, so the build runs in several chunks (one per 2,048 particles).
TEST(DemNeighborList, HistoryByStorageIndexEqualsHistoryByIdPair) {
  const double skin = 1.0e-4; // m
  Scene s = make_scene(160, 60, 7);
  NeighborList nl;
  nl.build(s.p, s.domain, s.walls, skin, true, true);
  for (int round = 0; round < 3; ++round) {
    const std::size_t marked = mark_touching(nl, s.p);
    ASSERT_GT(marked, s.p.size()); // a bed with contacts: the carry has work to do
    jiggle(s.p, skin, 100 + round);
    Scene by_id = s;
    NeighborList nl_by_id = nl;
    nl_by_id.save_history(by_id.p); // what a removal does: the next build goes by id pair
    nl.build(s.p, s.domain, s.walls, skin, true, true);
    nl_by_id.build(by_id.p, by_id.domain, by_id.walls, skin, true, true);
    ASSERT_EQ(s.p.id, by_id.p.id);
    expect_same_list(nl, nl_by_id);
    // And the carried values are their pairs' own: every non-zero shear names its pair.
    std::size_t carried = 0;
    for (std::size_t i = 0; i < s.p.size(); ++i) {
      for (std::uint32_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
        if (nl.shear[e] != 0.0) {
          ASSERT_EQ(nl.shear[e], pair_value(s.p.id[i], s.p.id[nl.other[e]]));
          ASSERT_EQ(nl.dashpot[2 * e + 1], -3.0 * nl.shear[e]);
          ASSERT_EQ(nl.roll[e], 5.0 * nl.shear[e]);
          ++carried;
        }
      }
    }
    // The discs moved a fifth of the skin: nearly every touching pair is still listed.
    EXPECT_GT(static_cast<double>(carried),
              0.9 * static_cast<double>(marked - nl.wall_particle.size()));
    EXPECT_GT(nl.wall_particle.size(), 0u);
  }
}

TEST(DemNeighborList, SameListOnOneThreadAndOnTwo) {
  const double skin = 1.0e-4;
  Scene one = make_scene(160, 60, 11);
  Scene two = one;
  NeighborList a, b;
  build_on(1, a, one, skin);
  build_on(2, b, two, skin);
  for (int round = 0; round < 3; ++round) {
    mark_touching(a, one.p);
    mark_touching(b, two.p);
    jiggle(one.p, skin, 200 + round);
    jiggle(two.p, skin, 200 + round);
    build_on(1, a, one, skin);
    build_on(2, b, two, skin);
    ASSERT_EQ(one.p.id, two.p.id);
    ASSERT_EQ(one.p.x, two.p.x);
    expect_same_list(a, b);
  }
}

} // namespace
