#include "solvers.hpp"

#include "solver_kernels.hpp"

#include <Eigen/SparseCholesky>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <utility>

namespace flow {
namespace {

using namespace kernels;

struct SpectralWork {
  std::vector<double> q, q_prev, u, inv_sqrt_d;
};

struct SetupWork {
  SpectralWork spectral;
  std::vector<char> strong;
  std::vector<int> agg, first;
  std::vector<double> filtered, diag, x;
  std::vector<std::pair<int, double>> row;
  GalerkinWork galerkin;
};

/// The multigrid hierarchy of one A, finest first. Level l holds its operator (the caller's A
/// on level 0, P^T A P below) and the prolongation P from level l+1 to level l.
struct Level {
  SparseMatrix a;                   // Galerkin operator (coarse levels)
  const SparseMatrix* op = nullptr; // a, or the caller's A on the finest level
  std::vector<float> value;         // op's values in single precision, for the smoother
  Eigen::VectorXd inv_diag;
  const float* value_of = nullptr; // value, or the copy A's refresh made (finest level)
  const double* inv_diag_of = nullptr;
  Csr p;                       // prolongation from the next coarser level (not on the coarsest)
  Csr pt;                      // P^T, for the restriction as a gather (a scatter into the
  std::vector<float> pt_value; // few coarse entries of neighbouring rows chains stores)
  Eigen::VectorXd r, z, res;   // right-hand side, correction, residual after pre-smoothing
  void point_at_own() {
    value_of = value.data();
    inv_diag_of = inv_diag.data();
  }
};

/// Strength of connection (Vanek, Mandel & Brezina 1996): j is strongly coupled to i when
/// a_ij^2 >= theta^2 a_ii a_jj. 0.08 is their value for 2-D problems; it keeps the weak links a
/// graded or stretched triangle makes out of the aggregates.
constexpr double kStrength = 0.08;
/// Coarsening stops at this many unknowns (the coarsest level is factorised) or when a level
/// shrinks by less than kMinCoarsening (aggregation has stalled: a factor is cheaper).
constexpr int kMaxCoarse = 600;
constexpr double kMinCoarsening = 0.8;
/// Lanczos steps for the spectral radius of D^-1 A in the prolongation smoother. The estimate is
/// a lower bound (1.66 after 10 steps, 1.74 after 20 on a graded annulus); the iteration counts
/// did not change between 6 and 30 steps, so the damping 4/(3 rho) tolerates the gap.
constexpr int kLanczosSteps = 10;

/// Aggregates of strongly coupled dofs (the three passes of Vanek et al.): first every dof whose
/// strong neighbours are all free starts an aggregate with them; then each dof left joins the
/// first-pass aggregate it is most strongly coupled to; what is still left forms aggregates
/// with its free strong neighbours. Deterministic: dofs are visited in order (their Morton
/// order gives compact aggregates). Returns the number of aggregates.
int aggregate(const SparseMatrix& a, SetupWork& w) {
  const std::vector<char>& strong = w.strong;
  std::vector<int>& agg = w.agg;
  const int n = static_cast<int>(a.rows());
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* v = a.valuePtr();
  agg.assign(static_cast<std::size_t>(n), -1);
  int n_agg = 0;
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) {
      continue;
    }
    bool free = true, any = false;
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      if (strong[k]) {
        any = true;
        free = free && agg[inner[k]] < 0;
      }
    }
    if (!free || !any) {
      continue;
    }
    agg[i] = n_agg;
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      if (strong[k]) {
        agg[inner[k]] = n_agg;
      }
    }
    ++n_agg;
  }
  std::vector<int>& first = w.first;
  first = agg;
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) {
      continue;
    }
    double best = 0.0;
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      if (strong[k] && first[inner[k]] >= 0 && std::abs(v[k]) > best) {
        best = std::abs(v[k]);
        agg[i] = first[inner[k]];
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) {
      continue;
    }
    agg[i] = n_agg;
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      if (strong[k] && agg[inner[k]] < 0) {
        agg[inner[k]] = n_agg;
      }
    }
    ++n_agg;
  }
  return n_agg;
}

