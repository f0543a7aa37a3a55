#pragma once
/// The coupling mesh the fluid participant publishes (MESH), and the typed payloads of
/// POROSITY and PRESSURE, with the checks a receiver runs against the mesh.

#include "coupler/message.hpp"

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace coupler {

/// Linear triangles in 2-D. Owned by whoever holds it; copied into messages on send.
struct CouplingMesh {
  std::vector<double> xy;                   ///< m, node coordinates, 2 per node
  std::vector<std::int32_t> triangles;      ///< 3 node indices per triangle, counter-clockwise
  std::vector<std::int32_t> boundary_edges; ///< 2 node indices per tagged boundary edge
  std::vector<std::int32_t> edge_tags;      ///< one tag index per boundary edge
  std::vector<std::string> tag_names;       ///< tag index -> name ("outer", "well", ...)

  std::size_t n_nodes() const { return xy.size() / 2; }
  std::size_t n_triangles() const { return triangles.size() / 3; }
  std::size_t n_tags() const { return tag_names.size(); }
  /// Signed-positive triangle areas, m^2.
  std::vector<double> triangle_areas() const;
  /// FNV-1a over xy, triangles, boundary_edges, edge_tags and the tag names joined by ','.
  std::uint64_t hash() const;
  /// Index checks (in range, enough nodes, finite coordinates, non-degenerate triangles) and
  /// geometry checks (no sliver triangles, no fold: no edge used twice on the same side, no
  /// triangle's centroid inside another); throws ProtocolError(bad_mesh) naming the first
  /// offending entry.
  void validate() const;

private:
  template <class Fail> void check_geometry(const std::vector<double>& areas, Fail&& fail) const;

public:
};

/// CouplingMesh::hash() as the MESH and READY messages carry it: 16 lowercase hex digits.
std::string mesh_hash_hex(const CouplingMesh& mesh);

/// Validates the mesh (throws ProtocolError(bad_mesh)) and packs it with its hash.
Message make_mesh_message(const CouplingMesh& mesh, const std::string& sender);
/// Checks type (unexpected), arrays and dtypes (bad_array), n_nodes / n_triangles against the
/// arrays (length_mismatch), the mesh itself and the hash field (bad_mesh).
CouplingMesh read_mesh_message(const Message& m);

/// What the DEM sends each window (DESIGN.md §2 step 1).
struct PorosityData {
  std::vector<double> porosity;         ///< per triangle, 1 - S_e/A_e, in [0, 1]
  std::map<std::string, double> totals; ///< named figures (solid_area, removed_area, ...)
  std::int64_t steps = 0; ///< field `steps`: DEM steps of the window this state ends (0: absent)
  bool final = false;     ///< field `final=1`: the run's last state (no PRESSURE answers it)
};
/// The make_* functions check nothing about the values (the receiver does), so a test double
/// can send a bad field on purpose.
Message make_porosity_message(const PorosityData& d, std::int64_t window, double time,
                              const std::string& sender);
/// Throws ProtocolError(unexpected | bad_array | length_mismatch | non_finite | out_of_range)
/// naming the triangle; totals.<name> fields become totals[name] (must be finite numbers);
/// `steps` must be an integer >= 1 and `final` 0 or 1 (malformed, out_of_range).
PorosityData read_porosity_message(const Message& m, std::size_t n_triangles);

/// What a fluid model answers (DESIGN.md §2 step 3).
struct PressureData {
  std::vector<double> pressure; ///< Pa, per node
  std::vector<double> flux;     ///< m^3/s per tag (thickness included), positive out of the domain
  std::map<std::string, double> stats; ///< iterations, residual, solve_seconds, storage_change, ...
};
Message make_pressure_message(const PressureData& d, std::int64_t window, double time,
                              const std::string& sender);
/// Throws ProtocolError(unexpected | bad_array | length_mismatch | non_finite) naming the node
/// or tag; stats.<name> fields become stats[name].
PressureData read_pressure_message(const Message& m, std::size_t n_nodes, std::size_t n_tags);

} // namespace coupler
