#include "dem/coupling/mesh_locator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <unordered_map>

namespace dem::coupling {

namespace {

// Squared distance from (px, py) to the segment a -> b.
double segment_distance2(double px, double py, double ax, double ay, double bx, double by) {
  const double ex = bx - ax, ey = by - ay;
  const double l2 = ex * ex + ey * ey;
  double t = l2 > 0.0 ? ((px - ax) * ex + (py - ay) * ey) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double dx = ax + t * ex - px, dy = ay + t * ey - py;
  return dx * dx + dy * dy;
}

} // namespace

MeshLocator::MeshLocator(const coupler::CouplingMesh& mesh) : mesh_(mesh) {
  const std::size_t nt = mesh.n_triangles();
  tri_xy_.resize(6 * nt);
  double xmin = std::numeric_limits<double>::infinity(), ymin = xmin;
  double xmax = -xmin, ymax = -xmin;
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      const auto v = static_cast<std::size_t>(mesh.triangles[3 * t + k]);
      tri_xy_[6 * t + 2 * k] = mesh.xy[2 * v];
      tri_xy_[6 * t + 2 * k + 1] = mesh.xy[2 * v + 1];
      xmin = std::min(xmin, mesh.xy[2 * v]), xmax = std::max(xmax, mesh.xy[2 * v]);
      ymin = std::min(ymin, mesh.xy[2 * v + 1]), ymax = std::max(ymax, mesh.xy[2 * v + 1]);
    }
  }
  edge_lines_.resize(9 * nt);
  edge_angles_.resize(3 * nt);
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      const double* v = &tri_xy_[6 * t];
      const int j = (k + 1) % 3;
      const double ex = v[2 * j] - v[2 * k], ey = v[2 * j + 1] - v[2 * k + 1];
      const double len = std::hypot(ex, ey);
      // Counter-clockwise: the inside is to the left of each edge, normal (-ey, ex) / len.
      const double nx = -ey / len, ny = ex / len;
      edge_lines_[9 * t + 3 * k] = nx;
      edge_lines_[9 * t + 3 * k + 1] = ny;
      edge_lines_[9 * t + 3 * k + 2] = -(nx * v[2 * k] + ny * v[2 * k + 1]);
      edge_angles_[3 * t + k] = std::atan2(ny, nx);
    }
  }
  // Edge adjacency: the two triangles of an interior edge meet it as (a, b) and (b, a).
  neighbours_.assign(3 * nt, -1);
  {
    std::unordered_map<std::uint64_t, std::int32_t> open;
    open.reserve(3 * nt);
    for (std::size_t t = 0; t < nt; ++t) {
      for (int k = 0; k < 3; ++k) {
        const auto a = static_cast<std::uint32_t>(mesh.triangles[3 * t + k]);
        const auto b = static_cast<std::uint32_t>(mesh.triangles[3 * t + (k + 1) % 3]);
        const auto twin = open.find((std::uint64_t{b} << 32) | a);
        if (twin != open.end()) {
          const auto u = static_cast<std::size_t>(twin->second);
          neighbours_[3 * t + k] = static_cast<std::int32_t>(u / 3);
          neighbours_[u] = static_cast<std::int32_t>(t);
          open.erase(twin);
        } else {
          open.emplace((std::uint64_t{a} << 32) | b, static_cast<std::int32_t>(3 * t + k));
        }
      }
    }
  }
  build_fans();
  if (nt == 0) {
    start_.assign(2, 0);
    return;
  }
  const double w = std::max(xmax - xmin, 1e-300), h = std::max(ymax - ymin, 1e-300);
  // About one bucket per triangle, square buckets.
  const double side = std::sqrt(w * h / static_cast<double>(nt));
  nx_ = std::clamp(static_cast<int>(std::ceil(w / side)), 1, 1 << 14);
  ny_ = std::clamp(static_cast<int>(std::ceil(h / side)), 1, 1 << 14);
  x0_ = xmin, y0_ = ymin;
  bw_ = w / nx_, bh_ = h / ny_;
  const std::size_t nb = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
  std::vector<std::uint32_t> count(nb + 1, 0);
  auto range = [&](std::size_t t, int& i0, int& i1, int& j0, int& j1) {
    const double* v = &tri_xy_[6 * t];
    const double bx0 = std::min({v[0], v[2], v[4]}), bx1 = std::max({v[0], v[2], v[4]});
    const double by0 = std::min({v[1], v[3], v[5]}), by1 = std::max({v[1], v[3], v[5]});
    i0 = std::clamp(static_cast<int>(std::floor((bx0 - x0_) / bw_)), 0, nx_ - 1);
    i1 = std::clamp(static_cast<int>(std::floor((bx1 - x0_) / bw_)), 0, nx_ - 1);
    j0 = std::clamp(static_cast<int>(std::floor((by0 - y0_) / bh_)), 0, ny_ - 1);
    j1 = std::clamp(static_cast<int>(std::floor((by1 - y0_) / bh_)), 0, ny_ - 1);
  };
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t t = 0; t < nt; ++t) {
      int i0, i1, j0, j1;
      range(t, i0, i1, j0, j1);
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          const std::size_t b = static_cast<std::size_t>(j) * nx_ + i;
          if (pass == 0) {
            ++count[b + 1];
          } else {
            items_[count[b]++] = static_cast<std::int32_t>(t);
          }
        }
      }
    }
    if (pass == 0) {
      for (std::size_t b = 0; b < nb; ++b) {
        count[b + 1] += count[b];
      }
      start_ = count;
      items_.resize(count[nb]);
    }
  }
}

