#pragma once
/// dem.h5: particle snapshots, contacts and the energy ledger, flushed after every snapshot so
/// a killed run keeps what it wrote; dem.xdmf beside it lets ParaView show the discs
/// (Polyvertex points with radius, velocity, angle, id, and shape in a polygon scene; the
/// polygon outlines are drawn from the polygons/ table, e.g. by a Python reader). A packing file is
/// the same format with one snapshot, so any snapshot file can start another case.
///
/// Layout:  /snapshots/NNNNNN/{id, position (N x 2), velocity (N x 2), theta, omega, radius,
///                              contacts/{id_i, id_j, fn, ft, point (M x 2)},
///                              fluid_force (N x 2, N; coupled runs, windows starting there)}
///          and, when the scene has polygons, shape (0 disc, 1 polygon), polygon (row in
///          polygons/, -1 for a disc), polygons/{offset (P+1: row starts in vertices),
///          vertices (V x 2, m, body frame: world = position + R(theta) v), area (m^2),
///          second_moment (m^4), bounding_radius (m)};
///          attributes time (s), step;   /energy/{step, time, kinetic, ...} (one row per snapshot)
///          /breaks/{time, id_i, id_j, mode (0 tensile, 1 shear), force (N)}, attribute n_intact;
///          /removed/{time, id, mass, radius, shape, reason (0 sink = produced, 1 left_domain)}

#include "dem/system.hpp"

#include <filesystem>
#include <string>

namespace dem {

class SnapshotFile {
public:
  /// Creates (truncates) `path`; the XDMF goes beside it with the extension .xdmf.
  explicit SnapshotFile(const std::filesystem::path& path);
  ~SnapshotFile();
  SnapshotFile(const SnapshotFile&) = delete;
  SnapshotFile& operator=(const SnapshotFile&) = delete;

  /// Appends one snapshot (and the ledger row), flushes, rewrites the XDMF.
  void write(const System& system, bool with_contacts);
  /// A snapshot of particles another engine holds (lammps_dem): the particle datasets and the
  /// time and step, no bonds, contacts or energy row.
  void write_state(const Particles& particles, double time, std::int64_t step);
  /// Adds `fluid_force` (N x 2, N, storage order of that snapshot) to the last snapshot: the
  /// fluid force a coupled run computed from exactly the state that snapshot holds.
  void add_fluid_force(const std::vector<double>& fx, const std::vector<double>& fy);
  int n_snapshots() const { return n_; }
  /// With each snapshot, also the stress averaged over `rings` rings between r_in and r_out
  /// about (cx, cy) (ring_stress: contacts and bonds) into /stress.
  void set_stress_rings(double cx, double cy, double r_in, double r_out, int rings) {
    stress_ = {cx, cy, r_in, r_out, static_cast<double>(rings)};
  }

private:
  std::vector<double> stress_; // cx, cy, r_in, r_out, rings; empty = no /stress
  void write_xdmf() const;
  std::filesystem::path path_;
  long long file_ = -1;
  int n_ = 0;
  std::vector<std::pair<double, std::size_t>> index_; // time, particle count per snapshot
  std::vector<char> has_shape_; // per snapshot: shape datasets written (polygon scene)
};

/// The last snapshot of a snapshot/packing file as particles (mass from density, thickness).
/// Polygon shapes come back bitwise as they were written (so do masses and inertias for the
/// same density and thickness); a snapshot without the shape datasets is all discs.
/// Throws std::runtime_error naming the file and the missing or inconsistent dataset.
Particles read_last_snapshot(const std::filesystem::path& path, double density, double thickness);

/// Writes `system`'s particles as a one-snapshot packing file.
void write_packing(const std::filesystem::path& path, const System& system);

} // namespace dem
