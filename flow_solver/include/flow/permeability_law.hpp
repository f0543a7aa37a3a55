#pragma once
/// Permeability from porosity, per triangle, with a floor and a cap so that phi -> 0 (a
/// triangle full of grains) and phi -> 1 (an empty one) stay solvable. How often each bound
/// bites is counted and reported.
///
/// Laws (the case names them in flow.permeability.law):
///  * "kozeny_carman": the paper's k = C e^3/(1+e) with e the void ratio phi/(1-phi); this is
///    the same function as Kozeny-Carman C phi^3/(1-phi)^2. phi = 1 gives k = infinity -> cap.
///  * "paper_literal": the paper's formula read literally with e = phi, k = C phi^3/(1+phi).
///  * "constant": k = value everywhere (the paper's runs; the flow is solved once).

#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace flow {

/// Bad porosity (non-finite, outside [0, 1]) or k <= 0: names the triangle and the value.
class PorosityError : public std::runtime_error {
public:
  PorosityError(std::size_t triangle, double value, const std::string& what)
      : std::runtime_error(what), triangle_(triangle), value_(value) {}
  std::size_t triangle() const { return triangle_; }
  double value() const { return value_; }

private:
  std::size_t triangle_;
  double value_;
};

enum class PermeabilityKind { KozenyCarman, PaperLiteral, Constant };

struct PermeabilityLaw {
  // [flow.permeability]: the defaults are the schema's (flow::schema_defaults().permeability).
  PermeabilityKind kind{};
  double coefficient{}; ///< m^2, C
  double value{};       ///< m^2, the constant law's k
  double floor{};       ///< m^2, lower bound on k (phi -> 0)
  double cap{};         ///< m^2, upper bound on k (phi -> 1)

  /// "kozeny_carman" | "paper_literal" | "constant"; throws std::invalid_argument otherwise.
  static PermeabilityKind kind_from_string(const std::string& name);
  static std::string to_string(PermeabilityKind kind);

  /// k before floor and cap, m^2 (may be 0 or +inf at the ends).
  double raw(double porosity) const;
};

/// What evaluate() did.
struct PermeabilityReport {
  std::size_t n_floored = 0;       ///< triangles where the floor bit
  std::size_t n_capped = 0;        ///< triangles where the cap bit
  double k_min = 0.0, k_max = 0.0; ///< m^2, after the bounds
};

/// k per triangle into `k` (resized). Throws PorosityError naming the first bad triangle.
PermeabilityReport evaluate(const PermeabilityLaw& law, std::span<const double> porosity,
                            std::vector<double>& k);

} // namespace flow