/// The largest eigenvalue of the symmetric tridiagonal matrix (diagonal a, off-diagonal b, n
/// rows) by bisection on Sturm sequences inside its Gershgorin interval: exact to round-off,
/// no dense eigen-solver for a 10 x 10 matrix.
double largest_tridiagonal_eigenvalue(const double* a, const double* b, int n) {
  double lo = a[0], hi = a[0];
  for (int i = 0; i < n; ++i) {
    const double r = (i > 0 ? std::abs(b[i - 1]) : 0.0) + (i + 1 < n ? std::abs(b[i]) : 0.0);
    lo = std::min(lo, a[i] - r);
    hi = std::max(hi, a[i] + r);
  }
  // count(x): eigenvalues below x (the negative pivots of T - x I).
  auto count = [&](double x) {
    int below = 0;
    double d = 1.0;
    for (int i = 0; i < n; ++i) {
      d = a[i] - x - (i > 0 ? b[i - 1] * b[i - 1] / d : 0.0);
      if (d == 0.0) {
        d = -1e-300;
      }
      below += d < 0.0 ? 1 : 0;
    }
    return below;
  };
  for (int it = 0; it < 100 && hi - lo > 1e-14 * std::max(std::abs(lo), std::abs(hi)); ++it) {
    const double mid = 0.5 * (lo + hi);
    (count(mid) < n ? lo : hi) = mid; // fewer than n below mid: the largest is above it
  }
  return hi;
}

/// Largest eigenvalue of D^-1 A for A's pattern with values `v`: kLanczosSteps of Lanczos on
/// the symmetric form M = D^-1/2 A D^-1/2, from a fixed pseudo-random start (the hierarchy is
/// the same in every run); the largest Ritz value is a lower bound that converges far faster
/// than power iteration (40 power steps still sat 10 % low on a graded annulus). `w`: work.
double spectral_radius(const SparseMatrix& a, const double* v, const std::vector<double>& diag,
                       SpectralWork& w) {
  const int n = static_cast<int>(a.rows());
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  w.q.resize(static_cast<std::size_t>(n));
  w.q_prev.assign(static_cast<std::size_t>(n), 0.0);
  w.inv_sqrt_d.resize(static_cast<std::size_t>(n));
  w.u.resize(static_cast<std::size_t>(n));
  double qq = 0.0;
  for (int i = 0; i < n; ++i) {
    w.inv_sqrt_d[i] = 1.0 / std::sqrt(diag[i]);
    const std::uint32_t h = static_cast<std::uint32_t>(i) * 2654435761u; // Knuth's hash
    w.q[i] = 0.5 + static_cast<double>(h >> 8) / 16777216.0;             // in [0.5, 1.5)
    qq += w.q[i] * w.q[i];
  }
  for (double& x : w.q) {
    x /= std::sqrt(qq);
  }
  std::array<double, kLanczosSteps> alpha{}, beta{};
  int steps = 0;
  double b_prev = 0.0;
  for (int j = 0; j < kLanczosSteps; ++j) {
    for (int i = 0; i < n; ++i) {
      w.u[i] = w.q[i] * w.inv_sqrt_d[i];
    }
    // r = M q - b_prev q_prev, alpha = q.r, r -= alpha q (stored in q_prev), in two passes.
    double aj = 0.0;
    for (int i = 0; i < n; ++i) {
      double sum = 0.0;
      for (int k = outer[i]; k < outer[i + 1]; ++k) {
        sum += v[k] * w.u[inner[k]];
      }
      const double mq = sum * w.inv_sqrt_d[i];
      w.q_prev[i] = mq - b_prev * w.q_prev[i];
      aj += w.q[i] * w.q_prev[i];
    }
    double bj2 = 0.0;
    for (int i = 0; i < n; ++i) {
      w.q_prev[i] -= aj * w.q[i];
      bj2 += w.q_prev[i] * w.q_prev[i];
    }
    alpha[j] = aj;
    steps = j + 1;
    const double bj = std::sqrt(bj2);
    if (!(bj > 1e-12 * std::abs(aj))) {
      break; // an invariant subspace: the Ritz values are exact
    }
    beta[j] = bj;
    for (int i = 0; i < n; ++i) { // (q, q_prev) <- (r / b_j, q)
      const double r = w.q_prev[i] / bj;
      w.q_prev[i] = w.q[i];
      w.q[i] = r;
    }
    b_prev = bj;
  }
  return largest_tridiagonal_eigenvalue(alpha.data(), beta.data(), steps);
}

