#pragma once
/// Contact geometry of polygonal grains, from the overlap region (convex clipping).
///
/// Normal force model (area-based): F_n = k_n A / L_c, with A the overlap area (m^2), k_n the
/// case's normal stiffness (N/m) and L_c = r_i + r_j the sum of the bounding radii (2 r_i
/// against a wall). Why area-based: the overlap area is a continuous function of the two
/// poses, so the force has no jump when a vertex-edge contact becomes edge-edge or a vertex
/// slides past a corner, where a depth (closest-feature) measure switches features and jumps.
/// Why divide by L_c: two faces pressed flat with chord length L give F_n = k_n (L / L_c) delta,
/// a linear spring of stiffness k_n L / L_c <= k_n (a chord is never longer than the smaller
/// bounding diameter), so the disc formula for the critical time step, with k_n, bounds the
/// polygon contacts too. The normal is perpendicular to the chord joining the two points where
/// the boundaries cross (the direction in which the overlap area grows fastest), the contact
/// point is the overlap's centroid, and the equivalent depth A / chord drives the dashpot and
/// the energy ledger (exact for flat faces).
///
/// A disc meeting a polygon is represented by its area-equivalent regular 32-gon (fixed in the
/// world frame, so a rolling disc stays round); the area error of the overlap is O(1/32^2).

#include "dem/polygon.hpp"

#include <cstdint>
#include <vector>

namespace dem {

class System;
struct Particles;
struct Wall;

/// The overlap of particle i with particle j (or a wall), ready for the contact law.
struct OverlapGeometry {
  double area = 0.0;         ///< m^2
  double chord = 0.0;        ///< m, length of the chord joining the boundary crossings
  double nx = 0.0, ny = 0.0; ///< unit normal, from j to i
  double px = 0.0, py = 0.0; ///< m, centroid of the overlap (the contact point)
};

/// Reused buffers, so a contact loop does not allocate.
struct OverlapScratch {
  std::vector<double> ox, oy, tx, ty, dist; // the clipped polygon, the clip's distances
  std::vector<int> otag, ttag, untagged;    // the line each clipped vertex's edge lies on
  std::vector<double> ax, ay, bx, by;       // world vertices of the two shapes
  std::vector<double> anx, any, bnx, bny;   // their edges' unit inward normals
};

/// A convex counter-clockwise polygon in the world frame, as the overlap needs it: vertices,
/// the unit inward normal of each edge (edge k runs from vertex k - 1 to k), a centre, a
/// radius that bounds every vertex's distance from it (infinity: unknown) and one of a circle
/// inside (the pair surely overlaps when the centres are closer than the two), and the
/// longest edge (the scale of the chord test's tolerance).
struct ShapeView {
  const double* x = nullptr;
  const double* y = nullptr;
  const double* nx = nullptr;
  const double* ny = nullptr;
  std::size_t n = 0;
  double cx = 0.0, cy = 0.0, radius = 0.0; ///< m
  double scale = 0.0;                      ///< m
  double inner = 0.0; ///< m, a circle about the centre inside the shape (0: unknown)
};

/// Overlap of shape a with shape b (the clipping shape, whose normals it uses); (fdx, fdy) as
/// below. Returns false when they do not overlap. `apart` (optional, kept per pair between
/// calls, 0 at first): the edge that last proved the pair apart, tried first and updated; it
/// changes what a call costs, never what it returns.
bool polygon_overlap(const ShapeView& a, const ShapeView& b, double fdx, double fdy,
                     OverlapGeometry& g, OverlapScratch& s, std::uint16_t* apart = nullptr);

/// Every polygon particle's world vertices and edge normals at the current poses, computed
/// once per force evaluation (one sine and cosine per grain, not per contact).
struct PolygonPoses {
  std::vector<std::uint32_t> start; ///< per particle: its first vertex (discs: none)
  std::vector<std::uint32_t> shape; ///< per polygon particle: its index in Particles::polygons
  std::vector<double> x, y, nx, ny; ///< per vertex
  std::vector<std::uint32_t> shape_start; ///< per shape: its first body-frame normal
  std::vector<double> body_x, body_y;     ///< per shape vertex: the vertices these were made of
  std::vector<double> body_nx, body_ny;   ///< per shape vertex: edge normals, body frame
  std::vector<double> shape_scale;        ///< per shape: its longest edge, m
  std::vector<double> shape_inner;        ///< per shape: its inscribed radius about the centroid, m
  /// Recomputes the poses of every polygon of p; call by every thread of a team (or one).
  void update(const Particles& p);
  std::size_t bytes() const; ///< what the arrays hold (their capacities)
};

/// Overlap of two convex counter-clockwise polygons given by world vertices. (fdx, fdy) is a
/// direction from j to i used only when the overlap has no chord (one shape inside the other).
/// Returns false when they do not overlap.
bool polygon_overlap(const double* xi, const double* yi, std::size_t ni, const double* xj,
                     const double* yj, std::size_t nj, double fdx, double fdy, OverlapGeometry& g,
                     OverlapScratch& s);

/// Overlap of a convex polygon with the half-plane behind a line wall through (x0, y0) whose
/// unit normal (nx, ny) points to the particle side. Returns false when apart.
bool half_plane_overlap(const double* xi, const double* yi, std::size_t ni, double x0, double y0,
                        double nx, double ny, OverlapGeometry& g, OverlapScratch& s);

/// Overlap of a convex polygon with a segment wall. A segment is the face of a solid on the
/// side away from the particle's centre (cx, cy): the overlap is the part of the polygon behind
/// the segment's line and inside the strip the segment spans (its perpendiculars at the ends),
/// the normal is the segment's, pointing to the centre. A ring of chords (an annulus) is then
/// the same wall as its polygon, up to wedges of the chords' turning angle at the joints.
bool segment_overlap(const double* xi, const double* yi, std::size_t ni, double cx, double cy,
                     const Wall& w, OverlapGeometry& g, OverlapScratch& s);

/// World vertices of the particle at storage index k shifted by (sx, sy): a polygon's rotated
/// vertices, or a disc's area-equivalent polygon.
void world_vertices(const Particles& p, std::size_t k, double sx, double sy,
                    std::vector<double>& vx, std::vector<double>& vy);
/// Shape overlap of particles i and j (j shifted by (sx, sy), a periodic image) when at least
/// one of them is a polygon. Fills s.ax/ay (i) and s.bx/by (j). `grow_i` scales i's shape
/// about its centre first (a bond's gap tolerance).
bool particle_overlap(const Particles& p, std::size_t i, std::size_t j, double sx, double sy,
                      OverlapGeometry& g, OverlapScratch& s, double grow_i = 1.0);
/// Shape overlap of the polygon at index i with a line or segment wall. Fills s.ax/ay.
bool wall_overlap(const Particles& p, std::size_t i, const Wall& w, OverlapGeometry& g,
                  OverlapScratch& s);

/// Number of vertices of the polygon that stands for a disc in a disc-polygon contact.
inline constexpr int disc_polygon_vertices = 32;
/// World vertices of the area-equivalent regular polygon of a disc at (x, y), radius r.
void disc_polygon(double x, double y, double r, std::vector<double>& vx, std::vector<double>& vy);

/// The force kernel of a scene that holds polygons (one thread; disc-disc pairs use the same
/// law as the disc kernels). System::choose_kernel takes it only when a particle is a polygon,
/// so disc-only scenes keep their kernels untouched.
using PolygonKernelFn = void (*)(System&);
PolygonKernelFn polygon_kernel(const System& s, bool periodic);

} // namespace dem
