#include "dem/particles.hpp"

#include <algorithm>
#include <numbers>

namespace dem {

void Particles::add_disc(std::int64_t pid, double px, double py, double r, double density,
                         double thickness, double pvx, double pvy, double pomega) {
  const double m = density * std::numbers::pi * r * r * thickness;
  const double inertia = 0.5 * m * r * r;
  id.push_back(pid);
  shape.push_back(ShapeKind::Disc);
  x.push_back(px);
  y.push_back(py);
  vx.push_back(pvx);
  vy.push_back(pvy);
  theta.push_back(0.0);
  omega.push_back(pomega);
  fx.push_back(0.0);
  fy.push_back(0.0);
  torque.push_back(0.0);
  radius.push_back(r);
  mass.push_back(m);
  // A non-positive mass is caught by System::setup with the particle's id; keep it finite here.
  inv_mass.push_back(m > 0.0 ? 1.0 / m : 0.0);
  inv_inertia.push_back(inertia > 0.0 ? 1.0 / inertia : 0.0);
  if (!fx_ext.empty()) {
    fx_ext.push_back(0.0);
    fy_ext.push_back(0.0);
  }
}

namespace {
template <class T>
void apply(std::vector<T>& v, const std::vector<std::uint32_t>& perm, std::vector<T>& tmp) {
  tmp.resize(v.size());
  for (std::size_t k = 0; k < perm.size(); ++k) {
    tmp[k] = v[perm[k]];
  }
  v.swap(tmp);
}
} // namespace

void Particles::permute(const std::vector<std::uint32_t>& perm, std::vector<double>& scratch) {
  std::vector<std::vector<double>*> arrays;
  for (auto* v : {&x, &y, &vx, &vy, &theta, &omega, &fx, &fy, &torque, &radius, &mass, &inv_mass,
                  &inv_inertia, &fx_ext, &fy_ext}) {
    if (!v->empty()) {
      arrays.push_back(v);
    }
  }
  // One task per array (and id, shape): inside a parallel region (the list build runs in the
  // step's `single`) the team's other threads take some; each thread permutes through its own
  // scratch, kept for the next build. Small sets run on the calling thread.
  const std::size_t n_tasks = arrays.size() + 2;
  const bool parallel = perm.size() >= 16384;
#pragma omp taskloop grainsize(1) default(shared) if (parallel)
  for (std::size_t a = 0; a < n_tasks; ++a) {
    if (a < arrays.size()) {
      if (!parallel) {
        apply(*arrays[a], perm, scratch);
      } else {
        thread_local std::vector<double> tmp;
        apply(*arrays[a], perm, tmp);
      }
    } else if (a == arrays.size()) {
      std::vector<std::int64_t> tmp_id;
      apply(id, perm, tmp_id);
    } else {
      std::vector<ShapeKind> tmp_shape;
      apply(shape, perm, tmp_shape);
    }
  }
}

void Particles::remove(const std::vector<char>& gone) {
  // Kept indices in order, then the same permutation as a re-sort, then truncation.
  std::vector<std::uint32_t> keep;
  for (std::size_t k = 0; k < size(); ++k) {
    if (!gone[k]) {
      keep.push_back(static_cast<std::uint32_t>(k));
    }
  }
  for (std::size_t k = 0; k < size(); ++k) {
    if (gone[k]) {
      keep.push_back(static_cast<std::uint32_t>(k));
    }
  }
  const auto n = static_cast<std::size_t>(std::count(gone.begin(), gone.end(), 0));
  std::vector<double> scratch;
  permute(keep, scratch);
  for (auto* v : {&x, &y, &vx, &vy, &theta, &omega, &fx, &fy, &torque, &radius, &mass, &inv_mass,
                  &inv_inertia, &fx_ext, &fy_ext}) {
    if (!v->empty()) {
      v->resize(n);
    }
  }
  id.resize(n);
  shape.resize(n);
}

std::size_t Particles::bytes() const {
  std::size_t b = id.capacity() * sizeof(std::int64_t) + shape.capacity() * sizeof(ShapeKind) +
                  polygons.capacity() * sizeof(Polygon) +
                  (polygon_of_id.capacity() + group_of_id.capacity()) * sizeof(std::int32_t);
  for (const auto* v : {&x, &y, &vx, &vy, &theta, &omega, &fx, &fy, &torque, &radius, &mass,
                        &inv_mass, &inv_inertia, &fx_ext, &fy_ext}) {
    b += v->capacity() * sizeof(double);
  }
  return b;
}

std::vector<std::size_t> Particles::index_of_ids() const {
  std::int64_t max_id = 0;
  for (auto i : id) {
    max_id = std::max(max_id, i);
  }
  std::vector<std::size_t> index(static_cast<std::size_t>(max_id) + 1, size());
  for (std::size_t k = 0; k < size(); ++k) {
    index[static_cast<std::size_t>(id[k])] = k;
  }
  return index;
}

std::int64_t Particles::next_id() const {
  std::int64_t next = 0;
  for (auto i : id) {
    next = std::max(next, i + 1);
  }
  return next;
}

} // namespace dem