/// P = (I - omega D_F^-1 A_F) P_tent, where P_tent(i, agg[i]) = 1 carries the constants and
/// A_F is A with its weak links added to the diagonal (so A_F 1 = A 1 and P stays as sparse as
/// the aggregates' neighbourhoods). Written into `p`.
void smoothed_prolongation(const SparseMatrix& a, int n_agg, SetupWork& w, Csr& p) {
  const int n = static_cast<int>(a.rows());
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* v = a.valuePtr();
  const std::vector<char>& strong = w.strong;
  w.filtered.resize(static_cast<std::size_t>(a.nonZeros()));
  w.diag.resize(static_cast<std::size_t>(n));
  double* vf = w.filtered.data();
  for (int i = 0; i < n; ++i) {
    double d = 0.0, weak = 0.0;
    int k_diag = -1;
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      if (inner[k] == i) {
        d = v[k];
        k_diag = k;
        vf[k] = 0.0;
      } else if (strong[k]) {
        vf[k] = v[k];
      } else {
        weak += v[k];
        vf[k] = 0.0; // a zero adds nothing to the products below
      }
    }
    double df = d + weak;
    // A row whose links are all weak (or lumped to nothing) is not smoothed: tentative P.
    if (!(df > 1e-12 * d)) {
      df = d;
    }
    w.diag[i] = df;
    if (k_diag >= 0) {
      vf[k_diag] = df;
    }
  }
  const double omega = 4.0 / (3.0 * spectral_radius(a, vf, w.diag, w.spectral));
  p.rows = n;
  p.cols = n_agg;
  p.ptr.resize(static_cast<std::size_t>(n) + 1);
  p.ptr[0] = 0;
  p.col.clear();
  p.val.clear();
  auto& row = w.row;
  for (int i = 0; i < n; ++i) {
    row.clear();
    row.emplace_back(w.agg[i], 1.0);
    const double scale = -omega / w.diag[i];
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      if (vf[k] == 0.0) {
        continue;
      }
      const int c = w.agg[inner[k]];
      const double wk = scale * vf[k];
      auto it = row.begin();
      while (it != row.end() && it->first != c) {
        ++it;
      }
      if (it == row.end()) {
        row.emplace_back(c, wk);
      } else {
        it->second += wk;
      }
    }
    std::sort(row.begin(), row.end());
    for (const auto& [c, wk] : row) {
      if (wk != 0.0) {
        p.col.push_back(c);
        p.val.push_back(wk);
      }
    }
    p.ptr[i + 1] = static_cast<int>(p.col.size());
  }
}

class CgSaSolver final : public LinearSolver {
public:
  explicit CgSaSolver(const SolverOptions& o) : options_(o) {}
  std::string name() const override { return "cg_sa"; }
  void set_rtol(double rtol) override { options_.rtol = rtol; }
  bool iterative() const override { return true; }
  bool wants_single_copy() const override { return true; }
  void update(const SparseMatrix& a, bool rebuild) override { update(a, rebuild, SingleCopy{}); }

