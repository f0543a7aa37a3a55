#include "solvers.hpp"

#include "solver_kernels.hpp"

#include <HYPRE.h>
#include <HYPRE_parcsr_ls.h>
#include <HYPRE_utilities.h>
#include <_hypre_parcsr_mv.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <sstream>

namespace flow {
namespace {

using namespace kernels;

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

/// hypre's BoomerAMG settings, chosen on the 1e6-unknown perforation mesh (bench/flow/README.md
/// has the measurements). HMIS coarsening with extended+i interpolation truncated to 4 entries
/// per row is hypre's recommended set for 2-D Laplacians (operator complexity ~2); aggressive
/// coarsening halves the setup but doubles the CG iterations, a loss once the hierarchy is
/// reused across exchanges. The smoother is one forward hybrid Gauss-Seidel sweep on the way
/// down and one backward sweep on the way up: the V-cycle stays symmetric (so CG may use it)
/// at half the cost of a symmetric sweep at each visit, for about one more CG iteration.
void configure_boomeramg(HYPRE_Solver amg) {
  HYPRE_BoomerAMGSetPrintLevel(amg, 0);
  HYPRE_BoomerAMGSetCoarsenType(amg, 10); // HMIS
  HYPRE_BoomerAMGSetInterpType(amg, 6);   // extended+i
  HYPRE_BoomerAMGSetPMaxElmts(amg, 4);
  HYPRE_BoomerAMGSetStrongThreshold(amg, 0.25);
  HYPRE_BoomerAMGSetCycleRelaxType(amg, 3, 1); // down: forward hybrid Gauss-Seidel
  HYPRE_BoomerAMGSetCycleRelaxType(amg, 4, 2); // up: backward hybrid Gauss-Seidel
  HYPRE_BoomerAMGSetCycleRelaxType(amg, 9, 3); // coarsest: Gaussian elimination
  HYPRE_BoomerAMGSetNumSweeps(amg, 1);
  HYPRE_BoomerAMGSetMaxIter(amg, 1); // one V-cycle per preconditioner application
  HYPRE_BoomerAMGSetTol(amg, 0.0);
}

/// CG + BoomerAMG, both inside hypre (HYPRE_ParCSRPCG): no copies between Eigen and hypre per
/// iteration. The hypre matrix is built once with a map from its entries to A's value slots
/// (hypre stores the diagonal first in each row), so every update() refreshes the values in
/// place: the fine level of a reused hierarchy, which is also the operator CG iterates with,
/// always carries the current A; only the coarse levels keep the permeability of the last
/// setup. Convergence is judged on the true residual, recomputed here after hypre stops.
class CgAmgSolver final : public LinearSolver {
public:
  void set_rtol(double rtol) override { options_.rtol = rtol; }
  bool iterative() const override { return true; }
  explicit CgAmgSolver(const SolverOptions& o) : options_(o) { ensure_mpi_and_hypre(); }
  ~CgAmgSolver() override { release(); }
  std::string name() const override { return "cg_amg"; }

