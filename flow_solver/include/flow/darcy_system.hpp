#pragma once
/// The P1 finite-element system of steady Darcy flow, -div( m grad p ) = f with m = k/mu per
/// triangle, Dirichlet pressure on tagged boundaries and zero flux elsewhere.
///
/// The sparsity pattern of the full stiffness K, a map from each element entry to its value
/// slot in K, and the free-free block A (constrained dofs eliminated into the right-hand side,
/// so A stays symmetric positive definite) are built once in the constructor. assemble_system()
/// then only refreshes values. Boundary fluxes come from the reactions K p - f at the
/// constrained nodes, which makes them discretely conservative.
///
/// Internally the nodes are renumbered along a Morton (Z-order) curve of their coordinates and
/// the free dofs follow that order: gmsh numbers nodes in insertion order, which scatters the
/// neighbours of a node across memory, and every sweep over A (assembly, CG, the AMG setup and
/// smoothers) then misses the cache on almost every entry (at 1e6 unknowns the renumbering cut
/// the hypre setup 5x and a V-cycle 2-3x). The numbering is invisible outside: nodal fields stay
/// in mesh order, and free_index() / restrict_to_free() / expand() map between the two.

#include "coupler/coupling_mesh.hpp"

#include <Eigen/Sparse>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace flow {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

/// A's values rounded to single precision (A's value order) and the inverse of each rounded
/// diagonal entry, 1 / double(float(a_ii)): what a single-precision smoother reads.
struct SingleCopy {
  const std::vector<float>* values = nullptr;
  const Eigen::VectorXd* inverse_diagonal = nullptr;
};

class DarcySystem {
public:
  /// `dirichlet_tags`: names of the boundaries whose nodes are constrained. The mesh must have
  /// passed check_mesh(). `thickness` (m) multiplies the fluxes.
  DarcySystem(const coupler::CouplingMesh& mesh, const std::vector<std::string>& dirichlet_tags,
              double thickness);

  std::size_t n_nodes() const { return free_index_.size(); }
  std::size_t n_free() const { return free_nodes_.size(); }
  std::size_t n_triangles() const { return triangles_.size() / 3; }
  std::size_t n_tags() const { return tag_names_.size(); }
  const std::vector<std::string>& tag_names() const { return tag_names_; }
  /// -1 for constrained nodes.
  std::int32_t free_index(std::size_t node) const { return free_index_[node]; }

  /// Pressure (Pa) held on every node of a Dirichlet tag.
  void set_boundary_pressure(const std::string& tag, double pressure);
  /// Pressure (Pa) per node; only constrained nodes are read (manufactured solutions).
  void set_dirichlet_values(std::span<const double> nodal_pressure);
  /// Load vector per node, int f phi_i dA (m^2/s per metre of thickness); zero by default.
  void set_load(std::span<const double> nodal_load);

  /// Refreshes K, A and the rhs from the mobility m = k/mu per triangle (m^2/(Pa s)).
  void assemble_system(std::span<const double> mobility);
  /// Makes assemble_system() also write A's single-precision copy (single_copy()), in the same
  /// pass: a solver that smooths in single precision then never reads A for it.
  void keep_single_copy(bool keep) { keep_single_ = keep; }
  /// Valid after assemble_system() with keep_single_copy(true).
  SingleCopy single_copy() const { return {&a_single_, &a_inverse_diagonal_single_}; }

  /// The free-free block (symmetric positive definite). Its pattern never changes.
  const SparseMatrix& matrix() const { return a_; }
  const Eigen::VectorXd& rhs() const { return b_; }

  /// Nodal pressure from the free values plus the Dirichlet values.
  void expand(const Eigen::VectorXd& x_free, std::vector<double>& pressure) const;
  /// The free values of a nodal field (warm starts).
  Eigen::VectorXd restrict_to_free(std::span<const double> pressure) const;

  /// Flux per tag, m^3/s, positive out of the domain: t * -(K p - f) summed over the
  /// constrained nodes of each Dirichlet tag (a node on two tags counts for the first one the
  /// constructor was given). Tags without a pressure carry zero flux by construction.
  std::vector<double> boundary_fluxes(std::span<const double> pressure) const;
  /// Darcy velocity -m grad p per triangle, (u_x, u_y) pairs, m/s.
  std::vector<double> darcy_velocity(std::span<const double> pressure,
                                     std::span<const double> mobility) const;
  /// grad p per triangle, (d/dx, d/dy) pairs, Pa/m.
  std::vector<double> pressure_gradient(std::span<const double> pressure) const;
  /// Total load t * sum f (m^3/s), the source term of the mass balance.
  double total_source() const;

private:
  /// assemble_system's pass over K's rows; Single also writes single_copy().
  template <bool Single> void refresh_rows();

  std::vector<double> xy_;
  std::vector<std::int32_t> triangles_;
  std::vector<std::string> tag_names_;
  double thickness_; // m

  std::vector<std::int32_t> free_index_; // node -> free dof, -1 if constrained
  std::vector<std::int32_t> free_nodes_; // free dof -> node
  std::vector<std::int32_t> node_tag_;   // constrained node -> tag index (else -1)
  std::vector<double> dirichlet_;        // Pa per node (constrained nodes only)
  std::vector<double> load_;             // per node

  // Internal (Morton) numbering: rank_[node] and its inverse order_[rank]; K's rows and
  // columns are ranks. Assembly visits the triangles in tri_order_ (sorted by their first
  // vertex's rank) with their vertices' coordinates copied to xy_rank_, so it streams memory.
  std::vector<std::int32_t> rank_, order_, tri_order_, tri_rank_;
  std::vector<double> xy_rank_;
  std::vector<double> mobility_sorted_; // m^2/(Pa s), per triangle in tri_order_
  // Full stiffness K in CSR (rows and columns are ranks).
  std::vector<std::int64_t> k_row_;
  std::vector<std::int32_t> k_col_;
  // K's values are kept only off A (constrained rows and columns): the entries in A are
  // written into A directly. slot_dest_ holds, per K slot, A's value index or ~(K slot).
  std::vector<double> k_val_;
  std::vector<std::int32_t> slot_dest_;
  // Row-order refresh (see the constructor): K's diagonal slot per row, and per off-diagonal
  // slot in CSR order its two triangles (tri_order_ indices; a boundary edge repeats its one
  // triangle with weight 0) and their geometric weights (m^0: (b_i b_j + c_i c_j) / 4A).
  std::vector<std::int32_t> diag_slot_;
  std::vector<std::int32_t> offdiag_tri_;
  std::vector<double> offdiag_w_;
  // A's entry s is K's slot a_source_[s]; the coupling list feeds the rhs.
  std::vector<std::int32_t> a_source_;
  struct Coupling {
    std::int32_t free_row;
    std::int32_t k_slot;
    std::int32_t node;
  };
  std::vector<Coupling> coupling_;

  SparseMatrix a_;
  Eigen::VectorXd b_;
  bool keep_single_ = false;
  std::vector<float> a_single_;
  Eigen::VectorXd a_inverse_diagonal_single_;
};

} // namespace flow
