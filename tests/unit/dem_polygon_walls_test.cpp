// Polygons in the sand-production scene: against segment walls (the chords of an annulus),
// in the contact records the stress check reads, bonded only where the shapes touch, taken by
// the sink only when the shape touches it, and packed by compression in an annulus.

#include "dem/packing.hpp"
#include "dem/polygon_contact.hpp"
#include "dem/sink.hpp"
#include "dem/superquadric.hpp"
#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace {

using namespace dem;
constexpr double kPi = std::numbers::pi;
constexpr double kRho = 2650.0, kT = 1.0e-3; // kg/m^3, m
constexpr double kHalf = 1.0e-3;             // m, half side of the square grain

Polygon square() {
  return Superquadric{kHalf * std::sqrt(2.0), kHalf * std::sqrt(2.0), 2.0, 4, kPi / 4}.polygon();
}

// World vertices of the axis-aligned square centred at (cx, cy).
void square_at(double cx, double cy, std::vector<double>& x, std::vector<double>& y) {
  x = {cx - kHalf, cx + kHalf, cx + kHalf, cx - kHalf};
  y = {cy - kHalf, cy - kHalf, cy + kHalf, cy + kHalf};
}

TEST(DemPolygonWalls, SegmentOverlapIsTheSquaresPartBehindTheSegment) {
  std::vector<double> x, y;
  OverlapScratch s;
  OverlapGeometry g;
  const Wall floor = Wall::segment(-5e-3, 0.0, 5e-3, 0.0);
  // 0.1 mm deep over the whole face: area 2 h x 0.1 mm, chord 2 h, normal up (to the centre).
  square_at(0.0, kHalf - 1e-4, x, y);
  ASSERT_TRUE(segment_overlap(x.data(), y.data(), 4, 0.0, kHalf - 1e-4, floor, g, s));
  EXPECT_NEAR(g.area, 2 * kHalf * 1e-4, 1e-12 * kHalf * kHalf);
  EXPECT_NEAR(g.chord, 2 * kHalf, 1e-12);
  EXPECT_DOUBLE_EQ(g.nx, 0.0);
  EXPECT_DOUBLE_EQ(g.ny, 1.0);
  EXPECT_NEAR(g.py, -0.5e-4, 1e-12);
  // The same as the line wall through the segment (the half-plane's overlap).
  OverlapGeometry h;
  ASSERT_TRUE(half_plane_overlap(x.data(), y.data(), 4, 0.0, 0.0, 0.0, 1.0, h, s));
  EXPECT_NEAR(h.area, g.area, 1e-15);
  // From below, the normal points down: a segment is two-sided.
  square_at(0.0, -kHalf + 1e-4, x, y);
  ASSERT_TRUE(segment_overlap(x.data(), y.data(), 4, 0.0, -kHalf + 1e-4, floor, g, s));
  EXPECT_DOUBLE_EQ(g.ny, -1.0);
  EXPECT_NEAR(g.area, 2 * kHalf * 1e-4, 1e-12 * kHalf * kHalf);
  // Past the segment's end only the part inside its strip counts: the square spans
  // x in [4.5, 6.5] mm, the segment ends at 5 mm, so 0.5 mm of its face.
  square_at(5.5e-3, kHalf - 1e-4, x, y);
  ASSERT_TRUE(segment_overlap(x.data(), y.data(), 4, 5.5e-3, kHalf - 1e-4, floor, g, s));
  EXPECT_NEAR(g.area, 0.5e-3 * 1e-4, 1e-12 * kHalf * kHalf);
  EXPECT_NEAR(g.chord, 0.5e-3, 1e-12);
  // Wholly beyond the end: apart.
  square_at(7e-3, kHalf - 1e-4, x, y);
  EXPECT_FALSE(segment_overlap(x.data(), y.data(), 4, 7e-3, kHalf - 1e-4, floor, g, s));
}

