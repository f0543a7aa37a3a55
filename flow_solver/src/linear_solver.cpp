#include "flow/linear_solver.hpp"

#include "smoothed_aggregation.hpp"
#include "solver_kernels.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCholesky>
#include <HYPRE.h>
#include <HYPRE_parcsr_ls.h>
#include <HYPRE_utilities.h>
#include <_hypre_parcsr_mv.h>
#include <mpi.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <dlfcn.h>
#include <functional>
#include <numeric>
#include <sstream>

namespace flow {
namespace {

using namespace kernels;

class DirectSolver final : public LinearSolver {
public:
  explicit DirectSolver(const std::string& factorisation) {
    if (factorisation == "supernodal")
      llt_.setMode(Eigen::CholmodSupernodalLLt);
    else if (factorisation == "simplicial")
      llt_.setMode(Eigen::CholmodSimplicialLLt);
    else
      throw std::invalid_argument("direct: factorisation '" + factorisation +
                                  "' (expected auto, simplicial or supernodal)");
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

class CgJacobiSolver final : public LinearSolver {
public:
  void set_rtol(double rtol) override { options_.rtol = rtol; }
  bool iterative() const override { return true; }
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
        [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
          z = inv_diag_.cwiseProduct(r);
          return r.dot(z);
        },
        s.residual, name(), work_);
    s.solve_seconds = seconds_since(t0);
    return s;
  }

private:
  SolverOptions options_;
  PcgWorkspace work_;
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
class CgGmgSolver final : public LinearSolver {
public:
  void set_rtol(double rtol) override { options_.rtol = rtol; }
  bool iterative() const override { return true; }
  CgGmgSolver(const SolverOptions& o, std::vector<Prolongation> transfers)
      : options_(o), transfers_(std::move(transfers)) {
    // No transfers: a mesh already as small as a coarsest level, solved by its factor.
    width_ = transfers_.empty() ? 2 : transfers_.front().width;
    levels_.resize(transfers_.size() + 1);
    for (std::size_t l = 0; l < transfers_.size(); ++l) {
      const Prolongation& t = transfers_[l];
      // P by rows, for the Galerkin products at setup only.
      const int w = t.width;
      if (w != 2 && w != 3) {
        throw std::invalid_argument("cg_gmg: a prolongation of width " + std::to_string(w));
      }
      if (l > 0 && w != transfers_[0].width) {
        throw std::invalid_argument("cg_gmg: prolongations of different widths");
      }
      Level& fine = levels_[l + 1];
      Csr& p = fine.p;
      p.rows = static_cast<int>(t.n_fine());
      p.cols = static_cast<int>(t.n_coarse);
      p.ptr.assign(t.n_fine() + 1, 0);
      for (std::size_t i = 0; i < t.n_fine(); ++i) {
        // A dof's parents in increasing order (a copy has one; the Galerkin product adds up
        // entries in the order given, so the order is fixed for bitwise repeatability).
        std::array<std::pair<int, double>, 3> e{};
        int m = 0;
        for (int k = 0; k < w; ++k) {
          if (t.from[w * i + k] >= 0) {
            e[m++] = {t.from[w * i + k], t.weight[w * i + k]};
          }
        }
        for (int a = 1; a < m; ++a) { // insertion sort of at most 3
          for (int b = a; b > 0 && e[b].first < e[b - 1].first; --b) {
            std::swap(e[b], e[b - 1]);
          }
        }
        for (int k = 0; k < m; ++k) {
          if (k > 0 && e[k].first == e[k - 1].first) {
            p.val.back() += e[k].second;
            continue;
          }
          p.col.push_back(e[k].first);
          p.val.push_back(e[k].second);
        }
        p.ptr[i + 1] = static_cast<int>(p.col.size());
      }
      // The V-cycle's transfers read the parents directly: 8 bytes per parent instead of two
      // CSR matrices. The weights are exact in single precision (1, 1/2 or 0 for nested
      // levels; coarsened ones are rounded when they are made), so the V-cycle's P is the
      // Galerkin products' P; a missing parent reads dof 0 with weight 0 (no branch).
      fine.parent.resize(t.from.size());
      fine.parent_weight.resize(t.from.size());
      for (std::size_t k = 0; k < t.from.size(); ++k) {
        fine.parent[k] = t.from[k] >= 0 ? t.from[k] : 0;
        fine.parent_weight[k] = t.from[k] >= 0 ? static_cast<float>(t.weight[k]) : 0.0f;
        if (static_cast<double>(fine.parent_weight[k]) != (t.from[k] >= 0 ? t.weight[k] : 0.0)) {
          throw std::invalid_argument("cg_gmg: prolongation weight " + std::to_string(t.weight[k]) +
                                      " is not exact in single precision");
        }
      }
      levels_[l].r.resize(static_cast<Eigen::Index>(t.n_coarse));
      levels_[l].z.resize(static_cast<Eigen::Index>(t.n_coarse));
      fine.res.resize(static_cast<Eigen::Index>(t.n_fine()));
    }
  }
  std::string name() const override { return "cg_gmg"; }