  void update(const SparseMatrix& a, bool rebuild, const SingleCopy& single) override {
    const auto t0 = Clock::now();
    if (have_setup_ && a.rows() != levels_.front().op->rows()) {
      throw SolverError("cg_sa: A has " + std::to_string(a.rows()) + " rows, the hierarchy " +
                        std::to_string(levels_.front().op->rows()));
    }
    a_ = &a;
    reused_ = have_setup_ && !rebuild;
    if (!reused_) {
      build(a);
    }
    Level& top = levels_.front();
    top.op = &a;
    if (single.values != nullptr && single.inverse_diagonal != nullptr) {
      if (single.values->size() != static_cast<std::size_t>(a.nonZeros()) ||
          single.inverse_diagonal->size() != a.rows()) {
        throw std::invalid_argument("cg_sa: the single-precision copy does not match A");
      }
      top.value_of = single.values->data();
      top.inv_diag_of = single.inverse_diagonal->data();
    } else {
      single_and_inverse_diagonal(a, top.value, top.inv_diag, name());
      top.point_at_own();
    }
    setup_seconds_ = seconds_since(t0);
  }

  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    s.method = name();
    s.setup_seconds = setup_seconds_;
    s.setup_reused = reused_;
    const auto t0 = Clock::now();
    if (levels_.size() == 1) { // small enough to factorise outright
      x = llt_.solve(b);
      s.residual = relative_residual(*a_, b, x);
    } else {
      s.iterations = pcg(
          *a_, b, x, options_.rtol, options_.max_iterations,
          [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) { return vcycle(0, r, z); }, s.residual,
          name(), pcg_work_);
    }
    s.solve_seconds = seconds_since(t0);
    return s;
  }

