#include "solver_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>

namespace flow::kernels {

/// r = b - A x (r may be null: the norm only) and returns ||r||^2, in one pass with no
/// temporary vector.
double residual_norm2(const SparseMatrix& a, const Eigen::VectorXd& b, const Eigen::VectorXd& x,
                      Eigen::VectorXd* r, double* sum_out, Ones* ones) {
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* v = a.valuePtr();
  const double* xd = x.data();
  const double* bd = b.data();
  double* rd = r != nullptr ? r->data() : nullptr;
  double rr = 0.0, total = 0.0;
  const auto n = static_cast<int>(a.rows());
  if (ones != nullptr) {
    ones->rows.clear();
    ones->value.clear();
    ones->total = ones->norm2 = 0.0;
  }
  for (int i = 0; i < n; ++i) {
    double sum = bd[i];
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      sum -= v[k] * xd[inner[k]];
    }
    if (rd != nullptr) {
      rd[i] = sum;
    }
    rr += sum * sum;
    total += sum;
    if (ones != nullptr) {
      // Row i of A 1. A stiffness row away from held values sums to zero; its round-off
      // (~1e-16 of the diagonal) is dropped, so A 1 is exact and stored for those rows only.
      double row = 0.0, diag = 0.0;
      for (int k = outer[i]; k < outer[i + 1]; ++k) {
        row += v[k];
        diag = inner[k] == i ? v[k] : diag;
      }
      if (std::abs(row) > 1e-10 * std::abs(diag)) {
        ones->rows.push_back(i);
        ones->value.push_back(row);
        ones->total += row;
        ones->norm2 += row * row;
      }
    }
  }
  if (sum_out != nullptr) {
    *sum_out = total;
  }
  return rr;
}

// Kept as an Eigen expression: with residual_norm2 here instead, hypre's PCG (cg_amg) that
// follows ran 2x slower at 1e4 unknowns, reproducibly (0.0070 vs 0.0035 s per exchange), for
// a reason not found (same hierarchy, iterations and residuals; not denormals, not malloc
// tunables).
double relative_residual(const SparseMatrix& a, const Eigen::VectorXd& b,
                         const Eigen::VectorXd& x) {
  const double nb = b.norm();
  const double nr = (b - a * x).norm();
  return nb > 0.0 ? nr / nb : nr;
}

/// q = A p and returns p.q: one pass over p and q instead of two (CG's vector work is
/// bandwidth bound).
double multiply_and_dot(const SparseMatrix& a, const Eigen::VectorXd& p, Eigen::VectorXd& q) {
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* v = a.valuePtr();
  const double* pd = p.data();
  double* qd = q.data();
  double pq = 0.0;
  const auto n = static_cast<int>(a.rows());
  for (int i = 0; i < n; ++i) {
    double sum = 0.0;
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      sum += v[k] * pd[inner[k]];
    }
    qd[i] = sum;
    pq += pd[i] * sum;
  }
  return pq;
}

/// x += alpha p, r -= alpha q, and returns r.r, in one pass.
double update_and_norm2(double alpha, const Eigen::VectorXd& p, const Eigen::VectorXd& q,
                        Eigen::VectorXd& x, Eigen::VectorXd& r) {
  const double* pd = p.data();
  const double* qd = q.data();
  double* xd = x.data();
  double* rd = r.data();
  double rr = 0.0;
  const Eigen::Index n = r.size();
  for (Eigen::Index i = 0; i < n; ++i) {
    xd[i] += alpha * pd[i];
    rd[i] -= alpha * qd[i];
    rr += rd[i] * rd[i];
  }
  return rr;
}

/// (A 1) . v over the rows where A 1 is not zero.
double ones_dot(const Ones& ones, const Eigen::VectorXd& v) {
  double d = 0.0;
  for (std::size_t k = 0; k < ones.rows.size(); ++k) {
    d += ones.value[k] * v[ones.rows[k]];
  }
  return d;
}

