#pragma once
/// The [flow] section of a case (coupler/case/schema/flow.toml documents every key), and the mesh
/// and porosity it describes.

#include "coupler/coupling_mesh.hpp"
#include "flow/linear_solver.hpp"
#include "flow/mesh_builder.hpp"
#include "flow/mesh_hierarchy.hpp"
#include "flow/permeability_law.hpp"

#include <algorithm>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace flow {

/// A [flow] value that cannot be used: names the file, the key and the value.
class ConfigError : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct MeshConfig {
  std::string kind;           ///< perforation | file | rings | rectangle
  std::filesystem::path file; ///< kind = file: the .msh, absolute
  PerforationSpec perforation;
  int n_rings{}, n_sectors{}; ///< kind = rings
  double width{}, height{};   ///< m, kind = rectangle
  int nx{}, ny{};             ///< kind = rectangle
  /// Uniform refinements of a coarse mesh (sizes x 2^L, or n / 2^L cells) that give the
  /// configured mesh as the finest of L + 1 nested levels (cg_gmg); 0 = mesh it directly.
  int refinements{};
  /// Boundary edges no physical group names: "refuse" (the mesh is refused, naming the first)
  /// or "no_flow" (they are natural, no-flux boundaries).
  std::string untagged_boundary;
};

struct PorosityConfig {
  std::string source;         ///< uniform | hdf5 | layers
  double value{};             ///< uniform porosity
  std::filesystem::path file; ///< hdf5: file, absolute
  std::string dataset;        ///< hdf5: dataset with one value per triangle
  std::string direction;      ///< layers: the coordinate that crosses the layers
  std::vector<double> bounds; ///< layers: m, n+1 increasing interface positions
  std::vector<double> values; ///< layers: n porosities
};

/// The drawdown brought in over time: every boundary pressure goes linearly from `reference`
/// (no flow) at t = start to its set value at t = start + duration. Steady Darcy flow is
/// linear in its Dirichlet data, so the field at a share s is reference + s (p - reference)
/// of the full solution: the solver solves for the full drawdown and scales.
struct RampConfig {
  double start{};     ///< s
  double duration{};  ///< s; 0 = no ramp
  double reference{}; ///< Pa, default the highest boundary pressure (the reservoir's)
  /// The share of the drawdown at time t (s), in [0, 1].
  double share(double t) const {
    if (!(duration > 0.0)) {
      return 1.0;
    }
    return std::clamp((t - start) / duration, 0.0, 1.0);
  }
};

/// The values come from the case (read_flow_config) or, in code, from schema_defaults(): no
/// struct here repeats a default of coupler/case/schema/flow.toml.
struct FlowConfig {
  std::filesystem::path case_file;
  double thickness{}; ///< m, out-of-plane thickness t
  double viscosity{}; ///< Pa s, mu
  std::size_t max_nodes{};
  std::string update;        ///< once | every_window | on_change
  double update_tolerance{}; ///< on_change: max |delta phi| that triggers a re-solve
  MeshConfig mesh;
  std::map<std::string, double> boundary_pressure; ///< Pa per Dirichlet tag
  PermeabilityLaw permeability;
  PorosityConfig porosity;
  SolverOptions solver;
  RampConfig ramp;

  std::vector<std::string> dirichlet_tags() const;
};

/// Reads [flow] from a case file through the schema-driven case reader (coupler::Case: keys,
/// types, ranges and defaults from coupler/case/schema/flow.toml), then makes the checks across
/// keys the schema cannot. Throws ConfigError "FILE:LINE: key 'flow.X': why".
FlowConfig read_flow_config(const std::filesystem::path& case_file);
/// As above, from the text of a whole case (tests); `name` stands for the file in messages,
/// `dir` resolves relative paths.
FlowConfig parse_flow_config(const std::string& text, const std::string& name,
                             const std::filesystem::path& dir);

/// Every [flow] key at its schema default (coupler/case/schema/flow.toml, the one place defaults
/// are written) and no boundary pressure: the start of a configuration made in code (tests,
/// benchmarks). The structs above hold no defaults of their own.
FlowConfig schema_defaults();

/// Generates (writing out_dir/mesh.msh for kind = perforation) or reads the mesh, then runs
/// check_mesh() against the case's boundaries and limits.
coupler::CouplingMesh build_mesh(const FlowConfig& config, const std::filesystem::path& out_dir);
/// As build_mesh(), with the coarser levels when flow.mesh.refinements > 0 (the finest level is
/// the one checked, solved and, for kind = perforation, written to out_dir/mesh.msh).
MeshHierarchy build_mesh_hierarchy(const FlowConfig& config, const std::filesystem::path& out_dir);

/// The standalone porosity per triangle (uniform, an HDF5 dataset, or layers by centroid).
std::vector<double> initial_porosity(const FlowConfig& config, const coupler::CouplingMesh& mesh);

} // namespace flow