private:
  /// Aggregates, smoothed prolongations and Galerkin operators from A down to kMaxCoarse
  /// unknowns, then the coarsest level's Cholesky factor. The levels of the last build are
  /// reused (their arrays keep their capacity).
  void build(const SparseMatrix& a) {
    std::size_t n_levels = 1;
    if (levels_.empty()) {
      levels_.emplace_back();
    }
    levels_.front().op = &a;
    while (true) {
      Level& fine = levels_[n_levels - 1];
      const SparseMatrix& af = *fine.op;
      const int n = static_cast<int>(af.rows());
      if (n <= kMaxCoarse) {
        break;
      }
      mark_strong(af, work_.strong, work_.x);
      const int n_agg = aggregate(af, work_);
      if (n_agg > kMinCoarsening * n || n_agg == 0) {
        break;
      }
      smoothed_prolongation(af, n_agg, work_, fine.p);
      transpose(fine.p, fine.pt);
      fine.pt_value.assign(fine.pt.val.begin(), fine.pt.val.end());
      fine.res.resize(n);
      if (levels_.size() == n_levels) {
        levels_.emplace_back(); // may move the levels: coarse ones point at themselves again
        for (std::size_t l = 1; l < levels_.size(); ++l) {
          levels_[l].op = &levels_[l].a;
        }
      }
      Level& coarse = levels_[n_levels];
      galerkin(*levels_[n_levels - 1].op, levels_[n_levels - 1].p, work_.galerkin, coarse.a);
      coarse.op = &coarse.a;
      coarse.r.resize(n_agg);
      coarse.z.resize(n_agg);
      ++n_levels;
    }
    levels_.resize(n_levels);
    for (std::size_t l = 1; l < levels_.size(); ++l) {
      Level& level = levels_[l];
      level.op = &level.a;
      single_and_inverse_diagonal(level.a, level.value, level.inv_diag, name());
      level.point_at_own();
    }
    const SparseMatrix& bottom = *levels_.back().op;
    coarse_col_ = bottom; // symmetric: the column-major copy the factorisation wants
    llt_.compute(coarse_col_);
    if (llt_.info() != Eigen::Success) {
      throw SolverError("cg_sa: coarsest-level factorisation failed (" +
                        std::to_string(coarse_col_.rows()) + " unknowns, not positive definite)");
    }
    have_setup_ = true;
  }

  static void mark_strong(const SparseMatrix& a, std::vector<char>& strong,
                          std::vector<double>& diag_) {
    const int n = static_cast<int>(a.rows());
    const int* outer = a.outerIndexPtr();
    const int* inner = a.innerIndexPtr();
    const double* v = a.valuePtr();
    strong.resize(static_cast<std::size_t>(a.nonZeros()));
    const double t2 = kStrength * kStrength;
    // Diagonals first (rows are sorted, but a row without its diagonal would be a bug upstream).
    diag_.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      diag_[i] = 0.0;
      for (int k = outer[i]; k < outer[i + 1]; ++k) {
        if (inner[k] == i) {
          diag_[i] = v[k];
        }
      }
    }
    for (int i = 0; i < n; ++i) {
      for (int k = outer[i]; k < outer[i + 1]; ++k) {
        const int j = inner[k];
        strong[k] = j != i && v[k] * v[k] >= t2 * diag_[i] * diag_[j];
      }
    }
  }

  /// coarse = P^T res.
  static void restrict_residual(const Level& fine, Eigen::VectorXd& coarse) {
    const int* ptr = fine.pt.ptr.data();
    const int* col = fine.pt.col.data();
    const float* w = fine.pt_value.data();
    const double* res = fine.res.data();
    double* c = coarse.data();
    for (int ci = 0; ci < fine.pt.rows; ++ci) {
      double sum = 0.0;
      for (int k = ptr[ci]; k < ptr[ci + 1]; ++k) {
        sum += static_cast<double>(w[k]) * res[col[k]];
      }
      c[ci] = sum;
    }
  }

  /// z += P coarse, column by column of P (P^T's rows): long inner loops, where P's own rows
  /// (a few entries each) cost a branch miss per row.
  static void add_prolonged(const Level& fine, const Eigen::VectorXd& coarse, Eigen::VectorXd& z) {
    const int* ptr = fine.pt.ptr.data();
    const int* col = fine.pt.col.data();
    const float* w = fine.pt_value.data();
    const double* c = coarse.data();
    double* zd = z.data();
    for (int ci = 0; ci < fine.pt.rows; ++ci) {
      const double cc = c[ci];
      for (int k = ptr[ci]; k < ptr[ci + 1]; ++k) {
        zd[col[k]] += static_cast<double>(w[k]) * cc;
      }
    }
  }

  /// One V-cycle z = M^-1 r from level l down (symmetric Gauss-Seidel around the coarse
  /// correction, so CG may use it); returns r.z.
  double vcycle(std::size_t l, const Eigen::VectorXd& r, Eigen::VectorXd& z) {
    if (l + 1 == levels_.size()) {
      z = llt_.solve(r);
      return r.dot(z);
    }
    Level& level = levels_[l];
    Level& coarse = levels_[l + 1];
    const SparseMatrix& a = *level.op;
    if (z.size() != r.size()) {
      z.resize(r.size());
    }
    forward_sweep_with_residual(a, level.value_of, level.inv_diag_of, r, z, level.res);
    restrict_residual(level, coarse.r);
    vcycle(l + 1, coarse.r, coarse.z);
    add_prolonged(level, coarse.z, z);
    return gauss_seidel(a, level.value_of, level.inv_diag_of, r, z, false);
  }

  SolverOptions options_;
  PcgWorkspace pcg_work_;
  SetupWork work_;
  std::vector<Level> levels_;
  const SparseMatrix* a_ = nullptr;
  Eigen::SparseMatrix<double> coarse_col_;
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt_;
  bool have_setup_ = false, reused_ = false;
  double setup_seconds_ = 0.0;
};

} // namespace

std::unique_ptr<LinearSolver> make_smoothed_aggregation_solver(const SolverOptions& options) {
  return std::make_unique<CgSaSolver>(options);
}

} // namespace flow
