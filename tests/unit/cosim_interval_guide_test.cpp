// The coupling-interval guide (coupler/cosim/interval_guide.hpp): the time scales printed at
// the first POROSITY, one warning when the window outgrows the move time, none under "auto".

#include "coupler/cosim/interval_guide.hpp"

#include <gtest/gtest.h>

using coupler::Message;
using coupler::MessageType;
using coupler::cosim::IntervalGuide;

namespace {

Message porosity(std::int64_t k, double move_time) {
  Message m(MessageType::Porosity, "dem");
  m.window = k;
  m.set("scale.dt", 5.0e-7);
  m.set("scale.dt_crit", 2.5e-6);
  m.set("scale.h_min", 1.9e-3);
  m.set("scale.move_fraction", 0.05);
  if (move_time > 0.0) {
    m.set("scale.move_time", move_time);
  }
  return m;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) {
    s += l + "\n";
  }
  return s;
}

TEST(IntervalGuide, PrintsTheTimeScalesOnceAtTheStart) {
  IntervalGuide g(100);
  const std::string first = joined(g.porosity(porosity(0, 0.0)));
  EXPECT_NE(first.find("DEM dt = 5e-07 s (0.20 dt_crit = 2.5e-06 s)"), std::string::npos) << first;
  EXPECT_NE(first.find("window = 100 dt = 5e-05 s"), std::string::npos) << first;
  EXPECT_NE(first.find("smallest triangle h = 0.0019 m"), std::string::npos) << first;
  EXPECT_TRUE(g.porosity(porosity(1, 0.0)).empty());
}

TEST(IntervalGuide, WarnsOnceWhenTheWindowOutgrowsTheMoveTime) {
  const double dt = 5.0e-7;
  // A window of 100 dt = 5e-5 s: within kSafeRatio x a move time of 5e-5 / kSafeRatio.
  IntervalGuide g(100);
  g.porosity(porosity(0, 0.0));
  EXPECT_TRUE(g.porosity(porosity(1, 1.01 * 100 * dt / IntervalGuide::kSafeRatio)).empty());
  // The force grows: the move time falls below the window's / kSafeRatio.
  const double move = 0.5 * 100 * dt / IntervalGuide::kSafeRatio;
  const std::string w = joined(g.porosity(porosity(7, move)));
  EXPECT_NE(w.find("warning: window 7"), std::string::npos) << w;
  EXPECT_NE(w.find("coupling.exchange_every <= 50"), std::string::npos) << w;
  EXPECT_TRUE(g.porosity(porosity(8, move / 4)).empty()); // once
  // "auto" sizes its own windows: no warning.
  IntervalGuide a(0);
  EXPECT_NE(joined(a.porosity(porosity(0, move))).find("chosen by the DEM"), std::string::npos);
  EXPECT_TRUE(a.porosity(porosity(1, move / 100)).empty());
}

TEST(IntervalGuide, ReportsTheTransientFluidsDiffusionTimes) {
  IntervalGuide g(10);
  g.porosity(porosity(0, 0.0));
  Message p(MessageType::Pressure, "fluid");
  p.window = 0;
  EXPECT_TRUE(g.pressure(p).empty()); // the steady model has none
  p.set("scale.diffusion_time", 1.0e-3);
  p.set("scale.element_diffusion_time", 2.0e-6);
  const std::string s = joined(g.pressure(p));
  EXPECT_NE(s.find("over the domain 0.001 s, over the smallest triangle 2e-06 s"),
            std::string::npos)
      << s;
  EXPECT_NE(s.find("the window is 0.005 x the domain's"), std::string::npos) << s;
  EXPECT_TRUE(g.pressure(p).empty());
}

TEST(IntervalGuide, AParticipantWithoutScalesGetsNoGuide) {
  IntervalGuide g(10);
  Message m(MessageType::Porosity, "dem");
  EXPECT_TRUE(g.porosity(m).empty());
  m.set("scale.dt", "not a number");
  EXPECT_TRUE(g.porosity(m).empty());
}

} // namespace
