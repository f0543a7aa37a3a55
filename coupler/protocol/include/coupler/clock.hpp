#pragma once
/// The one clock every component times itself with: the steady clock (CLOCK_MONOTONIC on
/// Linux, one clock for every process of a host, so cosim can compare participants' stamps).

#include <chrono>

namespace coupler {

using Clock = std::chrono::steady_clock;

/// s since t0.
inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// A time of the steady clock as seconds since its epoch (the timing stamps of the protocol).
inline double clock_seconds(Clock::time_point t) {
  return std::chrono::duration<double>(t.time_since_epoch()).count();
}
/// Now, as clock_seconds(t).
inline double clock_seconds() {
  return clock_seconds(Clock::now());
}

} // namespace coupler