// A square resting on a segment floor under gravity: the area spring carries m g at the
// depth the law gives, F = kn A / L_c with A = chord x depth, L_c = 2 r (wall), and the
// contact record the stress check reads says the same.
TEST(DemPolygonWalls, SquareRestsOnASegmentAtTheDepthOfTheLaw) {
  Particles p;
  p.polygons.push_back(square());
  p.add_polygon(0, 0, 0.0, kHalf, 0.0, kRho, kT);
  ContactLaw law;
  law.kn = 10.0; // soft: a depth of 1.5 % of the half side
  law.damping = DampingModel::Restitution;
  law.restitution = 0.2;
  Settings set;
  set.thickness = kT;
  set.gravity_y = -9.81;
  set.local_damping = 0.3;
  System s(std::move(p), {Wall::segment(-5e-3, 0.0, 5e-3, 0.0)},
           Domain{-1.0, 1.0, -1.0, 1.0, false, false}, law, set);
  s.setup();
  s.run(40000);
  const Particles& q = s.particles();
  const double mg = q.mass[0] * 9.81, r = kHalf * std::sqrt(2.0);
  const double depth = mg * 2.0 * r / (law.kn * 2.0 * kHalf);
  ASSERT_GT(depth, 1e-6); // the test sees the spring, not round-off
  // At rest to 1e-3 of the depth (local damping over hundreds of periods).
  EXPECT_NEAR(q.y[0], kHalf - depth, 1e-3 * depth);
  EXPECT_NEAR(q.theta[0], 0.0, 1e-9);
  const auto c = s.contacts();
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].id_j, -1); // wall 0
  EXPECT_NEAR(c[0].fn, mg, 1e-3 * mg);
  EXPECT_NEAR(c[0].ny, 1.0, 1e-12);
  EXPECT_NEAR(c[0].overlap, depth, 1e-3 * depth);
}

TEST(DemPolygonWalls, PolygonContactRecordCarriesTheKernelsForce) {
  // Two squares face to face, 0.1 mm overlap, at rest: the record's fn is kn A / (r_i + r_j)
  // and equals the force the kernel put on each.
  Particles p;
  p.polygons.push_back(square());
  p.add_polygon(0, 0, 0.0, 0.0, 0.0, kRho, kT);
  p.add_polygon(1, 0, 2 * kHalf - 1e-4, 0.0, 0.0, kRho, kT);
  ContactLaw law;
  law.kn = 1.0e4;
  Settings set;
  set.thickness = kT;
  System s(std::move(p), {}, Domain{-1.0, 1.0, -1.0, 1.0, false, false}, law, set);
  s.setup();
  const auto c = s.contacts();
  ASSERT_EQ(c.size(), 1u);
  const double r = kHalf * std::sqrt(2.0);
  const double fn = law.kn * (2 * kHalf * 1e-4) / (2 * r);
  EXPECT_NEAR(c[0].fn, fn, 1e-9 * fn);
  const Particles& q = s.particles();
  const std::size_t i = c[0].id_i == 0 ? 0 : 1;
  EXPECT_NEAR(std::hypot(q.fx[i], q.fy[i]), fn, 1e-9 * fn);
  EXPECT_NEAR(c[0].overlap, 1e-4, 1e-12);
}

std::size_t bonds_between_squares(double spacing, double gap_tolerance) {
  Particles p;
  p.polygons.push_back(square());
  p.add_polygon(0, 0, 0.0, 0.0, 0.0, kRho, kT);
  p.add_polygon(1, 0, spacing, 0.0, 0.0, kRho, kT);
  ContactLaw law;
  law.kn = 1.0e4;
  Settings set;
  set.thickness = kT;
  System s(std::move(p), {}, Domain{-1.0, 1.0, -1.0, 1.0, false, false}, law, set);
  BondLaw b;
  b.kn = 1.0e4;
  b.tensile_strength = b.shear_strength = 1.0;
  b.gap_tolerance = gap_tolerance;
  s.set_bond_law(b);
  s.setup();
  return s.bonds().size();
}

