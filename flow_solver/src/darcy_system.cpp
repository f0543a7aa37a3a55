#include "flow/darcy_system.hpp"

#include "flow/mesh_builder.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace flow {
namespace {

/// Gradients of the three hat functions times 2A: (b_i, c_i), and the area A.
struct TriangleGeometry {
  double b[3], c[3], area;
};

// Forced inline: GCC kept it out of line, a call and a struct through memory per triangle in
// the assembly loop.
[[gnu::always_inline]] inline TriangleGeometry geometry(const double* xy, const std::int32_t* t) {
  const double x0 = xy[2 * t[0]], y0 = xy[2 * t[0] + 1];
  const double x1 = xy[2 * t[1]], y1 = xy[2 * t[1] + 1];
  const double x2 = xy[2 * t[2]], y2 = xy[2 * t[2] + 1];
  TriangleGeometry g{{y1 - y2, y2 - y0, y0 - y1}, {x2 - x1, x0 - x2, x1 - x0}, 0.0};
  g.area = 0.5 * ((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0));
  return g;
}

/// Position of each node along a Morton (Z-order) curve over the bounding box: nodes close in
/// space get close numbers, which is what the sparse kernels need (a bandwidth-reducing
/// ordering such as RCM does as well on these meshes; this one costs a sort).
std::vector<std::int32_t> morton_ranks(const std::vector<double>& xy) {
  const std::size_t n = xy.size() / 2;
  double x0 = 0.0, x1 = 0.0, y0 = 0.0, y1 = 0.0;
  if (n > 0) {
    x0 = x1 = xy[0];
    y0 = y1 = xy[1];
  }
  for (std::size_t i = 0; i < n; ++i) {
    x0 = std::min(x0, xy[2 * i]);
    x1 = std::max(x1, xy[2 * i]);
    y0 = std::min(y0, xy[2 * i + 1]);
    y1 = std::max(y1, xy[2 * i + 1]);
  }
  const double sx = x1 > x0 ? 65535.0 / (x1 - x0) : 0.0, sy = y1 > y0 ? 65535.0 / (y1 - y0) : 0.0;
  auto spread = [](std::uint64_t v) { // 16 bits -> every other bit of 32
    v = (v | (v << 8)) & 0x00FF00FFu;
    v = (v | (v << 4)) & 0x0F0F0F0Fu;
    v = (v | (v << 2)) & 0x33333333u;
    v = (v | (v << 1)) & 0x55555555u;
    return v;
  };
  std::vector<std::uint64_t> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto ix = static_cast<std::uint64_t>((xy[2 * i] - x0) * sx);
    const auto iy = static_cast<std::uint64_t>((xy[2 * i + 1] - y0) * sy);
    key[i] = ((spread(ix) | (spread(iy) << 1)) << 32) | i; // ties keep mesh order
  }
  std::sort(key.begin(), key.end());
  std::vector<std::int32_t> rank(n);
  for (std::size_t r = 0; r < n; ++r) {
    rank[key[r] & 0xffffffffu] = static_cast<std::int32_t>(r);
  }
  return rank;
}

} // namespace