  bool wants_single_copy() const override { return true; }
  void update(const SparseMatrix& a, bool rebuild) override { update(a, rebuild, SingleCopy{}); }
  void update(const SparseMatrix& a, bool rebuild, const SingleCopy& single) override {
    const auto t0 = Clock::now();
    a_ = &a;
    Level& top = levels_.back();
    if (!transfers_.empty() && static_cast<std::size_t>(a.rows()) != transfers_.back().n_fine()) {
      throw SolverError("cg_gmg: A has " + std::to_string(a.rows()) +
                        " rows, the hierarchy's finest level " +
                        std::to_string(transfers_.back().n_fine()));
    }
    top.op = &a;
    if (single.values != nullptr && single.inverse_diagonal != nullptr) {
      if (single.values->size() != static_cast<std::size_t>(a.nonZeros()) ||
          single.inverse_diagonal->size() != a.rows()) {
        throw std::invalid_argument("cg_gmg: the single-precision copy does not match A");
      }
      top.value_of = single.values->data(); // made with A's refresh, no pass of our own
      top.inv_diag_of = single.inverse_diagonal->data();
    } else {
      single_and_inverse_diagonal(a, top.value, top.inv_diag, "cg_gmg");
      top.point_at_own();
    }
    reused_ = have_setup_ && !rebuild;
    if (!reused_) {
      // Galerkin coarse operators, finest to coarsest.
      for (std::size_t l = levels_.size() - 1; l >= 1; --l) {
        Level& fine = levels_[l];
        Level& coarse = levels_[l - 1];
        galerkin(*fine.op, fine.p, galerkin_work_, coarse.a); // exactly symmetric
        coarse.op = &coarse.a;
        single_and_inverse_diagonal(coarse.a, coarse.value, coarse.inv_diag, "cg_gmg");
        coarse.point_at_own();
      }
      Level& bottom = levels_.front();
      coarse_col_ = bottom.a; // symmetric: the column-major copy the factorisation wants
      if (!analysed_) {
        llt_.analyzePattern(coarse_col_);
        analysed_ = true;
      }
      llt_.factorize(coarse_col_);
      if (llt_.info() != Eigen::Success) {
        throw SolverError("cg_gmg: coarsest-level factorisation failed (" +
                          std::to_string(coarse_col_.rows()) + " unknowns)");
      }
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
    s.iterations = pcg(
        *a_, b, x, options_.rtol, options_.max_iterations,
        [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
          return vcycle(levels_.size() - 1, r, z);
        },
        s.residual, name(), work_);
    s.solve_seconds = seconds_since(t0);
    return s;
  }

private:
  struct Level {
    SparseMatrix a;                   // Galerkin operator (coarse levels)
    const SparseMatrix* op = nullptr; // a, or the caller's A on the finest level
    Eigen::VectorXd inv_diag;
    std::vector<float> value; // op's values in single precision, for the smoother and residual
    Csr p; // prolongation from the next coarser level (for the Galerkin products)
    std::vector<std::int32_t> parent; // width per dof: P's columns (the Galerkin products use p)
    std::vector<float> parent_weight; // width per dof: P's values
    Eigen::VectorXd r, z;             // right-hand side and correction (coarse levels)
    Eigen::VectorXd res;              // residual after pre-smoothing
    // What the smoother reads: value / inv_diag, or on the finest level the copy A's refresh
    // made (DarcySystem::keep_single_copy).
    const float* value_of = nullptr;
    const double* inv_diag_of = nullptr;
    void point_at_own() {
      value_of = value.data();
      inv_diag_of = inv_diag.data();
    }
  };

  /// coarse = P^T res (the transpose of add_prolonged, so the V-cycle stays symmetric).
  template <int W> static void restrict_residual(const Level& fine, Eigen::VectorXd& coarse) {
    coarse.setZero();
    const std::int32_t* from = fine.parent.data();
    const float* w = fine.parent_weight.data();
    const double* res = fine.res.data();
    double* c = coarse.data();
    const auto n = static_cast<std::int64_t>(fine.res.size());
    for (std::int64_t i = 0; i < n; ++i) {
      for (int k = 0; k < W; ++k) {
        c[from[W * i + k]] += static_cast<double>(w[W * i + k]) * res[i];
      }
    }
  }

  /// z += P coarse.
  template <int W>
  static void add_prolonged(const Level& fine, const Eigen::VectorXd& coarse, Eigen::VectorXd& z) {
    const std::int32_t* from = fine.parent.data();
    const float* w = fine.parent_weight.data();
    const double* c = coarse.data();
    double* zd = z.data();
    const auto n = static_cast<std::int64_t>(z.size());
    for (std::int64_t i = 0; i < n; ++i) {
      double sum = 0.0;
      for (int k = 0; k < W; ++k) {
        sum += static_cast<double>(w[W * i + k]) * c[from[W * i + k]];
      }
      zd[i] += sum;
    }
  }

  /// One V-cycle z = M^-1 r from level l down; returns r.z.
  double vcycle(std::size_t l, const Eigen::VectorXd& r, Eigen::VectorXd& z) {
    if (l == 0) {
      z = llt_.solve(r);
      return r.dot(z);
    }
    Level& level = levels_[l];
    Level& coarse = levels_[l - 1];
    const SparseMatrix& a = *level.op;
    forward_sweep_with_residual(a, level.value_of, level.inv_diag_of, r, z, level.res);
    const bool three = width_ == 3;
    three ? restrict_residual<3>(level, coarse.r) : restrict_residual<2>(level, coarse.r);
    vcycle(l - 1, coarse.r, coarse.z);
    three ? add_prolonged<3>(level, coarse.z, z) : add_prolonged<2>(level, coarse.z, z);
    return gauss_seidel(a, level.value_of, level.inv_diag_of, r, z, false);
  }

  SolverOptions options_;
  PcgWorkspace work_;
  std::vector<Prolongation> transfers_;
  GalerkinWork galerkin_work_;
  int width_ = 2;
  std::vector<Level> levels_;
  const SparseMatrix* a_ = nullptr;
  Eigen::SparseMatrix<double> coarse_col_;
  // The coarsest level has ~1e3 unknowns: a simplicial factor (Eigen's, AMD ordering) solves
  // it without the BLAS calls and the dense-block set-up a supernodal solve makes per V-cycle.
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt_;
  bool analysed_ = false, have_setup_ = false, reused_ = false;
  double setup_seconds_ = 0.0;
};

} // namespace

std::string resolve_solver_kind(const SolverOptions& o, std::size_t n, bool has_hierarchy) {
  if (o.kind == "auto") {
    // cg_sa rather than cg_amg without levels: 2.5-3x cheaper on a full re-solve and 1.1-1.2x
    // in the warm exchange (bench/flow_vs_fenicsx, graded .msh annuli, 1e4-1e6 unknowns).
    return n < o.auto_threshold ? "direct" : (has_hierarchy ? "cg_gmg" : "cg_sa");
  }
  return o.kind;
}

bool blas_is_optimised() {
  // OpenBLAS, loaded as libblas.so.3 through Debian's alternatives, exports this; the
  // reference BLAS does not.
  return dlsym(RTLD_DEFAULT, "openblas_get_config") != nullptr;
}

std::string resolve_factorisation(const std::string& factorisation, std::size_t n,
                                  bool optimised_blas) {
  if (factorisation != "auto")
    return factorisation;
  // bench/flow/blas.py (2026-12-21, one thread): supernodal + OpenBLAS against simplicial,
  // per refactorisation and solve: 0.46x at 9.6e3 unknowns, 1.4-2.2x at 9.6e4, 2.4x at 4.3e5;
  // supernodal + the reference BLAS: 0.4x, 0.76-0.9x, 1.5x.
  return n >= (optimised_blas ? 50000u : 200000u) ? "supernodal" : "simplicial";
}

std::unique_ptr<LinearSolver> make_linear_solver(const SolverOptions& o, std::size_t n,
                                                 std::vector<Prolongation> transfers) {
  const std::string kind = resolve_solver_kind(o, n, !transfers.empty());
  if (kind == "direct") {
    return std::make_unique<DirectSolver>(
        resolve_factorisation(o.factorisation, n, blas_is_optimised()));
  }
  if (kind == "cg_amg") {
    return std::make_unique<CgAmgSolver>(o);
  }
  if (kind == "cg_gmg") {
    return std::make_unique<CgGmgSolver>(o, std::move(transfers));
  }
  if (kind == "cg_sa") {
    return make_smoothed_aggregation_solver(o);
  }
  if (kind == "cg_jacobi") {
    return std::make_unique<CgJacobiSolver>(o);
  }
  throw std::invalid_argument("unknown solver '" + o.kind +
                              "' (expected auto, direct, cg_amg, cg_gmg, cg_sa or cg_jacobi)");
}

} // namespace flow
