#pragma once
/// The linear solvers of flow/linear_solver.hpp, one file each (internal to flow_solver/src);
/// make_linear_solver() picks one by name.
///
///  * direct_solver.cpp:         CHOLMOD Cholesky.
///  * hypre_amg_solver.cpp:      cg_amg, CG + hypre BoomerAMG inside hypre.
///  * geometric_multigrid.cpp:   cg_gmg, CG + the project's geometric multigrid (nested or
///                               coarsened levels: mesh_hierarchy.hpp).
///  * smoothed_aggregation.cpp:  cg_sa, CG + the project's smoothed-aggregation multigrid (Vanek,
///                               Mandel & Brezina 1996) for any mesh: strength of connection,
///                               aggregates in dof order, the tentative prolongation smoothed by
///                               one damped Jacobi step on the filtered A, Galerkin coarse
///                               levels, Cholesky on the coarsest; the cg_gmg sweeps. Like
///                               cg_amg and cg_gmg, update() without `rebuild` keeps the coarse
///                               levels and smooths the finest with the current A.
///  * linear_solver.cpp:         cg_jacobi (the reference) and the factory.

#include "flow/linear_solver.hpp"

#include <memory>
#include <string>
#include <vector>

namespace flow {

/// `factorisation`: "simplicial" or "supernodal" (resolved already).
std::unique_ptr<LinearSolver> make_direct_solver(const std::string& factorisation);
std::unique_ptr<LinearSolver> make_cg_amg_solver(const SolverOptions& options);
std::unique_ptr<LinearSolver> make_cg_gmg_solver(const SolverOptions& options,
                                                 std::vector<Prolongation> transfers);
std::unique_ptr<LinearSolver> make_smoothed_aggregation_solver(const SolverOptions& options);

} // namespace flow