  void update(const SparseMatrix& a, bool rebuild) override {
    const auto t0 = Clock::now();
    a_ = &a;
    const auto n = static_cast<HYPRE_Int>(a.rows());
    if (ij_ && (n != n_ || a.nonZeros() != static_cast<Eigen::Index>(slot_.size()))) {
      release(); // a different pattern: start again
    }
    if (n == 0) {
      return;
    }
    if (!ij_) {
      create_matrix(a);
    }
    double* values = hypre_CSRMatrixData(hypre_ParCSRMatrixDiag(par_));
    const double* source = a.valuePtr();
    for (std::size_t k = 0; k < slot_.size(); ++k) {
      values[k] = source[slot_[k]];
    }
    reused_ = have_setup_ && !rebuild;
    if (!reused_) {
      if (pcg_) {
        HYPRE_ParCSRPCGDestroy(pcg_);
        HYPRE_BoomerAMGDestroy(amg_);
      }
      HYPRE_BoomerAMGCreate(&amg_);
      configure_boomeramg(amg_);
      HYPRE_ParCSRPCGCreate(MPI_COMM_SELF, &pcg_);
      HYPRE_PCGSetTwoNorm(pcg_, 1); // stop on ||r||_2, the criterion checked afterwards
      HYPRE_PCGSetAbsoluteTol(pcg_, 0.0);
      HYPRE_PCGSetPrintLevel(pcg_, 0);
      HYPRE_PCGSetPrecond(pcg_, reinterpret_cast<HYPRE_PtrToSolverFcn>(HYPRE_BoomerAMGSolve),
                          reinterpret_cast<HYPRE_PtrToSolverFcn>(HYPRE_BoomerAMGSetup), amg_);
      // PCG's setup runs the AMG setup on the current values.
      HYPRE_ParCSRPCGSetup(pcg_, par_, bpar_, xpar_);
      have_setup_ = true;
    }
    setup_seconds_ = seconds_since(t0);
  }

  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    s.method = name();
    s.setup_seconds = setup_seconds_;
    s.setup_reused = reused_;
    const auto t0 = Clock::now();
    const Eigen::Index n = b.size();
    if (x.size() != n) {
      x = Eigen::VectorXd::Zero(n);
    }
    const double nb = b.norm();
    if (n == 0 || nb == 0.0) {
      x.setZero();
      s.solve_seconds = seconds_since(t0);
      return s;
    }
    double* hb = hypre_VectorData(hypre_ParVectorLocalVector(bpar_));
    double* hx = hypre_VectorData(hypre_ParVectorLocalVector(xpar_));
    std::copy(b.data(), b.data() + n, hb);
    s.residual = relative_residual(*a_, b, x);
    // hypre's recursive residual can drift from the true one at tight tolerances: restart
    // from the current x until the true residual is below the target (a few times at most).
    for (int restart = 0; restart < 5 && s.residual > options_.rtol; ++restart) {
      const int budget = options_.max_iterations - s.iterations;
      if (budget <= 0) {
        break;
      }
      std::copy(x.data(), x.data() + n, hx);
      // hypre's relative criterion is ||r|| <= tol ||b||; relative to this restart's b.
      HYPRE_PCGSetTol(pcg_, options_.rtol);
      HYPRE_PCGSetMaxIter(pcg_, budget);
      HYPRE_ParCSRPCGSolve(pcg_, par_, bpar_, xpar_);
      HYPRE_ClearAllErrors(); // "not converged" is judged below, on the true residual
      HYPRE_Int its = 0;
      HYPRE_PCGGetNumIterations(pcg_, &its);
      s.iterations += its;
      std::copy(hx, hx + n, x.data());
      s.residual = relative_residual(*a_, b, x);
      if (!std::isfinite(s.residual)) {
        throw SolverError(name() + ": residual became non-finite after " +
                          std::to_string(s.iterations) + " iterations");
      }
      if (its == 0) {
        break; // hypre saw nothing to do, yet the true residual is above the target
      }
    }
    s.solve_seconds = seconds_since(t0);
    if (!(s.residual <= options_.rtol)) {
      std::ostringstream os;
      os << name() << ": not converged after " << s.iterations << " iterations (relative residual "
         << s.residual << ", tolerance " << options_.rtol << ")";
      throw SolverError(os.str());
    }
    return s;
  }

private:
  void create_matrix(const SparseMatrix& a) {
    n_ = static_cast<HYPRE_Int>(a.rows());
    HYPRE_IJMatrixCreate(MPI_COMM_SELF, 0, n_ - 1, 0, n_ - 1, &ij_);
    HYPRE_IJMatrixSetObjectType(ij_, HYPRE_PARCSR);
    std::vector<HYPRE_Int> sizes(static_cast<std::size_t>(n_)), rows(sizes.size());
    for (HYPRE_Int i = 0; i < n_; ++i) {
      sizes[i] = a.outerIndexPtr()[i + 1] - a.outerIndexPtr()[i];
    }
    std::iota(rows.begin(), rows.end(), 0);
    HYPRE_IJMatrixSetRowSizes(ij_, sizes.data());
    HYPRE_IJMatrixInitialize(ij_);
    HYPRE_IJMatrixSetValues(ij_, n_, sizes.data(), rows.data(), a.innerIndexPtr(), a.valuePtr());
    HYPRE_IJMatrixAssemble(ij_);
    void* object = nullptr;
    HYPRE_IJMatrixGetObject(ij_, &object);
    par_ = static_cast<hypre_ParCSRMatrix*>(object);
    hypre_CSRMatrix* diag = hypre_ParCSRMatrixDiag(par_);
    const HYPRE_Int* hi = hypre_CSRMatrixI(diag);
    const HYPRE_Int* hj = hypre_CSRMatrixJ(diag);
    if (hi[n_] != a.nonZeros()) {
      throw SolverError("cg_amg: hypre holds " + std::to_string(hi[n_]) + " entries of A's " +
                        std::to_string(a.nonZeros()));
    }
    slot_.resize(static_cast<std::size_t>(hi[n_]));
    for (HYPRE_Int i = 0; i < n_; ++i) {
      const int* begin = a.innerIndexPtr() + a.outerIndexPtr()[i];
      const int* end = a.innerIndexPtr() + a.outerIndexPtr()[i + 1];
      for (HYPRE_Int k = hi[i]; k < hi[i + 1]; ++k) {
        const int* at = std::lower_bound(begin, end, hj[k]);
        if (at == end || *at != hj[k]) {
          throw SolverError("cg_amg: hypre's pattern differs from A's in row " + std::to_string(i));
        }
        slot_[static_cast<std::size_t>(k)] = static_cast<int>(at - a.innerIndexPtr());
      }
    }
    for (HYPRE_IJVector* v : {&bij_, &xij_}) {
      HYPRE_IJVectorCreate(MPI_COMM_SELF, 0, n_ - 1, v);
      HYPRE_IJVectorSetObjectType(*v, HYPRE_PARCSR);
      HYPRE_IJVectorInitialize(*v);
      HYPRE_IJVectorAssemble(*v);
    }
    HYPRE_IJVectorGetObject(bij_, &object);
    bpar_ = static_cast<hypre_ParVector*>(object);
    HYPRE_IJVectorGetObject(xij_, &object);
    xpar_ = static_cast<hypre_ParVector*>(object);
  }