/// Preconditioned CG on the true residual. `precond(r, z)` applies M^-1 and returns r.z (a
/// preconditioner can form it while it writes z, saving a pass). The recursive residual
/// drifts from the true one at tight tolerances, so after it converges the true residual is
/// recomputed and CG restarted from there if it is still above the target.
int pcg(const SparseMatrix& a, const Eigen::VectorXd& b, Eigen::VectorXd& x, double rtol,
        bool balanced, int max_iterations,
        const std::function<double(const Eigen::VectorXd&, Eigen::VectorXd&)>& precond,
        double& residual, const std::string& method, PcgWorkspace& work) {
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
  for (Eigen::VectorXd* v : {&work.r, &work.z, &work.p, &work.q}) {
    v->resize(n); // no-op after the first solve
  }
  Eigen::VectorXd &r = work.r, &z = work.z, &p = work.p, &q = work.q;
  Ones& ones = work.ones;
  // Deflation by the constant vector w = 1 (Saad et al., SIAM J. Sci. Comput. 21, 2000): x
  // moves along w until 1.r = 0, and every search direction is made A-orthogonal to w, so
  // 1.r stays zero at every iterate. For the Darcy block 1.r is the boundary fluxes'
  // imbalance over the thickness, which then balances to round-off at the CG's own rtol.
  // Its cost: a dot product over the rows next to held values per iteration.
  bool deflate = balanced;
  int it = 0;
  for (int restart = 0; restart < 5; ++restart) {
    double sum = 0.0;
    double rr = residual_norm2(a, b, x, &r, &sum, deflate && restart == 0 ? &ones : nullptr);
    deflate = deflate && ones.total > 0.0;
    if (deflate) { // x += c 1, r -= c A 1, with c such that 1.r = 0
      const double c = sum / ones.total;
      const double wr = ones_dot(ones, r);
      x.array() += c;
      for (std::size_t k = 0; k < ones.rows.size(); ++k) {
        r[ones.rows[k]] -= c * ones.value[k];
      }
      rr = std::max(rr - 2.0 * c * wr + c * c * ones.norm2, 0.0);
    }
    double rn = std::sqrt(rr);
    if (rn <= target) {
      residual = rn / nb;
      return it;
    }
    double rz = precond(r, z);
    const double mu0 = deflate ? ones_dot(ones, z) / ones.total : 0.0;
    p = z.array() - mu0;
    while (it < max_iterations) {
      ++it;
      const double pq = multiply_and_dot(a, p, q);
      if (!(pq > 0.0)) {
        throw SolverError(method + ": matrix or preconditioner not positive definite (p.Ap = " +
                          std::to_string(pq) + " at iteration " + std::to_string(it) + ")");
      }
      rn = std::sqrt(update_and_norm2(rz / pq, p, q, x, r));
      if (!std::isfinite(rn)) {
        throw SolverError(method + ": residual became non-finite at iteration " +
                          std::to_string(it));
      }
      if (rn <= target) {
        break;
      }
      const double rz_new = precond(r, z);
      const double beta = rz_new / rz;
      const double mu = deflate ? ones_dot(ones, z) / ones.total : 0.0;
      double* pd = p.data();
      const double* zd = z.data();
      for (Eigen::Index i = 0; i < n; ++i) {
        pd[i] = zd[i] + beta * pd[i] - mu;
      }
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

/// The V-cycle reads A three times per level and is bound by memory bandwidth: single
/// precision values cut those bytes by a third. The preconditioner stays symmetric (the same
/// rounded matrix in both sweeps and the residual) and CG iterates with the double A.
/// The inverse of the rounded diagonal is found in the same pass over A.
void single_and_inverse_diagonal(const SparseMatrix& a, std::vector<float>& out,
                                 Eigen::VectorXd& inv, const std::string& method) {
  out.resize(static_cast<std::size_t>(a.nonZeros()));
  inv.resize(a.rows());
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* v = a.valuePtr();
  float* o = out.data();
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    float d = 0.0f;
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      const auto f = static_cast<float>(v[k]);
      o[k] = f;
      if (inner[k] == i) {
        d = f;
      }
    }
    if (!(d > 0.0f)) {
      throw SolverError(method + ": non-positive diagonal " + std::to_string(d) + " in row " +
                        std::to_string(i));
    }
    inv[i] = 1.0 / static_cast<double>(d); // the smoother's diagonal
  }
}

/// One Gauss-Seidel sweep on A z = r, rows in increasing (forward) or decreasing order.
/// Returns sum r_i z_i over the z_i as each row leaves them: r.z after a backward sweep
/// that ends a V-cycle, since no later row changes z_i.
double gauss_seidel(const SparseMatrix& a, const float* value, const double* inv_diag,
                    const Eigen::VectorXd& r, Eigen::VectorXd& z, bool forward) {
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const float* v = value;
  const double* rd = r.data();
  const double* id = inv_diag;
  double* zd = z.data();
  const auto n = static_cast<std::int64_t>(a.rows());
  double rz = 0.0;
  for (std::int64_t step = 0; step < n; ++step) {
    const std::int64_t i = forward ? step : n - 1 - step;
    double sum = rd[i];
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      sum -= v[k] * zd[inner[k]];
    }
    zd[i] += sum * id[i];
    rz += rd[i] * zd[i];
  }
  return rz;
}

