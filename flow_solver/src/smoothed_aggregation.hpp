#pragma once
/// cg_sa: CG preconditioned by one V-cycle of smoothed-aggregation algebraic multigrid (Vanek,
/// Mandel & Brezina 1996), the project's own, for any mesh (no nested levels needed). Setup:
/// strength of connection, aggregates in dof order, the tentative prolongation smoothed by one
/// damped Jacobi step on the filtered A, Galerkin coarse operators, Cholesky on the coarsest
/// level. Cycle: single-precision symmetric Gauss-Seidel, the same sweeps as cg_gmg. Like
/// cg_amg and cg_gmg, update() without `rebuild` keeps the coarse levels and smooths the finest
/// with the current A.

#include "flow/linear_solver.hpp"

#include <memory>

namespace flow {

std::unique_ptr<LinearSolver> make_smoothed_aggregation_solver(const SolverOptions& options);

} // namespace flow
