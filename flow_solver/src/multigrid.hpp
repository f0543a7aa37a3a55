#pragma once
// The multigrid core both multigrid preconditioners use (cg_gmg: levels of nested or
// coarsened meshes; cg_sa: levels by smoothed aggregation). Levels finest first, each with its
// operator (the caller's A on level 0, Galerkin products P^T A P below) in double precision
// for the residual and single precision for the smoother; a V-cycle of symmetric Gauss-Seidel
// (forward before, backward after the coarse correction) so CG may use it; a Cholesky factor on
// the coarsest level. Only the transfers differ between the two, so they are the caller's: an
// object with restrict_residual(l, res, coarse) (coarse = P_l^T res) and add_prolonged(l,
// coarse, z) (z += P_l coarse), P_l the prolongation from level l + 1 to level l.

#include "solver_kernels.hpp"

#include "flow/linear_solver.hpp"

#include <Eigen/SparseCholesky>

#include <string>
#include <vector>

namespace flow::kernels {

struct MultigridLevel {
  SparseMatrix a;                   // Galerkin operator (coarse levels)
  const SparseMatrix* op = nullptr; // a, or the caller's A on the finest level
  std::vector<float> value;         // op's values in single precision, for the smoother
  Eigen::VectorXd inv_diag;
  // What the smoother reads: value / inv_diag, or on the finest level the copy A's refresh
  // made (DarcySystem::keep_single_copy).
  const float* value_of = nullptr;
  const double* inv_diag_of = nullptr;
  Eigen::VectorXd r, z; // right-hand side and correction (coarse levels)
  Eigen::VectorXd res;  // residual after pre-smoothing (all but the coarsest)
  void point_at_own() {
    value_of = value.data();
    inv_diag_of = inv_diag.data();
  }
};

class Multigrid {
public:
  std::vector<MultigridLevel> levels; // finest first

  /// The finest level's operator is `a`; its single-precision values and inverse diagonal are
  /// the caller's copy when given (checked against A), else made here.
  void set_finest(const SparseMatrix& a, const SingleCopy& single, const std::string& who) {
    MultigridLevel& top = levels.front();
    top.op = &a;
    if (single.values != nullptr && single.inverse_diagonal != nullptr) {
      if (single.values->size() != static_cast<std::size_t>(a.nonZeros()) ||
          single.inverse_diagonal->size() != a.rows()) {
        throw std::invalid_argument(who + ": the single-precision copy does not match A");
      }
      top.value_of = single.values->data();
      top.inv_diag_of = single.inverse_diagonal->data();
    } else {
      single_and_inverse_diagonal(a, top.value, top.inv_diag, who);
      top.point_at_own();
    }
  }

  /// Level l's single-precision copy of its own operator (coarse levels, after a setup).
  void make_single(std::size_t l, const std::string& who) {
    MultigridLevel& level = levels[l];
    level.op = &level.a;
    single_and_inverse_diagonal(level.a, level.value, level.inv_diag, who);
    level.point_at_own();
  }

  /// The coarsest level's Cholesky factor. `same_pattern`: the coarsest operator has the
  /// pattern of the last call's (nested levels), so the ordering and symbolic work are kept.
  void factor_coarsest(bool same_pattern, const std::string& who) {
    coarse_col_ = *levels.back().op; // symmetric: the column-major copy the factor wants
    if (!same_pattern || !analysed_) {
      llt_.analyzePattern(coarse_col_);
      analysed_ = true;
    }
    llt_.factorize(coarse_col_);
    if (llt_.info() != Eigen::Success) {
      throw SolverError(who + ": coarsest-level factorisation failed (" +
                        std::to_string(coarse_col_.rows()) + " unknowns, not positive definite)");
    }
  }

  /// One V-cycle z = M^-1 r from level l down; returns r.z.
  template <class Transfers>
  double vcycle(const Transfers& t, std::size_t l, const Eigen::VectorXd& r, Eigen::VectorXd& z) {
    if (l + 1 == levels.size()) {
      z = llt_.solve(r);
      return r.dot(z);
    }
    MultigridLevel& level = levels[l];
    MultigridLevel& coarse = levels[l + 1];
    const SparseMatrix& a = *level.op;
    if (z.size() != r.size()) {
      z.resize(r.size());
    }
    forward_sweep_with_residual(a, level.value_of, level.inv_diag_of, r, z, level.res);
    t.restrict_residual(l, level.res, coarse.r);
    vcycle(t, l + 1, coarse.r, coarse.z);
    t.add_prolonged(l, coarse.z, z);
    return gauss_seidel(a, level.value_of, level.inv_diag_of, r, z, false);
  }

  /// CG preconditioned by one V-cycle, or the factor outright when there is one level.
  template <class Transfers>
  SolveStats solve(const Transfers& t, const SolverOptions& o, const std::string& who,
                   const Eigen::VectorXd& b, Eigen::VectorXd& x) {
    SolveStats s;
    s.method = who;
    const SparseMatrix& a = *levels.front().op;
    if (levels.size() == 1) {
      x = llt_.solve(b);
      s.residual = relative_residual(a, b, x);
    } else {
      s.iterations = pcg(
          a, b, x, o.rtol, o.balanced, o.max_iterations,
          [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) { return vcycle(t, 0, r, z); },
          s.residual, who, work_);
    }
    return s;
  }

private:
  PcgWorkspace work_;
  Eigen::SparseMatrix<double> coarse_col_;
  // The coarsest level has ~1e3 unknowns: a simplicial factor (Eigen's, AMD ordering) solves
  // it without the BLAS calls and the dense-block set-up a supernodal solve makes per V-cycle.
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt_;
  bool analysed_ = false;
};

} // namespace flow::kernels
