#include "flow/linear_solver.hpp"

#include <Eigen/CholmodSupport>
#include <HYPRE.h>
#include <HYPRE_parcsr_ls.h>
#include <HYPRE_utilities.h>
#include <mpi.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <numeric>
#include <sstream>

namespace flow {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double relative_residual(const SparseMatrix& a, const Eigen::VectorXd& b,
                         const Eigen::VectorXd& x) {
  const double nb = b.norm();
  const double nr = (b - a * x).norm();
  return nb > 0.0 ? nr / nb : nr;
}

/// Preconditioned CG on the true residual. `precond(r, z)` applies M^-1. The recursive
/// residual drifts from the true one at tight tolerances, so after it converges the true
/// residual is recomputed and CG restarted from there if it is still above the target.
int pcg(const SparseMatrix& a, const Eigen::VectorXd& b, Eigen::VectorXd& x, double rtol,
        int max_iterations,
        const std::function<void(const Eigen::VectorXd&, Eigen::VectorXd&)>& precond,
        double& residual, const std::string& method) {
  const Eigen::Index n = b.size();
  const double nb = b.norm();
  if (x.size() != n) {
    x = Eigen::VectorXd::Zero(n);
  }
  if (nb == 0.0) {
    x.setZero();
    residual = 0.0;
    return 0;
  }
  const double target = rtol * nb;
  Eigen::VectorXd r(n), z(n), p(n), q(n);
  int it = 0;
  for (int restart = 0; restart < 5; ++restart) {
    r.noalias() = b - a * x;
    double rn = r.norm();
    if (rn <= target) {
      residual = rn / nb;
      return it;
    }
    precond(r, z);
    p = z;
    double rz = r.dot(z);
    while (it < max_iterations) {
      ++it;
      q.noalias() = a * p;
      const double pq = p.dot(q);
      if (!(pq > 0.0)) {
        throw SolverError(method + ": matrix or preconditioner not positive definite (p.Ap = " +
                          std::to_string(pq) + " at iteration " + std::to_string(it) + ")");
      }
      const double alpha = rz / pq;
      x.noalias() += alpha * p;
      r.noalias() -= alpha * q;
      rn = r.norm();
      if (!std::isfinite(rn)) {
        throw SolverError(method + ": residual became non-finite at iteration " +
                          std::to_string(it));
      }
      if (rn <= target) {
        break;
      }
      precond(r, z);
      const double rz_new = r.dot(z);
      p = z + (rz_new / rz) * p;
      rz = rz_new;
    }
    if (it >= max_iterations) {
      break;
    }
  }
  residual = relative_residual(a, b, x);
  if (residual <= rtol) {
    return it;
  }
  std::ostringstream os;
  os << method << ": not converged after " << it << " iterations (relative residual " << residual
     << ", tolerance " << rtol << ")";
  throw SolverError(os.str());
}

class DirectSolver final : public LinearSolver {
public:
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
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt_;
  bool analysed_ = false, reused_ = false;
  double setup_seconds_ = 0.0;
};

class CgJacobiSolver final : public LinearSolver {
public:
  explicit CgJacobiSolver(const SolverOptions& o) : options_(o) {}
  std::string name() const override { return "cg_jacobi"; }
  void update(const SparseMatrix& a, bool) override {
    const auto t0 = Clock::now();
    a_ = &a;
    inv_diag_ = a.diagonal().cwiseInverse();
    setup_seconds_ = seconds_since(t0);
  }
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    s.method = name();
    s.setup_seconds = setup_seconds_;
    const auto t0 = Clock::now();
    s.iterations = pcg(
        *a_, b, x, options_.rtol, options_.max_iterations,
        [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) { z = inv_diag_.cwiseProduct(r); },
        s.residual, name());
    s.solve_seconds = seconds_since(t0);
    return s;
  }

private:
  SolverOptions options_;
  const SparseMatrix* a_ = nullptr;
  Eigen::VectorXd inv_diag_;
  double setup_seconds_ = 0.0;
};

/// hypre needs MPI; a standalone run or a cosim child has not started it.
void ensure_mpi_and_hypre() {
  static bool done = false;
  if (done) {
    return;
  }
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    std::atexit([] {
      int finalised = 0;
      MPI_Finalized(&finalised);
      if (!finalised) {
        MPI_Finalize();
      }
    });
  }
  HYPRE_Init();
  done = true;
}

class CgAmgSolver final : public LinearSolver {
public:
  explicit CgAmgSolver(const SolverOptions& o) : options_(o) { ensure_mpi_and_hypre(); }
  ~CgAmgSolver() override { release(); }
  std::string name() const override { return "cg_amg"; }

