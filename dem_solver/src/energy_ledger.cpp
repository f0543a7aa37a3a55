#include "dem/energy_ledger.hpp"

#include <algorithm>
#include <cmath>

namespace dem {

double EnergyLedger::scale() const {
  // The sources only: an unstable run grows total() itself, which must not excuse it.
  return std::max(initial + std::abs(external_work) + dissipated(), 1e-30);
}

} // namespace dem
