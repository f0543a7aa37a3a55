#include "coupler/cosim/progress.hpp"

#include <cmath>
#include <unistd.h>
#include <utility>

namespace coupler::cosim {

Progress::Progress(bool enabled, std::int64_t n_windows, std::FILE* out, std::string unit)
    : enabled_(enabled), n_windows_(n_windows), out_(out), unit_(std::move(unit)),
      start_(std::chrono::steady_clock::now()) {}

bool Progress::stderr_is_terminal() {
  return ::isatty(STDERR_FILENO) == 1;
}

namespace {

std::string duration_text(double seconds) {
  char buf[32];
  if (!std::isfinite(seconds)) {
    return "?";
  }
  const long s = std::lround(seconds);
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%ld s", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%ld min %02ld s", s / 60, s % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%ld h %02ld min", s / 3600, (s % 3600) / 60);
  }
  return buf;
}

} // namespace

std::string Progress::format(std::int64_t completed, std::int64_t n_windows, double time,
                             double rate, const std::string& unit) {
  char buf[200];
  const char* u = unit.c_str();
  if (rate > 0.0) {
    const double eta = static_cast<double>(n_windows - completed) / rate;
    std::snprintf(buf, sizeof buf, "%s %lld/%lld  t = %.6g s  %.1f %ss/s  ETA %s", u,
                  static_cast<long long>(completed), static_cast<long long>(n_windows), time, rate,
                  u, duration_text(eta).c_str());
  } else {
    std::snprintf(buf, sizeof buf, "%s %lld/%lld  t = %.6g s", u, static_cast<long long>(completed),
                  static_cast<long long>(n_windows), time);
  }
  return buf;
}

void Progress::update(std::int64_t completed, double time) {
  if (!enabled_) {
    return;
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0.0 ? static_cast<double>(completed) / elapsed : 0.0;
  // \r + erase-line redraws in place; the line never ends in \n while drawn.
  std::fprintf(out_, "\r\033[K%s", format(completed, n_windows_, time, rate, unit_).c_str());
  std::fflush(out_);
  drawn_ = true;
}

void Progress::clear() {
  if (!enabled_ || !drawn_) {
    return;
  }
  std::fprintf(out_, "\r\033[K");
  std::fflush(out_);
  drawn_ = false;
}

} // namespace coupler::cosim