  void release() {
    if (pcg_) {
      HYPRE_ParCSRPCGDestroy(pcg_);
      pcg_ = nullptr;
    }
    if (amg_) {
      HYPRE_BoomerAMGDestroy(amg_);
      amg_ = nullptr;
    }
    if (ij_) {
      HYPRE_IJMatrixDestroy(ij_);
      ij_ = nullptr;
    }
    for (HYPRE_IJVector* v : {&bij_, &xij_}) {
      if (*v) {
        HYPRE_IJVectorDestroy(*v);
        *v = nullptr;
      }
    }
    slot_.clear();
    have_setup_ = false;
  }

  SolverOptions options_;
  const SparseMatrix* a_ = nullptr;
  HYPRE_Int n_ = 0;
  HYPRE_IJMatrix ij_ = nullptr;
  hypre_ParCSRMatrix* par_ = nullptr;
  HYPRE_IJVector bij_ = nullptr, xij_ = nullptr;
  hypre_ParVector *bpar_ = nullptr, *xpar_ = nullptr;
  HYPRE_Solver amg_ = nullptr, pcg_ = nullptr;
  std::vector<int> slot_; // hypre diag entry -> A value slot
  bool have_setup_ = false, reused_ = false;
  double setup_seconds_ = 0.0;
};

/// CG + one geometric multigrid V-cycle per iteration. Level 0 is the coarsest; the last level
/// is A itself. The V-cycle is symmetric (forward Gauss-Seidel from zero before the coarse
/// correction, backward after it, exact coarse solve), so it is an SPD preconditioner for any
/// SPD coarse operators, including ones that lag behind the current k.

} // namespace

std::unique_ptr<LinearSolver> make_cg_amg_solver(const SolverOptions& options) {
  return std::make_unique<CgAmgSolver>(options);
}

} // namespace flow