  void update(const SparseMatrix& a, bool rebuild) override {
    a_ = &a;
    reused_ = have_setup_ && !rebuild;
    if (reused_) {
      setup_seconds_ = 0.0;
      return;
    }
    const auto t0 = Clock::now();
    release();
    const auto n = static_cast<HYPRE_Int>(a.rows());
    if (n == 0) {
      return;
    }
    HYPRE_IJMatrixCreate(MPI_COMM_SELF, 0, n - 1, 0, n - 1, &ij_);
    HYPRE_IJMatrixSetObjectType(ij_, HYPRE_PARCSR);
    std::vector<HYPRE_Int> sizes(static_cast<std::size_t>(n));
    for (HYPRE_Int i = 0; i < n; ++i) {
      sizes[i] = a.outerIndexPtr()[i + 1] - a.outerIndexPtr()[i];
    }
    HYPRE_IJMatrixSetRowSizes(ij_, sizes.data());
    HYPRE_IJMatrixInitialize(ij_);
    rows_.resize(static_cast<std::size_t>(n));
    std::iota(rows_.begin(), rows_.end(), 0);
    HYPRE_IJMatrixSetValues(ij_, n, sizes.data(), rows_.data(), a.innerIndexPtr(), a.valuePtr());
    HYPRE_IJMatrixAssemble(ij_);
    HYPRE_IJMatrixGetObject(ij_, reinterpret_cast<void**>(&par_));
    for (HYPRE_IJVector* v : {&rij_, &zij_}) {
      HYPRE_IJVectorCreate(MPI_COMM_SELF, 0, n - 1, v);
      HYPRE_IJVectorSetObjectType(*v, HYPRE_PARCSR);
      HYPRE_IJVectorInitialize(*v);
      HYPRE_IJVectorAssemble(*v);
    }
    HYPRE_IJVectorGetObject(rij_, reinterpret_cast<void**>(&rpar_));
    HYPRE_IJVectorGetObject(zij_, reinterpret_cast<void**>(&zpar_));

    HYPRE_BoomerAMGCreate(&amg_);
    HYPRE_BoomerAMGSetPrintLevel(amg_, 0);
    HYPRE_BoomerAMGSetCoarsenType(amg_, 10); // HMIS: cheap hierarchy for 2-D Laplacians
    HYPRE_BoomerAMGSetInterpType(amg_, 6);   // extended+i, pairs with HMIS
    HYPRE_BoomerAMGSetPMaxElmts(amg_, 4);    // bounds operator complexity
    HYPRE_BoomerAMGSetStrongThreshold(amg_, 0.25);
    HYPRE_BoomerAMGSetRelaxType(amg_, 6); // symmetric hybrid Gauss-Seidel: keeps M SPD for CG
    HYPRE_BoomerAMGSetNumSweeps(amg_, 1);
    // No aggressive coarsening: it makes the setup ~3x cheaper but doubles the CG iterations,
    // and with the hierarchy reused across exchanges the per-exchange time is what counts
    // (bench/flow: 3.6 s vs 5.9 s per exchange at 1e6 unknowns).
    HYPRE_BoomerAMGSetMaxIter(amg_, 1); // one V-cycle per preconditioner application
    HYPRE_BoomerAMGSetTol(amg_, 0.0);
    HYPRE_BoomerAMGSetup(amg_, par_, rpar_, zpar_);
    have_setup_ = true;
    setup_seconds_ = seconds_since(t0);
  }

  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    s.method = name();
    s.setup_seconds = setup_seconds_;
    s.setup_reused = reused_;
    const auto t0 = Clock::now();
    const auto n = static_cast<HYPRE_Int>(b.size());
    s.iterations = pcg(
        *a_, b, x, options_.rtol, options_.max_iterations,
        [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
          HYPRE_IJVectorSetValues(rij_, n, rows_.data(), r.data());
          HYPRE_ParVectorSetConstantValues(zpar_, 0.0);
          HYPRE_BoomerAMGSolve(amg_, par_, rpar_, zpar_);
          z.resize(n);
          HYPRE_IJVectorGetValues(zij_, n, rows_.data(), z.data());
        },
        s.residual, name());
    s.solve_seconds = seconds_since(t0);
    return s;
  }

private:
  void release() {
    if (amg_) {
      HYPRE_BoomerAMGDestroy(amg_);
      amg_ = nullptr;
    }
    if (ij_) {
      HYPRE_IJMatrixDestroy(ij_);
      ij_ = nullptr;
    }
    if (rij_) {
      HYPRE_IJVectorDestroy(rij_);
      rij_ = nullptr;
    }
    if (zij_) {
      HYPRE_IJVectorDestroy(zij_);
      zij_ = nullptr;
    }
    have_setup_ = false;
  }

  SolverOptions options_;
  const SparseMatrix* a_ = nullptr;
  HYPRE_IJMatrix ij_ = nullptr;
  HYPRE_ParCSRMatrix par_ = nullptr;
  HYPRE_IJVector rij_ = nullptr, zij_ = nullptr;
  HYPRE_ParVector rpar_ = nullptr, zpar_ = nullptr;
  HYPRE_Solver amg_ = nullptr;
  std::vector<HYPRE_Int> rows_;
  bool have_setup_ = false, reused_ = false;
  double setup_seconds_ = 0.0;
};

} // namespace

std::string resolve_solver_kind(const SolverOptions& o, std::size_t n) {
  if (o.kind == "auto") {
    return n < o.auto_threshold ? "direct" : "cg_amg";
  }
  return o.kind;
}

std::unique_ptr<LinearSolver> make_linear_solver(const SolverOptions& o, std::size_t n) {
  const std::string kind = resolve_solver_kind(o, n);
  if (kind == "direct") {
    return std::make_unique<DirectSolver>();
  }
  if (kind == "cg_amg") {
    return std::make_unique<CgAmgSolver>(o);
  }
  if (kind == "cg_jacobi") {
    return std::make_unique<CgJacobiSolver>(o);
  }
  throw std::invalid_argument("unknown solver '" + o.kind +
                              "' (expected auto, direct, cg_amg or cg_jacobi)");
}

} // namespace flow