DarcySystem::DarcySystem(const coupler::CouplingMesh& mesh,
                         const std::vector<std::string>& dirichlet_tags, double thickness)
    : xy_(mesh.xy), triangles_(mesh.triangles), tag_names_(mesh.tag_names), thickness_(thickness) {
  const std::size_t n = mesh.n_nodes();
  if (n >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    throw MeshError("mesh too large for 32-bit node indices");
  }
  // 1. Constrained nodes and the tag each one reports its reaction to.
  node_tag_.assign(n, -1);
  for (const auto& name : dirichlet_tags) {
    const int tag = find_tag(mesh, name);
    if (tag < 0) {
      throw MeshError("Dirichlet boundary '" + name + "' is not in the mesh");
    }
    for (std::size_t k = 0; k < mesh.edge_tags.size(); ++k) {
      if (mesh.edge_tags[k] != tag) {
        continue;
      }
      for (int s = 0; s < 2; ++s) {
        auto& t = node_tag_[mesh.boundary_edges[2 * k + s]];
        if (t < 0) {
          t = tag;
        }
      }
    }
  }
  // 2. Internal numbering along a Morton curve of the nodes, and the free dofs in that order.
  rank_ = morton_ranks(xy_);
  order_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    order_[rank_[i]] = static_cast<std::int32_t>(i);
  }
  xy_rank_.resize(2 * n);
  for (std::size_t r = 0; r < n; ++r) {
    xy_rank_[2 * r] = xy_[2 * order_[r]];
    xy_rank_[2 * r + 1] = xy_[2 * order_[r] + 1];
  }
  free_index_.assign(n, -1);
  for (std::size_t r = 0; r < n; ++r) {
    const std::int32_t node = order_[r];
    if (node_tag_[node] < 0) {
      free_index_[node] = static_cast<std::int32_t>(free_nodes_.size());
      free_nodes_.push_back(node);
    }
  }
  dirichlet_.assign(n, 0.0);
  load_.assign(n, 0.0);

  // Triangles in the order of their lowest vertex rank, vertices as ranks.
  const std::size_t n_tri = mesh.n_triangles();
  {
    std::vector<std::uint64_t> key(n_tri);
    for (std::size_t e = 0; e < n_tri; ++e) {
      const std::int32_t* t = &triangles_[3 * e];
      const auto low = std::min({rank_[t[0]], rank_[t[1]], rank_[t[2]]});
      key[e] = (static_cast<std::uint64_t>(low) << 32) | static_cast<std::uint32_t>(e);
    }
    std::sort(key.begin(), key.end());
    tri_order_.resize(n_tri);
    tri_rank_.resize(3 * n_tri);
    for (std::size_t k = 0; k < n_tri; ++k) {
      const auto e = static_cast<std::int32_t>(key[k] & 0xffffffffu);
      tri_order_[k] = e;
      for (int i = 0; i < 3; ++i) {
        tri_rank_[3 * k + i] = rank_[triangles_[3 * e + i]];
      }
    }
  }

  // 3. Pattern of K (ranks): all (row, col) pairs of element entries, sorted and made unique.
  std::vector<std::uint64_t> keys;
  keys.reserve(9 * n_tri);
  for (std::size_t k = 0; k < n_tri; ++k) {
    const std::int32_t* t = &tri_rank_[3 * k];
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        keys.push_back((static_cast<std::uint64_t>(t[i]) << 32) | static_cast<std::uint32_t>(t[j]));
      }
    }
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  if (keys.size() >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    throw MeshError("mesh too large: stiffness has more than 2^31 entries");
  }
  k_row_.assign(n + 1, 0);
  k_col_.resize(keys.size());
  for (std::size_t s = 0; s < keys.size(); ++s) {
    ++k_row_[(keys[s] >> 32) + 1];
    k_col_[s] = static_cast<std::int32_t>(keys[s] & 0xffffffffu);
  }
  for (std::size_t i = 0; i < n; ++i) {
    k_row_[i + 1] += k_row_[i];
  }
  k_val_.assign(keys.size(), 0.0);
  keys.clear();
  keys.shrink_to_fit();

  // 4. A = K restricted to free rows and columns (free dofs are numbered in rank order, so A's
  //    rows stay sorted), and the free-row / constrained-column entries that go to the rhs.
  const std::size_t nf = free_nodes_.size();
  std::vector<int> a_outer(nf + 1, 0);
  for (std::size_t r = 0; r < nf; ++r) {
    const std::int32_t row = rank_[free_nodes_[r]];
    for (std::int64_t s = k_row_[row]; s < k_row_[row + 1]; ++s) {
      const std::int32_t col_node = order_[k_col_[s]];
      if (free_index_[col_node] >= 0) {
        a_source_.push_back(static_cast<std::int32_t>(s));
      } else {
        coupling_.push_back({static_cast<std::int32_t>(r), static_cast<std::int32_t>(s), col_node});
      }
    }
    a_outer[r + 1] = static_cast<int>(a_source_.size());
  }
  a_.resize(static_cast<Eigen::Index>(nf), static_cast<Eigen::Index>(nf));
  a_.resizeNonZeros(static_cast<Eigen::Index>(a_source_.size()));
  std::copy(a_outer.begin(), a_outer.end(), a_.outerIndexPtr());
  for (std::size_t s = 0; s < a_source_.size(); ++s) {
    a_.innerIndexPtr()[s] = free_index_[order_[k_col_[a_source_[s]]]];
    a_.valuePtr()[s] = 0.0;
  }
  // K slot -> A entry (-1 off A); the K slots off A are the only ones K keeps values for.
  std::vector<std::int32_t> k_to_a(k_col_.size(), -1);
  for (std::size_t s = 0; s < a_source_.size(); ++s) {
    k_to_a[a_source_[s]] = static_cast<std::int32_t>(s);
  }

  // 5. Row-order records. K_ij (i != j) sums the one or two triangles on edge ij, each
  //    mobility times a geometric weight w = (b_i b_j + c_i c_j) / (4 A), and a row of the P1
  //    stiffness sums to zero (the hat functions sum to one), so K_ii = -sum_j K_ij. Refreshing
  //    K row by row from these records writes A and K once each, in memory order, with no
  //    zero-fill and no scatter; the diagonal as minus the row sum makes the discrete fluxes
  //    balance to round-off. (i, j) and (j, i) read the same triangles and weights in the same
  //    order, so A is exactly symmetric (the multigrid's fused sweep relies on it).
  const std::size_t n_slots = k_col_.size();
  diag_slot_.resize(n);
  for (std::size_t r = 0; r < n; ++r) {
    const auto begin = k_col_.begin() + k_row_[r], end = k_col_.begin() + k_row_[r + 1];
    const auto d = std::lower_bound(begin, end, static_cast<std::int32_t>(r));
    if (d == end || *d != static_cast<std::int32_t>(r)) {
      throw MeshError("node " + std::to_string(order_[r]) + " is in no triangle");
    }
    diag_slot_[r] = static_cast<std::int32_t>(d - k_col_.begin());
  }
  // Off-diagonal slot s of row r is record s - r (before the diagonal) or s - r - 1 (after).
  auto record_of = [&](std::size_t r, std::int32_t s) {
    return static_cast<std::size_t>(s) - r - (s > diag_slot_[r] ? 1 : 0);
  };
  const std::size_t n_off = n_slots - n;
  offdiag_tri_.assign(2 * n_off, -1);
  offdiag_w_.assign(2 * n_off, 0.0);
  for (std::size_t k = 0; k < n_tri; ++k) {
    const std::int32_t* t = &tri_rank_[3 * k];
    const TriangleGeometry g = geometry(xy_rank_.data(), t);
    for (int i = 0; i < 3; ++i) {
      for (int j = i + 1; j < 3; ++j) {
        const double w = (g.b[i] * g.b[j] + g.c[i] * g.c[j]) / (4.0 * g.area);
        for (const auto& [row, col] : {std::pair{t[i], t[j]}, std::pair{t[j], t[i]}}) {
          const auto r = static_cast<std::size_t>(row);
          const auto begin = k_col_.begin() + k_row_[r], end = k_col_.begin() + k_row_[r + 1];
          const auto s =
              static_cast<std::int32_t>(std::lower_bound(begin, end, col) - k_col_.begin());
          const std::size_t q = record_of(r, s);
          // Triangles are visited in increasing k: the first one on an edge takes place 0,
          // in both directions alike.
          const int place = offdiag_tri_[2 * q] < 0 ? 0 : 1;
          if (place == 1 && offdiag_tri_[2 * q + 1] >= 0) {
            throw MeshError("edge shared by more than two triangles (node " +
                            std::to_string(order_[r]) + ")");
          }
          offdiag_tri_[2 * q + place] = static_cast<std::int32_t>(k);
          offdiag_w_[2 * q + place] = w;
        }
      }
    }
  }
  for (std::size_t q = 0; q < n_off; ++q) { // a boundary edge: its one triangle, weight 0
    if (offdiag_tri_[2 * q + 1] < 0) {
      offdiag_tri_[2 * q + 1] = offdiag_tri_[2 * q];
    }
  }
  slot_dest_.resize(n_slots);
  for (std::size_t s = 0; s < n_slots; ++s) {
    slot_dest_[s] = k_to_a[s] >= 0 ? k_to_a[s] : ~static_cast<std::int32_t>(s);
  }
  // Assembly no longer reads these.
  xy_rank_ = {};
  tri_rank_ = {};
  b_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(nf));
}

