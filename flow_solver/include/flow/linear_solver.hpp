#pragma once
/// Linear solvers for the SPD free-free Darcy block. The pattern of A never changes, so each
/// solver does its symbolic work once; update() gives it new values per exchange.
///
///  * "direct":    CHOLMOD simplicial Cholesky (through Eigen's CholmodSupport): the ordering
///                 and symbolic factorisation once, a numeric refactorisation per update.
///  * "cg_amg":    CG preconditioned by one hypre BoomerAMG V-cycle, the whole iteration inside
///                 hypre (HYPRE_ParCSRPCG). The hierarchy is rebuilt only when update() is told
///                 to (the model decides from how far k moved); otherwise update() refreshes
///                 just the fine-level values, in place, so CG iterates with the current A and
///                 the coarse levels keep the permeability of the last setup: CG stays correct
///                 with any fixed SPD preconditioner, it just needs a few more iterations.
///  * "cg_jacobi": plain diagonally preconditioned CG, the reference the others are tested against.
///  * "cg_gmg":    CG preconditioned by one V-cycle of the project's geometric multigrid:
///                 on nested meshes (flow.mesh.refinements >= 1) the prolongation from the
///                 parent nodes (copy, or the mean of an edge's two ends); on any other mesh
///                 levels coarsened from it (make_coarsened_prolongations: independent sets of
///                 nodes, linear interpolation from three). Galerkin coarse operators P^T A P,
///                 symmetric Gauss-Seidel (forward before, backward after the coarse
///                 correction, in the Morton order of the dofs) and a Cholesky factor on the
///                 coarsest level. Like cg_amg, the coarse levels are recomputed only when
///                 update() is told to rebuild; the fine level always smooths with the current A.
///  * "cg_sa":     CG preconditioned by one V-cycle of the project's smoothed-aggregation
///                 algebraic multigrid (smoothed_aggregation.hpp), for any mesh: the same
///                 smoother and reuse rule as cg_gmg, coarse levels built from A alone.
///  * "auto":      direct below SolverOptions::auto_threshold unknowns; above it cg_gmg when
///                 the mesh has a hierarchy, else cg_sa.
///
/// Convergence is checked on the true residual ||b - A x|| <= rtol ||b||; a solve that does
/// not get there throws SolverError. The project's own CG loops can also keep the sum of the
/// residual's entries at zero (set_balanced: CG deflated by the constant vector), which is the
/// Darcy model's flux balance, at no extra iterations.

#include "flow/darcy_system.hpp"

#include <Eigen/Dense>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace flow {

class SolverError : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct SolverOptions {
  // [flow.solver]: the defaults are the schema's (flow::schema_defaults().solver).
  std::string kind;     ///< auto | direct | cg_amg | cg_gmg | cg_sa | cg_jacobi
  double rtol{};        ///< relative residual the iterative solvers must reach
  int max_iterations{}; ///< per solve, iterative solvers
  double
      amg_rebuild_tolerance{};  ///< rebuild the AMG hierarchy when max |ln k/k_setup| exceeds this
  std::size_t auto_threshold{}; ///< unknowns at which auto switches from direct to multigrid
  /// Iterative solves start from the last solution (a coupled run's exchanges); false starts
  /// each from zero (bench/flow_vs_fenicsx --mode cold: the like-for-like full re-solve).
  bool warm_start = true;
  /// Relative imbalance of the boundary fluxes an iterative Darcy solve goes on to (below the
  /// fluid_mass check's default 1e-8: at rtol alone a solve can leave ~5e-8); 0 stops at rtol
  /// alone (bench/flow_vs_fenicsx: the same stopping rule as DOLFINx's).
  double flux_balance = 1e-9;
  /// direct: CHOLMOD's "simplicial" (no BLAS) or "supernodal" (dense blocks through the BLAS)
  /// factorisation, or "auto": by the size and the BLAS loaded (resolve_factorisation).
  std::string factorisation;
  /// Set by the model (LinearSolver::set_balanced), not a case key: the project's own CG keeps
  /// sum_i (b - A x)_i at zero, the flux balance of a Darcy solve.
  bool balanced = false;
};

struct SolveStats {
  std::string method;         ///< the solver that ran (auto resolved)
  int iterations = 0;         ///< CG iterations (0 for direct)
  double residual = 0.0;      ///< ||b - A x|| / ||b||, recomputed after the solve
  double setup_seconds = 0.0; ///< factorisation or AMG setup in the last update()
  double solve_seconds = 0.0; ///< triangular solves or CG iterations
  bool setup_reused = false;  ///< the AMG hierarchy / factor pattern came from an earlier update
};

class LinearSolver {
public:
  virtual ~LinearSolver() = default;
  virtual std::string name() const = 0;
  /// New values of A (same pattern as every earlier call). `rebuild` asks an AMG solver to
  /// rebuild its hierarchy; the first call always sets up.
  virtual void update(const SparseMatrix& a, bool rebuild) = 0;
  /// True for a solver that smooths with A in single precision (cg_gmg): it can take the
  /// rounded copy from whoever refreshes A (DarcySystem::keep_single_copy) instead of making
  /// it in a pass of its own over A.
  virtual bool wants_single_copy() const { return false; }
  /// update() with that copy; `single` must match `a` and live until the next update().
  virtual void update(const SparseMatrix& a, bool rebuild, const SingleCopy& single) {
    (void)single;
    update(a, rebuild);
  }
  /// Solves A x = b; x holds the initial guess on entry (iterative solvers warm-start from it).
  virtual SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) = 0;
  /// The relative residual an iterative solver stops at (a direct solver ignores it).
  virtual void set_rtol(double rtol) { (void)rtol; }
  /// The project's own CG solvers (cg_gmg, cg_sa, cg_jacobi) keep the sum of the residual's
  /// entries at zero (CG deflated by the constant vector); the others ignore it.
  virtual void set_balanced(bool balanced) { (void)balanced; }
  virtual bool iterative() const { return false; }
};

/// Interpolation from one multigrid level to the next finer one, in free-dof numbering (both
/// levels' Dirichlet nodes eliminated: a constrained parent contributes nothing).
struct Prolongation {
  std::size_t n_coarse = 0;       ///< free dofs of the coarse level
  int width = 2;                  ///< parents per fine dof: 2 nested (edge ends), 3 coarsened
  std::vector<std::int32_t> from; ///< `width` per fine free dof: coarse free dofs, -1 for none
  std::vector<double> weight;     ///< `width` per fine free dof, exact in single precision
  std::size_t n_fine() const { return from.size() / static_cast<std::size_t>(width); }
};

/// Throws std::invalid_argument naming an unknown kind. `transfers` (coarsest first, the last
/// one ending on A's dofs) is the multigrid hierarchy cg_gmg needs; it throws without one.
std::unique_ptr<LinearSolver> make_linear_solver(const SolverOptions& options,
                                                 std::size_t n_unknowns,
                                                 std::vector<Prolongation> transfers = {});

/// "auto" -> "supernodal" from 5e4 unknowns with an optimised BLAS (OpenBLAS), from 2e5 with
/// the reference BLAS, else "simplicial" (measured by bench/flow/blas.py); others unchanged.
std::string resolve_factorisation(const std::string& factorisation, std::size_t n_unknowns,
                                  bool optimised_blas);
/// Whether the BLAS this process loaded is OpenBLAS.
bool blas_is_optimised();

/// Resolves "auto" to the solver it picks for n_unknowns (cg_gmg with a hierarchy, else cg_sa).
std::string resolve_solver_kind(const SolverOptions& options, std::size_t n_unknowns,
                                bool has_hierarchy = false);

} // namespace flow
