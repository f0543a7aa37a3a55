#include "solvers.hpp"

#include "multigrid.hpp"
#include "solver_kernels.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <utility>

namespace flow {
namespace {

using namespace kernels;

/// The transfers of nested or coarsened meshes: each dof of level l reads `width` parents on
/// level l + 1 (8 bytes per parent instead of two CSR matrices). The weights are exact in single
/// precision (1, 1/2 or 0 for nested levels; coarsened ones are rounded when they are made), so
/// the V-cycle's P is the Galerkin products' P; a missing parent reads dof 0 with weight 0 (no
/// branch).
struct ParentTransfers {
  int width = 2;
  std::vector<std::vector<std::int32_t>> parent; // [l]: width per dof of level l
  std::vector<std::vector<float>> weight;        // [l]: width per dof of level l

  /// coarse = P^T res (the transpose of add_prolonged, so the V-cycle stays symmetric).
  void restrict_residual(std::size_t l, const Eigen::VectorXd& res, Eigen::VectorXd& coarse) const {
    width == 3 ? restrict_w<3>(l, res, coarse) : restrict_w<2>(l, res, coarse);
  }
  /// z += P coarse.
  void add_prolonged(std::size_t l, const Eigen::VectorXd& coarse, Eigen::VectorXd& z) const {
    width == 3 ? prolong_w<3>(l, coarse, z) : prolong_w<2>(l, coarse, z);
  }

private:
  template <int W>
  void restrict_w(std::size_t l, const Eigen::VectorXd& res, Eigen::VectorXd& coarse) const {
    coarse.setZero();
    const std::int32_t* from = parent[l].data();
    const float* w = weight[l].data();
    const double* r = res.data();
    double* c = coarse.data();
    const auto n = static_cast<std::int64_t>(res.size());
    for (std::int64_t i = 0; i < n; ++i) {
      for (int k = 0; k < W; ++k) {
        c[from[W * i + k]] += static_cast<double>(w[W * i + k]) * r[i];
      }
    }
  }
  template <int W>
  void prolong_w(std::size_t l, const Eigen::VectorXd& coarse, Eigen::VectorXd& z) const {
    const std::int32_t* from = parent[l].data();
    const float* w = weight[l].data();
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
};

class CgGmgSolver final : public LinearSolver {
public:
  void set_rtol(double rtol) override { options_.rtol = rtol; }
  void set_balanced(bool balanced) override { options_.balanced = balanced; }
  bool iterative() const override { return true; }
  /// `transfers` coarsest first (transfers.back() prolongs to the finest level); none: a mesh
  /// already as small as a coarsest level, solved by its factor.
  CgGmgSolver(const SolverOptions& o, std::vector<Prolongation> transfers)
      : options_(o), n_fine_(transfers.empty() ? 0 : transfers.back().n_fine()) {
    const std::size_t n_levels = transfers.size() + 1;
    mg_.levels.resize(n_levels);
    p_.resize(n_levels - 1);
    t_.width = transfers.empty() ? 2 : transfers.front().width;
    t_.parent.resize(n_levels - 1);
    t_.weight.resize(n_levels - 1);
    for (std::size_t l = 0; l + 1 < n_levels; ++l) { // level l reads its parents on l + 1
      const Prolongation& t = transfers[n_levels - 2 - l];
      const int w = t.width;
      if (w != 2 && w != 3) {
        throw std::invalid_argument("cg_gmg: a prolongation of width " + std::to_string(w));
      }
      if (w != t_.width) {
        throw std::invalid_argument("cg_gmg: prolongations of different widths");
      }
      // P by rows, for the Galerkin products at setup only.
      Csr& p = p_[l];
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
      std::vector<std::int32_t>& parent = t_.parent[l];
      std::vector<float>& weight = t_.weight[l];
      parent.resize(t.from.size());
      weight.resize(t.from.size());
      for (std::size_t k = 0; k < t.from.size(); ++k) {
        parent[k] = t.from[k] >= 0 ? t.from[k] : 0;
        weight[k] = t.from[k] >= 0 ? static_cast<float>(t.weight[k]) : 0.0f;
        if (static_cast<double>(weight[k]) != (t.from[k] >= 0 ? t.weight[k] : 0.0)) {
          throw std::invalid_argument("cg_gmg: prolongation weight " + std::to_string(t.weight[k]) +
                                      " is not exact in single precision");
        }
      }
      mg_.levels[l + 1].r.resize(static_cast<Eigen::Index>(t.n_coarse));
      mg_.levels[l + 1].z.resize(static_cast<Eigen::Index>(t.n_coarse));
      mg_.levels[l].res.resize(static_cast<Eigen::Index>(t.n_fine()));
    }
  }
  std::string name() const override { return "cg_gmg"; }

  bool wants_single_copy() const override { return true; }
  void update(const SparseMatrix& a, bool rebuild) override { update(a, rebuild, SingleCopy{}); }
  void update(const SparseMatrix& a, bool rebuild, const SingleCopy& single) override {
    const auto t0 = Clock::now();
    if (n_fine_ != 0 && static_cast<std::size_t>(a.rows()) != n_fine_) {
      throw SolverError("cg_gmg: A has " + std::to_string(a.rows()) +
                        " rows, the hierarchy's finest level " + std::to_string(n_fine_));
    }
    mg_.set_finest(a, single, name());
    reused_ = have_setup_ && !rebuild;
    if (!reused_) {
      // Galerkin coarse operators, finest to coarsest (exactly symmetric).
      for (std::size_t l = 0; l + 1 < mg_.levels.size(); ++l) {
        galerkin(*mg_.levels[l].op, p_[l], galerkin_work_, mg_.levels[l + 1].a);
        mg_.make_single(l + 1, name());
      }
      mg_.factor_coarsest(true, name()); // nested levels: the pattern never changes
      have_setup_ = true;
    }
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
  SolverOptions options_;
  std::size_t n_fine_ = 0; // rows of the finest level (0: one level, any size)
  Multigrid mg_;
  std::vector<Csr> p_; // [l]: P from level l + 1 to level l by rows (the Galerkin products)
  ParentTransfers t_;
  GalerkinWork galerkin_work_;
  bool have_setup_ = false, reused_ = false;
  double setup_seconds_ = 0.0;
};

} // namespace

std::unique_ptr<LinearSolver> make_cg_gmg_solver(const SolverOptions& options,
                                                 std::vector<Prolongation> transfers) {
  return std::make_unique<CgGmgSolver>(options, std::move(transfers));
}

} // namespace flow
