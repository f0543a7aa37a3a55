#pragma once
/// The length of each exchange window (docs/COUPLING.md "Exchange interval").
///
/// A fixed `coupling.exchange_every = n` gives every window n DEM steps. `"auto"` lets the scene
/// choose: after each window the DEM measures how far the grains moved in it (the largest
/// displacement, against the smallest triangle's size h) and how much the fluid force changed
/// at the exchange that ended it (sum over the grains of |F_new - F_old| over the larger of
/// the two sums of |F|); the next window is as long as keeps both within their tolerances at
/// the rate just seen, at most twice the last one and between `min` and `max` steps. The
/// schedule depends on the run's state only, so a rerun chooses the same windows.

#include <cstdint>
#include <vector>

namespace dem::coupling {

struct AutoInterval {
  std::int64_t steps = 0; ///< DEM steps of the whole run
  std::int64_t min = 1, max = 1000;
  double displacement = 0.05; ///< largest grain displacement per window / h
  double force = 0.05;        ///< largest relative change of the fluid force per exchange
};

class ExchangeInterval {
public:
  /// Every window `every` steps, `windows` of them.
  static ExchangeInterval fixed(std::int64_t every, std::int64_t windows);
  /// Chosen by the scene; `h` (m) the smallest triangle's size (the side of the equilateral
  /// triangle of its area).
  static ExchangeInterval automatic(const AutoInterval& a, double h);

  /// A step at which a window must end (auto): where a load known in advance starts or stops
  /// changing (the fluid's pressure ramp), which no measure of the last window can foresee.
  void add_boundary(std::int64_t step);

  bool is_auto() const { return auto_; }
  std::int64_t total_steps() const { return total_; }
  /// The length of the window starting after `done` steps; never past the run's end, and the
  /// last window is not left shorter than `min` (it is merged into the one before).
  std::int64_t next(std::int64_t done) const;
  /// What the window of `steps` steps did: the largest grain displacement (m) and the force's
  /// relative change at its exchange (< 0: not measured, e.g. the first force).
  void observe(std::int64_t steps, double max_displacement, double force_change);

private:
  bool auto_ = false;
  AutoInterval a_;
  double h_ = 0.0;
  std::int64_t total_ = 0, fixed_ = 0;
  std::int64_t planned_ = 0;             ///< the next window's length, from the last observation
  std::vector<std::int64_t> boundaries_; ///< sorted steps a window must end at
};

} // namespace dem::coupling