void DarcySystem::set_boundary_pressure(const std::string& tag, double pressure) {
  const auto it = std::find(tag_names_.begin(), tag_names_.end(), tag);
  if (it == tag_names_.end()) {
    throw MeshError("no boundary '" + tag + "' to hold a pressure on");
  }
  const auto index = static_cast<std::int32_t>(it - tag_names_.begin());
  for (std::size_t i = 0; i < node_tag_.size(); ++i) {
    if (node_tag_[i] == index) {
      dirichlet_[i] = pressure;
    }
  }
}

void DarcySystem::set_dirichlet_values(std::span<const double> p) {
  if (p.size() != n_nodes()) {
    throw std::invalid_argument("set_dirichlet_values: " + std::to_string(p.size()) +
                                " values for " + std::to_string(n_nodes()) + " nodes");
  }
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (node_tag_[i] >= 0) {
      dirichlet_[i] = p[i];
    }
  }
}

void DarcySystem::set_load(std::span<const double> f) {
  if (f.size() != n_nodes()) {
    throw std::invalid_argument("set_load: " + std::to_string(f.size()) + " values for " +
                                std::to_string(n_nodes()) + " nodes");
  }
  load_.assign(f.begin(), f.end());
}

template <bool Single> void DarcySystem::refresh_rows() {
  const double* m = mobility_sorted_.data();
  double* av = a_.valuePtr();
  double* kv = k_val_.data();
  float* sv = nullptr;
  double* inv = nullptr;
  if constexpr (Single) {
    a_single_.resize(static_cast<std::size_t>(a_.nonZeros()));
    a_inverse_diagonal_single_.resize(a_.rows());
    sv = a_single_.data();
    inv = a_inverse_diagonal_single_.data();
  }
  std::size_t free_row = 0;
  const std::int32_t* tri = offdiag_tri_.data();
  const double* w = offdiag_w_.data();
  const std::int32_t* dest = slot_dest_.data();
  const std::size_t n = n_nodes();
  for (std::size_t r = 0; r < n; ++r) {
    const auto d = static_cast<std::int64_t>(diag_slot_[r]);
    double sum = 0.0;
    for (std::int64_t s = k_row_[r]; s < k_row_[r + 1]; ++s) {
      if (s == d) {
        continue;
      }
      const double v = m[tri[0]] * w[0] + m[tri[1]] * w[1];
      tri += 2;
      w += 2;
      sum += v;
      const std::int32_t at = dest[s];
      if (at >= 0) {
        av[at] = v;
        if constexpr (Single) {
          sv[at] = static_cast<float>(v);
        }
      } else {
        kv[~at] = v;
      }
    }
    const std::int32_t at = dest[d];
    if (at >= 0) {
      av[at] = -sum;
      if constexpr (Single) {
        const auto f = static_cast<float>(-sum);
        if (!(f > 0.0f)) { // a mobility <= 0 got past the permeability law's checks
          throw std::runtime_error("non-positive diagonal " + std::to_string(f) + " in row " +
                                   std::to_string(free_row) + " of A");
        }
        sv[at] = f;
        inv[free_row] = 1.0 / static_cast<double>(f);
      }
      ++free_row;
    } else {
      kv[~at] = -sum;
    }
  }
}

