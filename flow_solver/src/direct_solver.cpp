#include "solvers.hpp"

#include "solver_kernels.hpp"

#include <Eigen/CholmodSupport>

#include <algorithm>

namespace flow {
namespace {

using namespace kernels;

class DirectSolver final : public LinearSolver {
public:
  explicit DirectSolver(const std::string& factorisation) {
    if (factorisation == "supernodal") {
      llt_.setMode(Eigen::CholmodSupernodalLLt);
    } else if (factorisation == "simplicial") {
      llt_.setMode(Eigen::CholmodSimplicialLLt);
    } else {
      throw std::invalid_argument("direct: factorisation '" + factorisation +
                                  "' (expected auto, simplicial or supernodal)");
    }
  }
  std::string name() const override { return "direct"; }
  void update(const SparseMatrix& a, bool) override {
    const auto t0 = Clock::now();
    a_ = &a;
    if (a.rows() == 0) {
      return;
    }
    // A is symmetric, so its CSR arrays are also its CSC arrays: copy them once into a
    // column-major matrix for CHOLMOD, then only the values per update.
    if (!analysed_) {
      col_ = Eigen::SparseMatrix<double>(a.rows(), a.cols());
      col_.resizeNonZeros(a.nonZeros());
      std::copy(a.outerIndexPtr(), a.outerIndexPtr() + a.rows() + 1, col_.outerIndexPtr());
      std::copy(a.innerIndexPtr(), a.innerIndexPtr() + a.nonZeros(), col_.innerIndexPtr());
    }
    std::copy(a.valuePtr(), a.valuePtr() + a.nonZeros(), col_.valuePtr());
    reused_ = analysed_;
    if (!analysed_) {
      llt_.analyzePattern(col_);
      analysed_ = true;
    }
    llt_.factorize(col_);
    if (llt_.info() != Eigen::Success) {
      throw SolverError("direct: CHOLMOD factorisation failed (matrix not positive definite?)");
    }
    setup_seconds_ = seconds_since(t0);
  }
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    s.method = name();
    s.setup_seconds = setup_seconds_;
    s.setup_reused = reused_;
    const auto t0 = Clock::now();
    if (b.size() == 0) {
      x.resize(0);
      return s;
    }
    x = llt_.solve(b);
    s.solve_seconds = seconds_since(t0);
    s.residual = relative_residual(*a_, b, x);
    // Cholesky of an SPD system is backward stable; 1e-8 leaves room for condition numbers of
    // strongly graded meshes with capped permeability contrasts while catching a broken factor.
    if (!(s.residual <= 1e-8)) {
      throw SolverError("direct: relative residual " + std::to_string(s.residual) +
                        " after the solve (expected round-off)");
    }
    return s;
  }

private:
  const SparseMatrix* a_ = nullptr;
  Eigen::SparseMatrix<double> col_;
  // Simplicial by default (SolverOptions::factorisation): the supernodal factorisation calls
  // the BLAS on its dense blocks, and bench/flow/blas.py measures which wins with which BLAS.
  Eigen::CholmodDecomposition<Eigen::SparseMatrix<double>, Eigen::Lower> llt_;
  bool analysed_ = false, reused_ = false;
  double setup_seconds_ = 0.0;
};

} // namespace

std::unique_ptr<LinearSolver> make_direct_solver(const std::string& factorisation) {
  return std::make_unique<DirectSolver>(factorisation);
}

} // namespace flow
