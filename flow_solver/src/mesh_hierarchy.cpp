#include "flow/mesh_hierarchy.hpp"

#include "flow/mesh_builder.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace flow {
namespace {

std::uint64_t edge_key(std::int32_t a, std::int32_t b) {
  const auto lo = static_cast<std::uint64_t>(std::min(a, b));
  const auto hi = static_cast<std::uint64_t>(std::max(a, b));
  return (lo << 32) | hi;
}

} // namespace

coupler::CouplingMesh refine_uniformly(const coupler::CouplingMesh& coarse,
                                       const std::vector<BoundaryCircle>& circles,
                                       std::vector<std::int32_t>& parents) {
  const std::size_t nc = coarse.n_nodes(), nt = coarse.n_triangles();
  // 1. Unique edges: sort (edge, triangle corner) pairs, so no search is needed afterwards.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> corner(3 * nt);
  for (std::size_t e = 0; e < nt; ++e) {
    const std::int32_t* t = &coarse.triangles[3 * e];
    for (int k = 0; k < 3; ++k) {
      // Corner k of triangle e stands for its edge (t[k], t[k+1]).
      corner[3 * e + k] = {edge_key(t[k], t[(k + 1) % 3]), static_cast<std::uint32_t>(3 * e + k)};
    }
  }
  std::sort(corner.begin(), corner.end());
  std::vector<std::int32_t> edge_of(3 * nt);
  std::vector<std::uint64_t> edges;
  edges.reserve(3 * nt / 2 + nc);
  for (const auto& [key, c] : corner) {
    if (edges.empty() || edges.back() != key) {
      edges.push_back(key);
    }
    edge_of[c] = static_cast<std::int32_t>(edges.size() - 1);
  }
  corner.clear();
  corner.shrink_to_fit();
  const std::size_t n_raw = nc + edges.size();

  // 2. Raw fine nodes: the coarse nodes, then one midpoint per edge (on its circle if the edge
  //    is a boundary edge of a circular tag).
  std::vector<double> xy(2 * n_raw);
  std::vector<std::int32_t> raw_parents(2 * n_raw);
  std::copy(coarse.xy.begin(), coarse.xy.end(), xy.begin());
  for (std::size_t i = 0; i < nc; ++i) {
    raw_parents[2 * i] = raw_parents[2 * i + 1] = static_cast<std::int32_t>(i);
  }
  for (std::size_t k = 0; k < edges.size(); ++k) {
    const auto a = static_cast<std::int32_t>(edges[k] >> 32);
    const auto b = static_cast<std::int32_t>(edges[k] & 0xffffffffu);
    const std::size_t m = nc + k;
    xy[2 * m] = 0.5 * (coarse.xy[2 * a] + coarse.xy[2 * b]);
    xy[2 * m + 1] = 0.5 * (coarse.xy[2 * a + 1] + coarse.xy[2 * b + 1]);
    raw_parents[2 * m] = a;
    raw_parents[2 * m + 1] = b;
  }
  auto edge_index = [&](std::int32_t a, std::int32_t b) {
    const auto it = std::lower_bound(edges.begin(), edges.end(), edge_key(a, b));
    return static_cast<std::int32_t>(it - edges.begin());
  };
  std::vector<std::int32_t> raw_boundary;
  raw_boundary.reserve(2 * coarse.boundary_edges.size());
  for (std::size_t k = 0; k < coarse.edge_tags.size(); ++k) {
    const std::int32_t a = coarse.boundary_edges[2 * k], b = coarse.boundary_edges[2 * k + 1];
    const auto m = static_cast<std::int32_t>(nc) + edge_index(a, b);
    const std::string& tag = coarse.tag_names[static_cast<std::size_t>(coarse.edge_tags[k])];
    for (const BoundaryCircle& c : circles) {
      if (c.tag != tag) {
        continue;
      }
      const double dx = xy[2 * m] - c.cx, dy = xy[2 * m + 1] - c.cy;
      const double r = std::hypot(dx, dy);
      if (r > 0.0) {
        xy[2 * m] = c.cx + c.radius * dx / r;
        xy[2 * m + 1] = c.cy + c.radius * dy / r;
      }
    }
    raw_boundary.insert(raw_boundary.end(), {a, m, m, b});
  }

  // 3. Four children per triangle, corners first then the middle one, all counter-clockwise.
  std::vector<std::int32_t> raw_tri(12 * nt);
  for (std::size_t e = 0; e < nt; ++e) {
    const std::int32_t* t = &coarse.triangles[3 * e];
    const auto m01 = static_cast<std::int32_t>(nc) + edge_of[3 * e];
    const auto m12 = static_cast<std::int32_t>(nc) + edge_of[3 * e + 1];
    const auto m20 = static_cast<std::int32_t>(nc) + edge_of[3 * e + 2];
    const std::int32_t children[12] = {t[0], m01, m20,  m01, t[1], m12,
                                       m20,  m12, t[2], m01, m12,  m20};
    std::copy(children, children + 12, &raw_tri[12 * e]);
  }

  // 4. Number the nodes as a .msh reader meets them in the triangles.
  std::vector<std::int32_t> number(n_raw, -1);
  std::int32_t next = 0;
  for (std::int32_t& v : raw_tri) {
    if (number[v] < 0) {
      number[v] = next++;
    }
    v = number[v];
  }
  coupler::CouplingMesh fine;
  fine.xy.resize(2 * n_raw);
  parents.assign(2 * n_raw, 0);
  for (std::size_t i = 0; i < n_raw; ++i) {
    const auto j = static_cast<std::size_t>(number[i]);
    fine.xy[2 * j] = xy[2 * i];
    fine.xy[2 * j + 1] = xy[2 * i + 1];
    parents[2 * j] = raw_parents[2 * i];
    parents[2 * j + 1] = raw_parents[2 * i + 1];
  }
  fine.triangles = std::move(raw_tri);
  fine.tag_names = coarse.tag_names;
  // Boundary edges grouped by tag (stable), the order a .msh reader returns them in.
  std::vector<std::size_t> order(2 * coarse.edge_tags.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return coarse.edge_tags[x / 2] < coarse.edge_tags[y / 2];
  });
  for (std::size_t k : order) {
    fine.boundary_edges.push_back(number[raw_boundary[2 * k]]);
    fine.boundary_edges.push_back(number[raw_boundary[2 * k + 1]]);
    fine.edge_tags.push_back(coarse.edge_tags[k / 2]);
  }
  return fine;
}