void DarcySystem::assemble_system(std::span<const double> mobility) {
  if (mobility.size() != n_triangles()) {
    throw std::invalid_argument("assemble_system: " + std::to_string(mobility.size()) +
                                " mobilities for " + std::to_string(n_triangles()) + " triangles");
  }
  const std::size_t n_tri = n_triangles();
  // The mobility arrives in mesh order, which is unrelated to the assembly order: gathering it
  // in a loop of its own lets the CPU overlap the cache misses.
  mobility_sorted_.resize(n_tri);
  for (std::size_t k = 0; k < n_tri; ++k) {
    mobility_sorted_[k] = mobility[tri_order_[k]];
  }
  if (keep_single_) {
    refresh_rows<true>();
  } else {
    refresh_rows<false>();
  }
  for (std::size_t r = 0; r < free_nodes_.size(); ++r) {
    b_[static_cast<Eigen::Index>(r)] = load_[free_nodes_[r]];
  }
  for (const Coupling& c : coupling_) {
    b_[c.free_row] -= k_val_[c.k_slot] * dirichlet_[c.node];
  }
}

void DarcySystem::expand(const Eigen::VectorXd& x, std::vector<double>& p) const {
  p.resize(n_nodes());
  for (std::size_t i = 0; i < p.size(); ++i) {
    p[i] = free_index_[i] >= 0 ? x[free_index_[i]] : dirichlet_[i];
  }
}

