#include "coupler/cosim/interval_guide.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace coupler::cosim {

namespace {

std::optional<double> scale(const Message& m, const std::string& key) {
  const std::string k = "scale." + key;
  if (!m.has(k)) {
    return std::nullopt;
  }
  try {
    const double v = m.get_f64(k);
    return std::isfinite(v) && v > 0.0 ? std::optional<double>(v) : std::nullopt;
  } catch (const std::exception&) {
    return std::nullopt; // a malformed figure is not the guide's to judge
  }
}

std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g s", s);
  return buf;
}

} // namespace

std::vector<std::string> IntervalGuide::porosity(const Message& m) {
  std::vector<std::string> out;
  if (!dt_) {
    dt_ = scale(m, "dt");
  }
  if (!dt_) {
    return out; // a DEM that reports no scales
  }
  const double dt = *dt_;
  if (!printed_) {
    printed_ = true;
    std::string line = "time scales: DEM dt = " + seconds(dt);
    if (const auto crit = scale(m, "dt_crit")) {
      char buf[48];
      std::snprintf(buf, sizeof buf, " (%.2f dt_crit = %s)", dt / *crit, seconds(*crit).c_str());
      line += buf;
    }
    line += every_ > 0 ? ", window = " + std::to_string(every_) +
                             " dt = " + seconds(static_cast<double>(every_) * dt)
                       : std::string(", windows chosen by the DEM (exchange_every = \"auto\")");
    if (const auto h = scale(m, "h_min")) {
      char buf[64];
      std::snprintf(buf, sizeof buf, ", smallest triangle h = %.3g m", *h);
      line += buf;
    }
    out.push_back(line);
  }
  const auto move = scale(m, "move_time");
  if (every_ > 0 && move && !warned_) {
    const double window = static_cast<double>(every_) * dt;
    if (window > kSafeRatio * *move) {
      warned_ = true;
      const auto safe = static_cast<long long>(std::floor(kSafeRatio * *move / dt));
      char buf[512];
      std::snprintf(buf, sizeof buf,
                    "warning: window %lld: the exchange window (%s) is %.2f x the time the "
                    "fastest grain needs to move %.2g h_min under the fluid force alone (%s); "
                    "bench/speed_vs_error lost the 1 %% accuracy of pressure and force from "
                    "0.87 x and the guide keeps below %.2g x: set coupling.exchange_every <= "
                    "%lld, or \"auto\"",
                    static_cast<long long>(m.window), seconds(window).c_str(), window / *move,
                    scale(m, "move_fraction").value_or(0.05), seconds(*move).c_str(), kSafeRatio,
                    std::max(1LL, safe));
      out.push_back(buf);
    }
  }
  return out;
}

std::vector<std::string> IntervalGuide::pressure(const Message& m) {
  std::vector<std::string> out;
  const auto domain = scale(m, "diffusion_time");
  if (printed_fluid_ || !domain) {
    return out;
  }
  printed_fluid_ = true;
  std::string line = "time scales: fluid diffusion over the domain " + seconds(*domain);
  if (const auto element = scale(m, "element_diffusion_time")) {
    line += ", over the smallest triangle " + seconds(*element);
  }
  if (dt_ && every_ > 0) {
    const double window = static_cast<double>(every_) * *dt_;
    char buf[160];
    std::snprintf(buf, sizeof buf, " (the window is %.3g x the domain's: %s)", window / *domain,
                  window > *domain ? "each exchange sees a nearly steady field"
                                   : "the transient is resolved");
    line += buf;
  }
  out.push_back(line);
  return out;
}

} // namespace coupler::cosim
