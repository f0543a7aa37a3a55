#include "flow/linear_solver.hpp"

#include "solver_kernels.hpp"
#include "solvers.hpp"

#include <dlfcn.h>

namespace flow {
namespace {

using namespace kernels;

class CgJacobiSolver final : public LinearSolver {
public:
  void set_rtol(double rtol) override { options_.rtol = rtol; }
  void set_balanced(bool balanced) override { options_.balanced = balanced; }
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
        *a_, b, x, options_.rtol, options_.balanced, options_.max_iterations,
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
  if (factorisation != "auto") {
    return factorisation;
  }
  // bench/flow/blas.py (2026-12-21, one thread): supernodal + OpenBLAS against simplicial,
  // per refactorisation and solve: 0.46x at 9.6e3 unknowns, 1.4-2.2x at 9.6e4, 2.4x at 4.3e5;
  // supernodal + the reference BLAS: 0.4x, 0.76-0.9x, 1.5x.
  return n >= (optimised_blas ? 50000u : 200000u) ? "supernodal" : "simplicial";
}

std::unique_ptr<LinearSolver> make_linear_solver(const SolverOptions& o, std::size_t n,
                                                 std::vector<Prolongation> transfers) {
  const std::string kind = resolve_solver_kind(o, n, !transfers.empty());
  if (kind == "direct") {
    return make_direct_solver(resolve_factorisation(o.factorisation, n, blas_is_optimised()));
  }
  if (kind == "cg_amg") {
    return make_cg_amg_solver(o);
  }
  if (kind == "cg_gmg") {
    return make_cg_gmg_solver(o, std::move(transfers));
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
