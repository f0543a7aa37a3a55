#include "dem/coupling/exchange_interval.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dem::coupling {

ExchangeInterval ExchangeInterval::fixed(std::int64_t every, std::int64_t windows) {
  if (every < 1 || windows < 1) {
    throw std::invalid_argument(
        "ExchangeInterval: need exchange_every >= 1 and windows >= 1, got " +
        std::to_string(every) + " and " + std::to_string(windows));
  }
  ExchangeInterval e;
  e.fixed_ = every;
  e.total_ = every * windows;
  return e;
}

ExchangeInterval ExchangeInterval::automatic(const AutoInterval& a, double h) {
  if (a.steps < 1 || a.min < 1 || a.max < a.min || !(a.displacement > 0.0) || !(a.force > 0.0) ||
      !(h > 0.0)) {
    throw std::invalid_argument("ExchangeInterval: coupling.auto needs steps >= 1, 1 <= min <= "
                                "max, positive tolerances and a mesh size > 0");
  }
  ExchangeInterval e;
  e.auto_ = true;
  e.a_ = a;
  e.h_ = h;
  e.total_ = a.steps;
  e.planned_ = a.min; // start short: nothing has been seen yet
  return e;
}

void ExchangeInterval::add_boundary(std::int64_t step) {
  if (!auto_ || step <= 0 || step >= total_) {
    return;
  }
  boundaries_.insert(std::upper_bound(boundaries_.begin(), boundaries_.end(), step), step);
}

std::int64_t ExchangeInterval::next(std::int64_t done) const {
  const std::int64_t left = total_ - done;
  if (left <= 0) {
    return 0;
  }
  if (!auto_) {
    return std::min(fixed_, left);
  }
  std::int64_t m = std::min(planned_, left);
  const auto b = std::upper_bound(boundaries_.begin(), boundaries_.end(), done);
  if (b != boundaries_.end()) {
    m = std::min(m, *b - done);
  }
  // A remainder shorter than min after this window would be a window the tolerances did not
  // ask for: take it in this one if that stays within max, else leave min for the last.
  if (left - m > 0 && left - m < a_.min && (b == boundaries_.end() || *b >= total_)) {
    m = left <= a_.max ? left : left - a_.min;
  }
  return m;
}

void ExchangeInterval::observe(std::int64_t steps, double max_displacement, double force_change) {
  if (!auto_ || steps < 1) {
    return;
  }
  // The share of each tolerance the window used; the next is as long as keeps the larger at 1.
  double used = max_displacement / (a_.displacement * h_);
  if (force_change >= 0.0) {
    used = std::max(used, force_change / a_.force);
  }
  if (!std::isfinite(used)) { // a non-finite state: the blow-up guard reports it; stay short
    planned_ = a_.min;
    return;
  }
  const double scale = used > 0.5 ? 1.0 / used : 2.0; // at most doubling
  const double m = std::floor(static_cast<double>(steps) * scale);
  planned_ = std::clamp(static_cast<std::int64_t>(std::min(m, 9.0e18)), a_.min, a_.max);
}

} // namespace dem::coupling
