#pragma once
/// The loops the project's own iterative solvers share (internal to flow_solver/src): CG on the
/// true residual and the single-precision Gauss-Seidel sweeps of the multigrid V-cycles
/// (cg_gmg on nested meshes, cg_sa on any mesh).

#include "coupler/clock.hpp"
#include "flow/darcy_system.hpp"
#include "flow/linear_solver.hpp"

#include <Eigen/Dense>

#include <chrono>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace flow::kernels {

using coupler::Clock;
using coupler::seconds_since;

/// A 1 where it is not zero (the rows next to held values of a stiffness matrix), 1^T A 1 and
/// ||A 1||^2: the deflation of CG by the constant vector.
struct Ones {
  std::vector<int> rows;
  std::vector<double> value;
  double total = 0.0, norm2 = 0.0;
};

/// r = b - A x (r may be null: the norm only) and returns ||r||^2; the sum of r's entries in
/// *sum and A 1 in *ones when given.
double residual_norm2(const SparseMatrix& a, const Eigen::VectorXd& b, const Eigen::VectorXd& x,
                      Eigen::VectorXd* r, double* sum = nullptr, Ones* ones = nullptr);
/// ||b - A x|| / ||b||.
double relative_residual(const SparseMatrix& a, const Eigen::VectorXd& b, const Eigen::VectorXd& x);

/// CG's four work vectors, kept by a solver across solves: at 1e6 unknowns allocating (and
/// page-faulting) 35 MB per exchange is not free.
struct PcgWorkspace {
  Eigen::VectorXd r, z, p, q;
  Ones ones;
};

/// Preconditioned CG from x (resized to zero if empty) until ||b - A x|| <= rtol ||b||;
/// `balanced`: deflated by the constant vector, so sum_i (b - A x)_i = 0 at every iterate (the
/// Darcy block's flux balance). `precond(r, z)` applies M^-1 and returns r.z. Returns the
/// iterations; throws SolverError (naming `method`) when it does not converge or the operator
/// is not positive definite.
int pcg(const SparseMatrix& a, const Eigen::VectorXd& b, Eigen::VectorXd& x, double rtol,
        bool balanced, int max_iterations,
        const std::function<double(const Eigen::VectorXd&, Eigen::VectorXd&)>& precond,
        double& residual, const std::string& method, PcgWorkspace& work);

/// A's values in single precision and the inverse of the rounded diagonal, in one pass; throws
/// SolverError naming `method` on a non-positive diagonal.
void single_and_inverse_diagonal(const SparseMatrix& a, std::vector<float>& out,
                                 Eigen::VectorXd& inv, const std::string& method);

/// One Gauss-Seidel sweep on A z = r (values `value`, rows forward or backward); returns the
/// sum of r_i z_i as each row leaves them.
double gauss_seidel(const SparseMatrix& a, const float* value, const double* inv_diag,
                    const Eigen::VectorXd& r, Eigen::VectorXd& z, bool forward);

/// Forward Gauss-Seidel from z = 0 and res = r - A z after it, in one pass over A (A must be
/// exactly symmetric with sorted rows).
void forward_sweep_with_residual(const SparseMatrix& a, const float* value, const double* inv_diag,
                                 const Eigen::VectorXd& r, Eigen::VectorXd& z,
                                 Eigen::VectorXd& res);

/// Rows of a sparse matrix, compressed (P and its transpose; A's own pattern is Eigen's).
struct Csr {
  int rows = 0, cols = 0;
  std::vector<int> ptr, col;
  std::vector<double> val;
};

/// Work arrays of galerkin(), kept across rebuilds (on this VM a fresh page costs more than
/// the arithmetic done on it).
struct GalerkinWork {
  std::vector<int> mark;
  std::vector<std::pair<int, double>> row;
  Csr b, pt, u;
};

/// t = m^T.
void transpose(const Csr& m, Csr& t);

/// out = P^T A P, exactly symmetric with sorted rows (the fused Gauss-Seidel sweep needs both):
/// B = A P row by row, then the upper triangle of P^T B, mirrored. A must be symmetric.
void galerkin(const SparseMatrix& a, const Csr& p, GalerkinWork& w, SparseMatrix& out);

} // namespace flow::kernels
