#pragma once
/// The progress line cosim redraws in place on a terminal:
///   window 17/100  t = 0.017 s  41.3 windows/s  ETA 2 s
/// Off when stderr is not a terminal, so logs and CI output hold only the per-window lines.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace coupler::cosim {

class Progress {
public:
  /// `enabled` false: every call does nothing. `out` is where the line is drawn. `unit` names
  /// what is counted: "window", or "step" when the DEM chooses the windows (exchange_every =
  /// "auto") and the run's length is known in steps only.
  Progress(bool enabled, std::int64_t n_windows, std::FILE* out = stderr,
           std::string unit = "window");
  /// True when stderr is a terminal (the default for `enabled`).
  static bool stderr_is_terminal();

  /// `completed` windows (or steps) are done at simulated time t (s).
  void update(std::int64_t completed, double time);
  /// Removes the line so that another line can be printed; the next update() redraws it.
  void clear();
  bool enabled() const { return enabled_; }

  /// The text of the line, for a given rate (windows/s, <= 0: unknown): exposed for tests.
  static std::string format(std::int64_t completed, std::int64_t n_windows, double time,
                            double rate, const std::string& unit = "window");

private:
  bool enabled_;
  std::int64_t n_windows_;
  std::FILE* out_;
  std::string unit_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_;
};

} // namespace coupler::cosim