void MeshLocator::build_fans() {
  const std::size_t nt = mesh_.n_triangles(), nn = mesh_.xy.size() / 2;
  // One incident (triangle, slot) per node, then the fan walked counter-clockwise from it: in
  // the triangle (v, a, b) the angle at v turns from v -> a to v -> b, and the next triangle
  // round v is the one across the edge b -> v.
  std::vector<std::int64_t> any(nn, -1);
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      any[static_cast<std::size_t>(mesh_.triangles[3 * t + k])] =
          static_cast<std::int64_t>(3 * t + k);
    }
  }
  fan_start_.assign(nn + 1, 0);
  for (std::size_t v = 0; v < nn; ++v) {
    fan_start_[v] = static_cast<std::uint32_t>(fan_tri_.size());
    if (any[v] < 0) {
      continue;
    }
    const auto t0 = static_cast<std::int32_t>(any[v] / 3);
    const int k0 = static_cast<int>(any[v] % 3);
    std::int32_t t = t0;
    int k = k0;
    const std::size_t first = fan_tri_.size();
    bool closed = false;
    for (std::size_t step = 0; step <= nt; ++step) {
      fan_tri_.push_back(t);
      fan_slot_.push_back(static_cast<std::uint8_t>(k));
      const std::int32_t next = neighbour(t, (k + 2) % 3); // across b -> v
      if (next < 0) {
        break;
      }
      int kn = 0;
      while (kn < 3 && mesh_.triangles[3 * static_cast<std::size_t>(next) + kn] !=
                           static_cast<std::int32_t>(v)) {
        ++kn;
      }
      if (kn == 3) {
        break; // not a manifold fan
      }
      t = next;
      k = kn;
      if (t == t0) {
        closed = k == k0;
        break;
      }
    }
    if (!closed) { // a boundary node (or a fan that does not close): no fan
      fan_tri_.resize(first);
      fan_slot_.resize(first);
      continue;
    }
    double total = 0.0;
    for (std::size_t i = first; i < fan_tri_.size(); ++i) {
      const std::int32_t ft = fan_tri_[i];
      const int fk = fan_slot_[i];
      const double ox = vx(ft, fk), oy = vy(ft, fk);
      const double ax = vx(ft, (fk + 1) % 3) - ox, ay = vy(ft, (fk + 1) % 3) - oy;
      const double bx = vx(ft, (fk + 2) % 3) - ox, by = vy(ft, (fk + 2) % 3) - oy;
      const double la = std::hypot(ax, ay);
      fan_ray_.push_back(ax / la);
      fan_ray_.push_back(ay / la);
      fan_angle_.push_back(std::atan2(ax * by - ay * bx, ax * bx + ay * by));
      total += fan_angle_.back();
    }
    // The angles round an interior node make a whole turn; a folded fan (an inverted triangle)
    // does not, and gets no fan.
    if (!(std::abs(total - 2.0 * std::numbers::pi) < 1e-9)) {
      fan_tri_.resize(first);
      fan_slot_.resize(first);
      fan_ray_.resize(2 * first);
      fan_angle_.resize(first);
    }
  }
  fan_start_[nn] = static_cast<std::uint32_t>(fan_tri_.size());
}