TEST(DemPolygonWalls, PolygonsAreBondedWhereTheShapesTouchNotTheirCircles) {
  // Bounding circles of radius 1.41 h overlap from 2.83 h; the faces meet at 2 h.
  EXPECT_EQ(bonds_between_squares(1.99 * kHalf, 0.0), 1u);
  EXPECT_EQ(bonds_between_squares(2.10 * kHalf, 0.0), 0u);
  // Within the gap tolerance (0.2 h against a gap of 0.1 h): bonded.
  EXPECT_EQ(bonds_between_squares(2.10 * kHalf, 0.2 * kHalf), 1u);
  EXPECT_EQ(bonds_between_squares(2.50 * kHalf, 0.2 * kHalf), 0u);
}

TEST(DemPolygonWalls, TheSinkTakesAPolygonWhenItsShapeTouches) {
  // A square with its face 0.1 h from the sink's edge: its bounding circle (1.41 h) reaches
  // 0.31 h into the sink, its shape does not; turned by 45 degrees its corner is 0.31 h in.
  const Sink sink{true, 0.0, 0.0, 5e-3};
  const DomainLimit none;
  for (const double angle : {0.0, kPi / 4}) {
    Particles p;
    p.polygons.push_back(square());
    p.add_polygon(0, 0, 5e-3 + 1.1 * kHalf, 0.0, angle, kRho, kT);
    p.add_disc(1, -5e-3 - 1.1 * kHalf, 0.0, 1.2 * kHalf, kRho, kT); // a disc: its circle
    std::vector<char> gone;
    std::vector<Removal> log;
    mark_removals(p, sink, none, 0.0, gone, log);
    EXPECT_EQ(gone[0], angle == 0.0 ? 0 : 1) << "angle " << angle;
    EXPECT_EQ(gone[1], 1);
  }
}

PackingResult annulus(double polygon_fraction) {
  PackingSpec spec;
  spec.n = 280;
  spec.radius_min = 4e-4;
  spec.radius_max = 6e-4;
  spec.region = PackingSpec::Region::Annulus;
  spec.inner_radius = 3e-3;
  spec.outer_radius = 10e-3;
  spec.method = PackingSpec::Method::Compression;
  spec.seed = 5;
  spec.settle_steps = 3000;
  spec.polygon_fraction = polygon_fraction;
  spec.polygon_radius = PackingSpec::PolygonRadius::Equivalent;
  spec.aspect_min = 0.7;
  spec.exponent_max = 4.0;
  spec.vertices_max = 8;
  ContactLaw law;
  law.kn = 1e6;
  law.damping = DampingModel::Restitution;
  law.restitution = 0.3;
  Settings set;
  set.thickness = 1.0;
  return make_packing(spec, law, set, Domain{-0.011, 0.011, -0.011, 0.011, false, false}, {},
                      2650.0);
}

TEST(DemPolygonPacking, PolygonsGrowByCompressionInAnAnnulus) {
  const PackingResult poly = annulus(1.0), disc = annulus(0.0);
  const Particles& p = poly.particles;
  ASSERT_EQ(p.size(), 280u);
  for (std::size_t k = 0; k < p.size(); ++k) {
    const Polygon* g = p.polygon_at(k);
    ASSERT_NE(g, nullptr);
    // Grown to full size: area-equivalent radius in the drawn range, the broad phase's radius
    // the shape's bounding radius, the mass the full shape's.
    const double r_eq = std::sqrt(g->area / kPi);
    EXPECT_GE(r_eq, 4e-4 * (1 - 1e-12));
    EXPECT_LE(r_eq, 6e-4 * (1 + 1e-12));
    EXPECT_NEAR(p.radius[k], g->bounding_radius, 1e-15);
    EXPECT_NEAR(p.mass[k], 2650.0 * g->area, 1e-12 * p.mass[k]);
    // Inside the annulus (centres clear of both rings by most of a grain).
    const double rho = std::hypot(p.x[k], p.y[k]);
    EXPECT_GT(rho, 3e-3);
    EXPECT_LT(rho, 10e-3);
  }
  // The same grain volumes in the same space: the solid fractions agree (the polygons' is a
  // little lower: corners hold them apart). 0.05: what separates a jammed packing of one shape
  // from another's, far below the 0.2 that polygons sized by their bounding circle lose.
  EXPECT_NEAR(poly.solid_fraction, disc.solid_fraction, 0.05);
  EXPECT_GT(poly.solid_fraction, 0.7);
}

} // namespace