Eigen::VectorXd DarcySystem::restrict_to_free(std::span<const double> p) const {
  Eigen::VectorXd x(static_cast<Eigen::Index>(n_free()));
  for (std::size_t r = 0; r < free_nodes_.size(); ++r) {
    x[static_cast<Eigen::Index>(r)] = p[free_nodes_[r]];
  }
  return x;
}

std::vector<double> DarcySystem::boundary_fluxes(std::span<const double> p) const {
  std::vector<double> flux(n_tags(), 0.0);
  for (std::size_t i = 0; i < node_tag_.size(); ++i) {
    if (node_tag_[i] < 0) {
      continue;
    }
    double reaction = -load_[i];
    for (std::int64_t s = k_row_[rank_[i]]; s < k_row_[rank_[i] + 1]; ++s) {
      reaction += k_val_[s] * p[order_[k_col_[s]]];
    }
    flux[node_tag_[i]] -= thickness_ * reaction;
  }
  return flux;
}

std::vector<double> DarcySystem::pressure_gradient(std::span<const double> p) const {
  std::vector<double> grad(2 * n_triangles());
  for (std::size_t e = 0; e < n_triangles(); ++e) {
    const std::int32_t* t = &triangles_[3 * e];
    const TriangleGeometry g = geometry(xy_.data(), t);
    double gx = 0.0, gy = 0.0;
    for (int i = 0; i < 3; ++i) {
      gx += g.b[i] * p[t[i]];
      gy += g.c[i] * p[t[i]];
    }
    grad[2 * e] = gx / (2.0 * g.area);
    grad[2 * e + 1] = gy / (2.0 * g.area);
  }
  return grad;
}

std::vector<double> DarcySystem::darcy_velocity(std::span<const double> p,
                                                std::span<const double> mobility) const {
  std::vector<double> u = pressure_gradient(p);
  for (std::size_t e = 0; e < n_triangles(); ++e) {
    u[2 * e] *= -mobility[e];
    u[2 * e + 1] *= -mobility[e];
  }
  return u;
}

double DarcySystem::total_source() const {
  double s = 0.0;
  for (double f : load_) {
    s += f;
  }
  return thickness_ * s;
}

} // namespace flow
