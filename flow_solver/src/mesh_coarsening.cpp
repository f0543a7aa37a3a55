#include "flow/mesh_hierarchy.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

namespace flow {
namespace {

/// One level of the coarsening, over all nodes (constrained ones too: a coarse function must
/// vanish where the pressure is held, so they take part and are dropped from P at the end).
struct NodeLevel {
  std::vector<double> xy;        // 2 per node, m
  std::vector<std::int32_t> ptr; // adjacency (CSR, no self loops, sorted)
  std::vector<std::int32_t> adj;
  std::vector<char> boundary;     // on the domain's boundary (coarsened first, so it survives)
  std::vector<std::int32_t> orig; // the finest level's node it is
  std::size_t size() const { return boundary.size(); }
};

/// A node's interpolation: up to three coarse nodes (level-local indices of the coarse level)
/// and their weights (barycentric; a coarse node itself has one weight 1).
struct Interpolation {
  std::array<std::int32_t, 3> from{-1, -1, -1};
  std::array<double, 3> weight{0.0, 0.0, 0.0};
};

/// The CSR adjacency of `n` nodes from directed pairs (a, b), duplicates allowed: counted into
/// rows, then each (short) row sorted and made unique.
void build_adjacency(std::size_t n, const std::vector<std::pair<std::int32_t, std::int32_t>>& pairs,
                     NodeLevel& level) {
  std::vector<std::int32_t> start(n + 1, 0);
  for (const auto& [a, b] : pairs) {
    ++start[static_cast<std::size_t>(a) + 1];
  }
  for (std::size_t i = 0; i < n; ++i) {
    start[i + 1] += start[i];
  }
  std::vector<std::int32_t> raw(pairs.size()), fill(start.begin(), start.end() - 1);
  for (const auto& [a, b] : pairs) {
    raw[static_cast<std::size_t>(fill[static_cast<std::size_t>(a)]++)] = b;
  }
  level.ptr.assign(n + 1, 0);
  level.adj.clear();
  level.adj.reserve(raw.size() / 2);
  for (std::size_t i = 0; i < n; ++i) {
    auto first = raw.begin() + start[i], last = raw.begin() + start[i + 1];
    std::sort(first, last);
    last = std::unique(first, last);
    level.adj.insert(level.adj.end(), first, last);
    level.ptr[i + 1] = static_cast<std::int32_t>(level.adj.size());
  }
}

NodeLevel finest_level(const coupler::CouplingMesh& mesh) {
  NodeLevel l;
  const std::size_t n = mesh.n_nodes();
  l.xy = mesh.xy;
  l.boundary.assign(n, 0);
  for (std::int32_t v : mesh.boundary_edges) {
    l.boundary[static_cast<std::size_t>(v)] = 1;
  }
  l.orig.resize(n);
  std::iota(l.orig.begin(), l.orig.end(), 0);
  // Each triangle links each corner to the other two: counted, filled, then each row sorted.
  std::vector<std::int32_t> start(n + 1, 0);
  for (std::int32_t v : mesh.triangles) {
    start[static_cast<std::size_t>(v) + 1] += 2;
  }
  for (std::size_t i = 0; i < n; ++i) {
    start[i + 1] += start[i];
  }
  std::vector<std::int32_t> raw(static_cast<std::size_t>(start[n])),
      fill(start.begin(), start.end() - 1);
  for (std::size_t e = 0; e < mesh.n_triangles(); ++e) {
    const std::int32_t* t = &mesh.triangles[3 * e];
    for (int k = 0; k < 3; ++k) {
      auto& f = fill[static_cast<std::size_t>(t[k])];
      raw[static_cast<std::size_t>(f++)] = t[(k + 1) % 3];
      raw[static_cast<std::size_t>(f++)] = t[(k + 2) % 3];
    }
  }
  l.ptr.assign(n + 1, 0);
  l.adj.reserve(raw.size() / 2);
  for (std::size_t i = 0; i < n; ++i) {
    auto first = raw.begin() + start[i], last = raw.begin() + start[i + 1];
    std::sort(first, last);
    last = std::unique(first, last);
    l.adj.insert(l.adj.end(), first, last);
    l.ptr[i + 1] = static_cast<std::int32_t>(l.adj.size());
  }
  return l;
}

/// Visit order: boundary nodes first, each group along a Morton curve of the coordinates, so
/// the independent set is spread evenly and the boundary keeps every other node.
std::vector<std::int32_t> visit_order(const NodeLevel& l) {
  const std::size_t n = l.size();
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (std::size_t i = 0; i < n; ++i) {
    x0 = std::min(x0, l.xy[2 * i]);
    x1 = std::max(x1, l.xy[2 * i]);
    y0 = std::min(y0, l.xy[2 * i + 1]);
    y1 = std::max(y1, l.xy[2 * i + 1]);
  }
  const double scale = 65535.0 / std::max({x1 - x0, y1 - y0, 1e-300});
  auto spread = [](std::uint64_t v) {
    v &= 0xffff;
    v = (v | (v << 8)) & 0x00ff00ffULL;
    v = (v | (v << 4)) & 0x0f0f0f0fULL;
    v = (v | (v << 2)) & 0x33333333ULL;
    v = (v | (v << 1)) & 0x55555555ULL;
    return v;
  };
  std::vector<std::pair<std::uint64_t, std::int32_t>> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto qx = static_cast<std::uint64_t>((l.xy[2 * i] - x0) * scale);
    const auto qy = static_cast<std::uint64_t>((l.xy[2 * i + 1] - y0) * scale);
    const std::uint64_t interior = l.boundary[i] ? 0 : 1;
    key[i] = {(interior << 40) | (spread(qx) | (spread(qy) << 1)), static_cast<std::int32_t>(i)};
  }
  std::sort(key.begin(), key.end());
  std::vector<std::int32_t> order(n);
  for (std::size_t k = 0; k < n; ++k) {
    order[k] = key[k].second;
  }
  return order;
}

/// Barycentric coordinates of p in triangle (a, b, c); false for a degenerate triangle.
bool barycentric(const double* p, const double* a, const double* b, const double* c,
                 std::array<double, 3>& l) {
  const double det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
  const double scale =
      std::abs(b[0] - a[0]) + std::abs(b[1] - a[1]) + std::abs(c[0] - a[0]) + std::abs(c[1] - a[1]);
  if (!(std::abs(det) > 1e-12 * scale * scale)) {
    return false;
  }
  l[1] = ((p[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (p[1] - a[1])) / det;
  l[2] = ((b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1])) / det;
  l[0] = 1.0 - l[1] - l[2];
  return true;
}

/// The P1 interpolation of a fine node from nearby coarse nodes (within two edges): the
/// smallest triangle of them that contains it; else the closest segment it projects onto;
/// else the nearest coarse node. `coarse_index[i]` is i's index on the coarse level or -1.
Interpolation interpolate(const NodeLevel& l, std::int32_t i,
                          const std::vector<std::int32_t>& coarse_index,
                          std::vector<std::int32_t>& mark, std::vector<std::int32_t>& cand) {
  constexpr std::size_t kNearest = 7; // candidates kept, nearest first (35 triangles)
  const double* p = &l.xy[2 * static_cast<std::size_t>(i)];
  cand.clear();
  auto consider = [&](std::int32_t j) {
    if (coarse_index[static_cast<std::size_t>(j)] >= 0 && mark[static_cast<std::size_t>(j)] != i) {
      mark[static_cast<std::size_t>(j)] = i;
      cand.push_back(j);
    }
  };
  for (std::int32_t k = l.ptr[i]; k < l.ptr[i + 1]; ++k) {
    const std::int32_t j = l.adj[k];
    consider(j);
    for (std::int32_t m = l.ptr[j]; m < l.ptr[j + 1]; ++m) {
      consider(l.adj[m]);
    }
  }
  auto dist2 = [&](std::int32_t j) {
    const double dx = l.xy[2 * j] - p[0], dy = l.xy[2 * j + 1] - p[1];
    return dx * dx + dy * dy;
  };
  // Nearest first (ties by index, so the choice is the same in every run).
  std::array<std::pair<double, std::int32_t>, 64> near;
  const std::size_t n_near = std::min<std::size_t>(cand.size(), near.size());
  for (std::size_t k = 0; k < n_near; ++k) {
    near[k] = {dist2(cand[k]), cand[k]};
  }
  const std::size_t kept = std::min(n_near, kNearest);
  std::partial_sort(near.begin(), near.begin() + static_cast<std::ptrdiff_t>(kept),
                    near.begin() + static_cast<std::ptrdiff_t>(n_near));
  cand.resize(kept);
  std::array<double, kNearest> dist{};
  for (std::size_t k = 0; k < kept; ++k) {
    cand[k] = near[k].second;
    dist[k] = std::sqrt(near[k].first);
  }
  Interpolation best;
  double best_score = std::numeric_limits<double>::infinity();
  std::array<double, 3> lam{};
  // Triangles with the nearest coarse node as a corner first (almost always one contains the
  // node); the others only when none does.
  for (std::size_t a = 0; a < cand.size() && (a == 0 || best.from[0] < 0); ++a) {
    for (std::size_t b = a + 1; b < cand.size(); ++b) {
      for (std::size_t c = b + 1; c < cand.size(); ++c) {
        if (!barycentric(p, &l.xy[2 * cand[a]], &l.xy[2 * cand[b]], &l.xy[2 * cand[c]], lam)) {
          continue;
        }
        if (std::min({lam[0], lam[1], lam[2]}) < -1e-10) {
          continue;
        }
        const double score = dist[a] + dist[b] + dist[c];
        if (score < best_score) {
          best_score = score;
          best.from = {cand[a], cand[b], cand[c]};
          best.weight = {lam[0], lam[1], lam[2]};
        }
      }
    }
  }
  if (best.from[0] >= 0) {
    return best;
  }
  // Outside every triangle (a convex corner, a hole's edge): along the nearest segment.
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t a = 0; a < cand.size(); ++a) {
    for (std::size_t b = a + 1; b < cand.size(); ++b) {
      const double* u = &l.xy[2 * cand[a]];
      const double* v = &l.xy[2 * cand[b]];
      const double ex = v[0] - u[0], ey = v[1] - u[1], len2 = ex * ex + ey * ey;
      if (!(len2 > 0.0)) {
        continue;
      }
      const double t = ((p[0] - u[0]) * ex + (p[1] - u[1]) * ey) / len2;
      if (t < 0.0 || t > 1.0) {
        continue;
      }
      const double dx = u[0] + t * ex - p[0], dy = u[1] + t * ey - p[1];
      const double d = dx * dx + dy * dy;
      if (d < best_d) {
        best_d = d;
        best.from = {cand[a], cand[b], -1};
        best.weight = {1.0 - t, t, 0.0};
      }
    }
  }
  if (best.from[0] >= 0 && best_d <= dist2(cand.front())) {
    return best;
  }
  Interpolation nearest; // MIS is maximal: every fine node has a coarse neighbour
  nearest.from[0] = cand.front();
  nearest.weight[0] = 1.0;
  return nearest;
}

/// One coarsening step: a maximal independent set of the level's graph (boundary first) is the
/// coarse level; every other node is interpolated from coarse nodes near it. Coarse nodes are
/// adjacent when they share a fine neighbour or one fine node's interpolation.
NodeLevel coarsen(const NodeLevel& l, std::vector<Interpolation>& interp) {
  const std::size_t n = l.size();
  std::vector<std::int32_t> coarse_index(n, -1);
  std::vector<char> decided(n, 0);
  std::int32_t nc = 0;
  for (std::int32_t i : visit_order(l)) {
    if (decided[static_cast<std::size_t>(i)]) {
      continue;
    }
    decided[static_cast<std::size_t>(i)] = 1;
    coarse_index[static_cast<std::size_t>(i)] = nc++;
    for (std::int32_t k = l.ptr[i]; k < l.ptr[i + 1]; ++k) {
      decided[static_cast<std::size_t>(l.adj[k])] = 1;
    }
  }
  // Coarse nodes numbered in the fine level's order (the finest level's locality is kept).
  nc = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (coarse_index[i] >= 0) {
      coarse_index[i] = nc++;
    }
  }
  interp.assign(n, Interpolation{});
  std::vector<std::int32_t> mark(n, -1), cand;
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
  for (std::size_t i = 0; i < n; ++i) {
    Interpolation& w = interp[i];
    if (coarse_index[i] >= 0) {
      w.from[0] = coarse_index[i];
      w.weight[0] = 1.0;
      continue;
    }
    w = interpolate(l, static_cast<std::int32_t>(i), coarse_index, mark, cand);
    for (std::int32_t& f : w.from) {
      f = f >= 0 ? coarse_index[static_cast<std::size_t>(f)] : -1;
    }
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        if (a != b && w.from[a] >= 0 && w.from[b] >= 0) {
          pairs.emplace_back(w.from[a], w.from[b]);
        }
      }
    }
    // Coarse neighbours of this fine node are two edges apart: adjacent on the coarse level.
    cand.clear();
    for (std::int32_t k = l.ptr[i]; k < l.ptr[i + 1]; ++k) {
      const std::int32_t c = coarse_index[static_cast<std::size_t>(l.adj[k])];
      if (c >= 0) {
        cand.push_back(c);
      }
    }
    for (std::int32_t a : cand) {
      for (std::int32_t b : cand) {
        if (a != b) {
          pairs.emplace_back(a, b);
        }
      }
    }
  }
  NodeLevel c;
  c.xy.resize(2 * static_cast<std::size_t>(nc));
  c.boundary.resize(static_cast<std::size_t>(nc));
  c.orig.resize(static_cast<std::size_t>(nc));
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t k = coarse_index[i];
    if (k >= 0) {
      c.xy[2 * k] = l.xy[2 * i];
      c.xy[2 * k + 1] = l.xy[2 * i + 1];
      c.boundary[k] = l.boundary[i];
      c.orig[k] = l.orig[i];
    }
  }
  build_adjacency(static_cast<std::size_t>(nc), pairs, c);
  return c;
}

} // namespace