/// Forward Gauss-Seidel from z = 0 and the residual res = r - A z after it, in one pass over
/// A: after row i's update, r_i - sum_{j<=i} a_ij z_j is known, and the missing terms
/// -a_ij z_j (j > i) are added when row j, whose entries a_ji = a_ij are then in cache, is
/// updated. Saves one of the three passes over A per level (A must be symmetric).
void forward_sweep_with_residual(const SparseMatrix& a, const float* value, const double* inv_diag,
                                 const Eigen::VectorXd& r, Eigen::VectorXd& z,
                                 Eigen::VectorXd& res) {
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const float* v = value;
  const double* rd = r.data();
  const double* id = inv_diag;
  double* zd = z.data();
  double* sd = res.data();
  const auto n = static_cast<int>(a.rows());
  for (int i = 0; i < n; ++i) {
    double sum = rd[i];
    double diag = 0.0;
    int k = outer[i];
    for (; k < outer[i + 1] && inner[k] < i; ++k) {
      sum -= v[k] * zd[inner[k]];
    }
    if (k < outer[i + 1] && inner[k] == i) {
      diag = v[k];
    }
    const double zi = sum * id[i];
    zd[i] = zi;
    sd[i] = sum - diag * zi;
    for (int m = outer[i]; m < k; ++m) {
      sd[inner[m]] -= v[m] * zi;
    }
  }
}

void transpose(const Csr& m, Csr& t) {
  t.rows = m.cols;
  t.cols = m.rows;
  t.ptr.assign(static_cast<std::size_t>(m.cols) + 1, 0);
  for (int c : m.col) {
    ++t.ptr[c + 1];
  }
  for (int c = 0; c < m.cols; ++c) {
    t.ptr[c + 1] += t.ptr[c];
  }
  t.col.resize(m.col.size());
  t.val.resize(m.val.size());
  for (int i = 0; i < m.rows; ++i) {
    for (int k = m.ptr[i]; k < m.ptr[i + 1]; ++k) {
      const int slot = t.ptr[m.col[k]]++; // ptr[c] runs ahead as column c fills
      t.col[slot] = i;
      t.val[slot] = m.val[k];
    }
  }
  for (int c = m.cols; c > 0; --c) { // and is moved back by one column
    t.ptr[c] = t.ptr[c - 1];
  }
  t.ptr[0] = 0;
}

