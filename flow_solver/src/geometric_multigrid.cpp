#include "solvers.hpp"

#include "solver_kernels.hpp"

#include <Eigen/SparseCholesky>

#include <algorithm>
#include <array>
#include <cstdint>
#include <utility>

namespace flow {
namespace {

using namespace kernels;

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

std::unique_ptr<LinearSolver> make_cg_gmg_solver(const SolverOptions& options,
                                                 std::vector<Prolongation> transfers) {
  return std::make_unique<CgGmgSolver>(options, std::move(transfers));
}

} // namespace flow
