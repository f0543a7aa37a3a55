#include "dem/particles.hpp"

#include <stdexcept>
#include <string>

namespace dem {

void Particles::add_polygon(std::int64_t pid, std::size_t shape_index, double px, double py,
                            double angle, double density, double thickness, double pvx, double pvy,
                            double pomega) {
  if (shape_index >= polygons.size()) {
    throw std::invalid_argument("particle id " + std::to_string(pid) + ": polygon shape " +
                                std::to_string(shape_index) + " does not exist (" +
                                std::to_string(polygons.size()) + " shapes)");
  }
  if (pid < 0) {
    throw std::invalid_argument("particle id " + std::to_string(pid) + ": ids must be >= 0");
  }
  const Polygon& shape_k = polygons[shape_index];
  // Per unit thickness the inertia is the polygon's own second moment, not the disc formula.
  const double m = density * shape_k.area * thickness;
  const double inertia = density * thickness * shape_k.second_moment;
  const auto key = static_cast<std::size_t>(pid);
  if (polygon_of_id.size() <= key) {
    polygon_of_id.resize(key + 1, -1);
  }
  polygon_of_id[key] = static_cast<std::int32_t>(shape_index);
  id.push_back(pid);
  shape.push_back(ShapeKind::Polygon);
  x.push_back(px);
  y.push_back(py);
  vx.push_back(pvx);
  vy.push_back(pvy);
  theta.push_back(angle);
  omega.push_back(pomega);
  fx.push_back(0.0);
  fy.push_back(0.0);
  torque.push_back(0.0);
  radius.push_back(shape_k.bounding_radius);
  mass.push_back(m);
  inv_mass.push_back(m > 0.0 ? 1.0 / m : 0.0);
  inv_inertia.push_back(inertia > 0.0 ? 1.0 / inertia : 0.0);
  if (!fx_ext.empty()) {
    fx_ext.push_back(0.0);
    fy_ext.push_back(0.0);
  }
}

} // namespace dem