void galerkin(const SparseMatrix& a, const Csr& p, GalerkinWork& w, SparseMatrix& out) {
  const int n = p.rows, nc = p.cols;
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* v = a.valuePtr();
  std::vector<int>& mark = w.mark; // slot of column c in the row being built, or -1
  mark.assign(static_cast<std::size_t>(nc), -1);
  Csr& b = w.b;
  b.rows = n;
  b.cols = nc;
  b.ptr.resize(static_cast<std::size_t>(n) + 1);
  b.ptr[0] = 0;
  b.col.clear();
  b.val.clear();
  for (int i = 0; i < n; ++i) {
    const int start = static_cast<int>(b.col.size());
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      const int j = inner[k];
      const double aij = v[k];
      for (int m = p.ptr[j]; m < p.ptr[j + 1]; ++m) {
        const int c = p.col[m];
        if (mark[c] < start) {
          mark[c] = static_cast<int>(b.col.size());
          b.col.push_back(c);
          b.val.push_back(aij * p.val[m]);
        } else {
          b.val[mark[c]] += aij * p.val[m];
        }
      }
    }
    b.ptr[i + 1] = static_cast<int>(b.col.size());
  }
  transpose(p, w.pt);
  const Csr& pt = w.pt;
  // Upper triangle (J >= I) of P^T B, rows sorted.
  mark.assign(static_cast<std::size_t>(nc), -1);
  Csr& u = w.u;
  u.rows = u.cols = nc;
  u.ptr.resize(static_cast<std::size_t>(nc) + 1);
  u.ptr[0] = 0;
  u.col.clear();
  u.val.clear();
  auto& row = w.row;
  for (int ci = 0; ci < nc; ++ci) {
    row.clear();
    for (int k = pt.ptr[ci]; k < pt.ptr[ci + 1]; ++k) {
      const int i = pt.col[k];
      const double wi = pt.val[k];
      for (int m = b.ptr[i]; m < b.ptr[i + 1]; ++m) {
        const int cj = b.col[m];
        if (cj < ci) {
          continue;
        }
        if (mark[cj] < 0) {
          mark[cj] = static_cast<int>(row.size());
          row.emplace_back(cj, wi * b.val[m]);
        } else {
          row[mark[cj]].second += wi * b.val[m];
        }
      }
    }
    for (const auto& e : row) {
      mark[e.first] = -1;
    }
    std::sort(row.begin(), row.end());
    for (const auto& [c, x] : row) {
      u.col.push_back(c);
      u.val.push_back(x);
    }
    u.ptr[ci + 1] = static_cast<int>(u.col.size());
  }
  // Mirror: row I is its entries below the diagonal (from the upper rows J < I, met in
  // increasing J) followed by its own upper row.
  std::vector<int>& count = w.mark;
  count.assign(static_cast<std::size_t>(nc), 0);
  for (int ci = 0; ci < nc; ++ci) {
    count[ci] += u.ptr[ci + 1] - u.ptr[ci];
    for (int k = u.ptr[ci]; k < u.ptr[ci + 1]; ++k) {
      count[u.col[k]] += u.col[k] != ci ? 1 : 0;
    }
  }
  std::int64_t nnz = 0;
  for (int c : count) {
    nnz += c;
  }
  if (out.rows() != nc || out.nonZeros() != nnz) {
    out.resize(nc, nc);
    out.resizeNonZeros(static_cast<Eigen::Index>(nnz));
  }
  int* o_outer = out.outerIndexPtr();
  int* o_inner = out.innerIndexPtr();
  double* o_val = out.valuePtr();
  o_outer[0] = 0;
  for (int ci = 0; ci < nc; ++ci) {
    o_outer[ci + 1] = o_outer[ci] + count[ci];
  }
  std::vector<int>& fill = w.mark;
  fill.assign(o_outer, o_outer + nc);
  for (int ci = 0; ci < nc; ++ci) {
    for (int k = u.ptr[ci]; k < u.ptr[ci + 1]; ++k) {
      const int cj = u.col[k];
      if (cj != ci) { // a_(cj, ci), below the diagonal of row cj
        o_inner[fill[cj]] = ci;
        o_val[fill[cj]++] = u.val[k];
      }
    }
  }
  // A row's lower part is complete only once every row above it is done: the upper parts
  // follow in a second pass.
  for (int ci = 0; ci < nc; ++ci) {
    for (int k = u.ptr[ci]; k < u.ptr[ci + 1]; ++k) {
      o_inner[fill[ci]] = u.col[k];
      o_val[fill[ci]++] = u.val[k];
    }
  }
}

} // namespace flow::kernels