MeshHierarchy make_hierarchy(coupler::CouplingMesh coarse, int refinements,
                             const std::vector<BoundaryCircle>& circles) {
  MeshHierarchy h;
  h.levels.push_back(std::move(coarse));
  h.parents.emplace_back();
  for (int l = 0; l < refinements; ++l) {
    std::vector<std::int32_t> parents;
    coupler::CouplingMesh fine = refine_uniformly(h.levels.back(), circles, parents);
    h.levels.push_back(std::move(fine));
    h.parents.push_back(std::move(parents));
  }
  return h;
}

std::vector<Prolongation> make_prolongations(const MeshHierarchy& h, const DarcySystem& system) {
  const int n_levels = static_cast<int>(h.levels.size());
  std::vector<Prolongation> out(static_cast<std::size_t>(std::max(0, n_levels - 1)));
  // dof[i]: free dof of node i on the current (finer) level, -1 if constrained.
  std::vector<std::int32_t> dof(system.n_nodes());
  for (std::size_t i = 0; i < dof.size(); ++i) {
    dof[i] = system.free_index(i);
  }
  for (int l = n_levels - 1; l >= 1; --l) {
    const auto& parents = h.parents[static_cast<std::size_t>(l)];
    const std::size_t n_coarse_nodes = h.levels[static_cast<std::size_t>(l - 1)].n_nodes();
    // Coarse node -> fine dof of its copy, then coarse dofs in that order.
    std::vector<std::pair<std::int32_t, std::int32_t>> copies; // (fine dof, coarse node)
    copies.reserve(n_coarse_nodes);
    for (std::size_t i = 0; i < dof.size(); ++i) {
      if (parents[2 * i] == parents[2 * i + 1] && dof[i] >= 0) {
        copies.emplace_back(dof[i], parents[2 * i]);
      }
    }
    std::sort(copies.begin(), copies.end());
    std::vector<std::int32_t> coarse_dof(n_coarse_nodes, -1);
    for (std::size_t k = 0; k < copies.size(); ++k) {
      coarse_dof[static_cast<std::size_t>(copies[k].second)] = static_cast<std::int32_t>(k);
    }
    Prolongation& p = out[static_cast<std::size_t>(l - 1)];
    p.width = 2;
    p.n_coarse = copies.size();
    std::size_t n_fine = 0;
    for (std::int32_t d : dof) {
      n_fine += d >= 0 ? 1 : 0;
    }
    p.from.assign(2 * n_fine, -1);
    p.weight.assign(2 * n_fine, 0.0);
    for (std::size_t i = 0; i < dof.size(); ++i) {
      if (dof[i] < 0) {
        continue;
      }
      const auto r = static_cast<std::size_t>(dof[i]);
      const std::int32_t a = parents[2 * i], b = parents[2 * i + 1];
      if (a == b) {
        p.from[2 * r] = coarse_dof[static_cast<std::size_t>(a)];
        p.weight[2 * r] = 1.0;
      } else {
        p.from[2 * r] = coarse_dof[static_cast<std::size_t>(a)];
        p.from[2 * r + 1] = coarse_dof[static_cast<std::size_t>(b)];
        p.weight[2 * r] = p.from[2 * r] >= 0 ? 0.5 : 0.0;
        p.weight[2 * r + 1] = p.from[2 * r + 1] >= 0 ? 0.5 : 0.0;
      }
    }
    dof = std::move(coarse_dof);
  }
  return out;
}

} // namespace flow