std::vector<Prolongation> make_coarsened_prolongations(const coupler::CouplingMesh& mesh,
                                                       const DarcySystem& system,
                                                       std::size_t max_coarse) {
  std::vector<Prolongation> out; // finest first while building, reversed at the end
  NodeLevel level = finest_level(mesh);
  // dof[i]: free dof of level node i, -1 if constrained (the finest level: the system's).
  std::vector<std::int32_t> dof(level.size());
  std::size_t n_free = 0;
  for (std::size_t i = 0; i < dof.size(); ++i) {
    dof[i] = system.free_index(i);
    n_free += dof[i] >= 0 ? 1 : 0;
  }
  std::vector<Interpolation> interp;
  while (n_free > max_coarse && out.size() < 30) {
    NodeLevel coarse = coarsen(level, interp);
    if (coarse.size() > 0.8 * static_cast<double>(level.size())) {
      break; // stalled: the coarsest level is factorised instead
    }
    // Coarse dofs: the free coarse nodes in the order of their own fine dofs.
    std::vector<std::pair<std::int32_t, std::int32_t>> copies; // (fine dof, coarse node)
    for (std::size_t i = 0; i < level.size(); ++i) {
      const Interpolation& w = interp[i];
      if (w.from[1] < 0 && w.weight[0] == 1.0 && dof[i] >= 0 &&
          coarse.orig[static_cast<std::size_t>(w.from[0])] == level.orig[i]) {
        copies.emplace_back(dof[i], w.from[0]);
      }
    }
    std::sort(copies.begin(), copies.end());
    std::vector<std::int32_t> coarse_dof(coarse.size(), -1);
    for (std::size_t k = 0; k < copies.size(); ++k) {
      coarse_dof[static_cast<std::size_t>(copies[k].second)] = static_cast<std::int32_t>(k);
    }
    Prolongation p;
    p.width = 3;
    p.n_coarse = copies.size();
    p.from.assign(3 * n_free, -1);
    p.weight.assign(3 * n_free, 0.0);
    for (std::size_t i = 0; i < level.size(); ++i) {
      if (dof[i] < 0) {
        continue;
      }
      const auto r = static_cast<std::size_t>(dof[i]);
      for (int k = 0; k < 3; ++k) {
        const std::int32_t c = interp[i].from[k];
        if (c >= 0 && coarse_dof[static_cast<std::size_t>(c)] >= 0) {
          p.from[3 * r + k] = coarse_dof[static_cast<std::size_t>(c)];
          // Rounded to single precision here, so the Galerkin product and the V-cycle's
          // transfers (float weights) use the same P.
          p.weight[3 * r + k] = static_cast<double>(static_cast<float>(interp[i].weight[k]));
        }
      }
    }
    out.push_back(std::move(p));
    n_free = copies.size();
    dof = std::move(coarse_dof);
    level = std::move(coarse);
  }
  std::reverse(out.begin(), out.end());
  return out;
}

} // namespace flow
