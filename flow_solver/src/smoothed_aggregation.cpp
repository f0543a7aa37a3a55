#include "solvers.hpp"

#include "multigrid.hpp"
#include "solver_kernels.hpp"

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

/// The transfers of one hierarchy, per level l but the coarsest: P from level l + 1 to level l
/// by rows (for the Galerkin product) and P^T, for the restriction as a gather (a scatter into
/// the few coarse entries of neighbouring rows chains stores) and the prolongation.
struct AggregateTransfers {
  std::vector<Csr> p, pt;
  std::vector<std::vector<float>> pt_value; // P^T's values in single precision

  /// coarse = P^T res.
  void restrict_residual(std::size_t l, const Eigen::VectorXd& res, Eigen::VectorXd& coarse) const {
    const Csr& t = pt[l];
    const int* ptr = t.ptr.data();
    const int* col = t.col.data();
    const float* w = pt_value[l].data();
    const double* r = res.data();
    double* c = coarse.data();
    for (int ci = 0; ci < t.rows; ++ci) {
      double sum = 0.0;
      for (int k = ptr[ci]; k < ptr[ci + 1]; ++k) {
        sum += static_cast<double>(w[k]) * r[col[k]];
      }
      c[ci] = sum;
    }
  }

  /// z += P coarse, column by column of P (P^T's rows): long inner loops, where P's own rows
  /// (a few entries each) cost a branch miss per row.
  void add_prolonged(std::size_t l, const Eigen::VectorXd& coarse, Eigen::VectorXd& z) const {
    const Csr& t = pt[l];
    const int* ptr = t.ptr.data();
    const int* col = t.col.data();
    const float* w = pt_value[l].data();
    const double* c = coarse.data();
    double* zd = z.data();
    for (int ci = 0; ci < t.rows; ++ci) {
      const double cc = c[ci];
      for (int k = ptr[ci]; k < ptr[ci + 1]; ++k) {
        zd[col[k]] += static_cast<double>(w[k]) * cc;
      }
    }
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
  void set_balanced(bool balanced) override { options_.balanced = balanced; }
  bool iterative() const override { return true; }
  bool wants_single_copy() const override { return true; }
  void update(const SparseMatrix& a, bool rebuild) override { update(a, rebuild, SingleCopy{}); }

  void update(const SparseMatrix& a, bool rebuild, const SingleCopy& single) override {
    const auto t0 = Clock::now();
    if (have_setup_ && a.rows() != mg_.levels.front().op->rows()) {
      throw SolverError("cg_sa: A has " + std::to_string(a.rows()) + " rows, the hierarchy " +
                        std::to_string(mg_.levels.front().op->rows()));
    }
    reused_ = have_setup_ && !rebuild;
    if (!reused_) {
      build(a);
    }
    mg_.set_finest(a, single, name());
    setup_seconds_ = seconds_since(t0);
  }

  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    const auto t0 = Clock::now();
    SolveStats s = mg_.solve(t_, options_, name(), b, x);
    s.setup_seconds = setup_seconds_;
    s.setup_reused = reused_;
    s.solve_seconds = seconds_since(t0);
    return s;
  }

private:
  /// Aggregates, smoothed prolongations and Galerkin operators from A down to kMaxCoarse
  /// unknowns, then the coarsest level's Cholesky factor. The levels of the last build are
  /// reused (their arrays keep their capacity).
  void build(const SparseMatrix& a) {
    std::vector<MultigridLevel>& levels = mg_.levels;
    std::size_t n_levels = 1;
    if (levels.empty()) {
      levels.emplace_back();
    }
    levels.front().op = &a;
    while (true) {
      const SparseMatrix& af = *levels[n_levels - 1].op;
      const int n = static_cast<int>(af.rows());
      if (n <= kMaxCoarse) {
        break;
      }
      mark_strong(af, work_.strong, work_.x);
      const int n_agg = aggregate(af, work_);
      if (n_agg > kMinCoarsening * n || n_agg == 0) {
        break;
      }
      if (t_.p.size() < n_levels) {
        t_.p.resize(n_levels);
        t_.pt.resize(n_levels);
        t_.pt_value.resize(n_levels);
      }
      Csr& p = t_.p[n_levels - 1];
      smoothed_prolongation(af, n_agg, work_, p);
      transpose(p, t_.pt[n_levels - 1]);
      t_.pt_value[n_levels - 1].assign(t_.pt[n_levels - 1].val.begin(),
                                       t_.pt[n_levels - 1].val.end());
      levels[n_levels - 1].res.resize(n);
      if (levels.size() == n_levels) {
        levels.emplace_back(); // may move the levels: coarse ones point at themselves again
        for (std::size_t l = 1; l < levels.size(); ++l) {
          levels[l].op = &levels[l].a;
        }
      }
      MultigridLevel& coarse = levels[n_levels];
      galerkin(*levels[n_levels - 1].op, p, work_.galerkin, coarse.a);
      coarse.op = &coarse.a;
      coarse.r.resize(n_agg);
      coarse.z.resize(n_agg);
      ++n_levels;
    }
    levels.resize(n_levels);
    for (std::size_t l = 1; l < levels.size(); ++l) {
      mg_.make_single(l, name());
    }
    mg_.factor_coarsest(false, name()); // the aggregates, and so the pattern, are new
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

  SolverOptions options_;
  SetupWork work_;
  Multigrid mg_;
  AggregateTransfers t_;
  bool have_setup_ = false, reused_ = false;
  double setup_seconds_ = 0.0;
};

} // namespace

std::unique_ptr<LinearSolver> make_smoothed_aggregation_solver(const SolverOptions& options) {
  return std::make_unique<CgSaSolver>(options);
}

} // namespace flow