std::int32_t MeshLocator::locate(double x, double y) const {
  if (items_.empty() || !(x >= x0_ && x <= x0_ + nx_ * bw_ && y >= y0_ && y <= y0_ + ny_ * bh_)) {
    return -1;
  }
  const int i = std::clamp(static_cast<int>((x - x0_) / bw_), 0, nx_ - 1);
  const int j = std::clamp(static_cast<int>((y - y0_) / bh_), 0, ny_ - 1);
  const std::size_t b = static_cast<std::size_t>(j) * nx_ + i;
  for (std::uint32_t k = start_[b]; k < start_[b + 1]; ++k) {
    const std::int32_t t = items_[k];
    const double* v = &tri_xy_[6 * static_cast<std::size_t>(t)];
    // Barycentric signs (the triangles are counter-clockwise).
    const double d1 = (v[2] - v[0]) * (y - v[1]) - (v[3] - v[1]) * (x - v[0]);
    const double d2 = (v[4] - v[2]) * (y - v[3]) - (v[5] - v[3]) * (x - v[2]);
    const double d3 = (v[0] - v[4]) * (y - v[5]) - (v[1] - v[5]) * (x - v[4]);
    if (d1 >= 0.0 && d2 >= 0.0 && d3 >= 0.0) {
      return t;
    }
  }
  return -1;
}

std::int32_t MeshLocator::locate_from(std::int32_t hint, double x, double y) const {
  std::int32_t t = hint;
  for (int step = 0; t >= 0 && step < 8; ++step) {
    const double* line = edge_lines(t);
    int worst = -1;
    double d_worst = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double d = line[3 * k] * x + line[3 * k + 1] * y + line[3 * k + 2];
      if (d < d_worst) {
        d_worst = d, worst = k;
      }
    }
    if (worst < 0) {
      return t;
    }
    t = neighbour(t, worst);
  }
  return locate(x, y);
}

void MeshLocator::candidates_in_box(double x0, double y0, double x1, double y1,
                                    std::vector<std::int32_t>& out) const {
  out.clear();
  if (items_.empty() || x1 < x0_ || y1 < y0_ || x0 > x0_ + nx_ * bw_ || y0 > y0_ + ny_ * bh_) {
    return;
  }
  const int i0 = std::clamp(static_cast<int>(std::floor((x0 - x0_) / bw_)), 0, nx_ - 1);
  const int i1 = std::clamp(static_cast<int>(std::floor((x1 - x0_) / bw_)), 0, nx_ - 1);
  const int j0 = std::clamp(static_cast<int>(std::floor((y0 - y0_) / bh_)), 0, ny_ - 1);
  const int j1 = std::clamp(static_cast<int>(std::floor((y1 - y0_) / bh_)), 0, ny_ - 1);
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const std::size_t b = static_cast<std::size_t>(j) * nx_ + i;
      for (std::uint32_t k = start_[b]; k < start_[b + 1]; ++k) {
        const std::int32_t t = items_[k];
        // A box spans a few buckets, so the list is short: a search keeps the query free of
        // shared state (the map runs it from several threads) and the first-seen order.
        if (std::find(out.begin(), out.end(), t) != out.end()) {
          continue;
        }
        const double* v = &tri_xy_[6 * static_cast<std::size_t>(t)];
        if (std::max({v[0], v[2], v[4]}) < x0 || std::min({v[0], v[2], v[4]}) > x1 ||
            std::max({v[1], v[3], v[5]}) < y0 || std::min({v[1], v[3], v[5]}) > y1) {
          continue;
        }
        out.push_back(t);
      }
    }
  }
}

void MeshLocator::triangles_overlapping_disc(double x, double y, double r,
                                             std::vector<std::int32_t>& out) const {
  candidates_in_box(x - r, y - r, x + r, y + r, out);
  const double r2 = r * r;
  std::size_t kept = 0;
  for (const std::int32_t t : out) {
    const double* v = &tri_xy_[6 * static_cast<std::size_t>(t)];
    const double d1 = (v[2] - v[0]) * (y - v[1]) - (v[3] - v[1]) * (x - v[0]);
    const double d2 = (v[4] - v[2]) * (y - v[3]) - (v[5] - v[3]) * (x - v[2]);
    const double d3 = (v[0] - v[4]) * (y - v[5]) - (v[1] - v[5]) * (x - v[4]);
    const bool inside = d1 >= 0.0 && d2 >= 0.0 && d3 >= 0.0;
    if (inside || segment_distance2(x, y, v[0], v[1], v[2], v[3]) < r2 ||
        segment_distance2(x, y, v[2], v[3], v[4], v[5]) < r2 ||
        segment_distance2(x, y, v[4], v[5], v[0], v[1]) < r2) {
      out[kept++] = t;
    }
  }
  out.resize(kept);
}

} // namespace dem::coupling
