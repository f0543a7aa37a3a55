// The exchange window's length (dem/coupling/exchange_interval.hpp): fixed, or chosen by the
// scene from what the last window did, between min and max, never past the run's end or a
// known load change.

#include "dem/coupling/exchange_interval.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <vector>

namespace {

using dem::coupling::AutoInterval;
using dem::coupling::ExchangeInterval;

// Steps every window takes when each reports `moved` (m) and `change`.
std::vector<std::int64_t> schedule(ExchangeInterval e, double moved, double change) {
  std::vector<std::int64_t> out;
  for (std::int64_t done = 0; done < e.total_steps();) {
    const std::int64_t m = e.next(done);
    out.push_back(m);
    done += m;
    e.observe(m, moved, change);
  }
  return out;
}

TEST(ExchangeInterval, FixedGivesNEveryWindow) {
  const auto e = ExchangeInterval::fixed(100, 5);
  EXPECT_FALSE(e.is_auto());
  EXPECT_EQ(e.total_steps(), 500);
  EXPECT_EQ(schedule(e, 1.0, 1.0), (std::vector<std::int64_t>{100, 100, 100, 100, 100}));
  EXPECT_THROW(ExchangeInterval::fixed(0, 5), std::invalid_argument);
}

TEST(ExchangeInterval, AQuietSceneDoublesUpToMax) {
  AutoInterval a;
  a.steps = 100;
  a.min = 2;
  a.max = 16;
  // Nothing moves and the force does not change: each window twice the last, capped at max;
  // the end (100 = 2+4+8+16+16+16+16 = 78, then 16 -> 94, then 6) is reached exactly.
  const auto s = schedule(ExchangeInterval::automatic(a, 1e-3), 0.0, 0.0);
  EXPECT_EQ(s, (std::vector<std::int64_t>{2, 4, 8, 16, 16, 16, 16, 16, 6}));
}

TEST(ExchangeInterval, TheWindowShrinksInProportionToTheToleranceUsed) {
  AutoInterval a;
  a.steps = 10000;
  a.min = 1;
  a.max = 1000;
  a.displacement = 0.05;
  a.force = 0.05;
  const double h = 2e-3;
  auto e = ExchangeInterval::automatic(a, h);
  EXPECT_EQ(e.next(0), 1); // nothing seen yet: the shortest window
  // A window of 400 steps that moved a grain by 4 x the allowed distance: the next is 100.
  e.observe(400, 4.0 * 0.05 * h, 0.0);
  EXPECT_EQ(e.next(401), 100);
  // The force changed by 2.5 x its tolerance (the displacement is within): 40.
  e.observe(100, 0.0, 2.5 * 0.05);
  EXPECT_EQ(e.next(501), 40);
  // Both within half their tolerance: at most doubling.
  e.observe(40, 0.1 * 0.05 * h, 0.01 * 0.05);
  EXPECT_EQ(e.next(541), 80);
  // Far beyond: never below min.
  e.observe(80, 1.0, 1e6);
  EXPECT_EQ(e.next(621), 1);
  // A force change not measured (< 0) leaves the displacement to decide.
  e.observe(1, 0.0, -1.0);
  EXPECT_EQ(e.next(622), 2);
  // A non-finite displacement (the blow-up guard speaks for it): the shortest window.
  e.observe(2, std::numeric_limits<double>::quiet_NaN(), 0.0);
  EXPECT_EQ(e.next(624), 1);
}

TEST(ExchangeInterval, WindowsEndAtKnownLoadChangesAndTheLastIsNotAStub) {
  AutoInterval a;
  a.steps = 1000;
  a.min = 10;
  a.max = 300;
  auto e = ExchangeInterval::automatic(a, 1e-3);
  e.add_boundary(250); // the ramp's start
  e.add_boundary(995); // 5 steps before the end: the last window keeps min
  std::vector<std::int64_t> ends;
  std::int64_t done = 0;
  while (done < e.total_steps()) {
    const std::int64_t m = e.next(done);
    ASSERT_GE(m, 1);
    done += m;
    ends.push_back(done);
    e.observe(m, 0.0, 0.0);
  }
  EXPECT_EQ(done, 1000);
  EXPECT_NE(std::find(ends.begin(), ends.end(), 250), ends.end());
  EXPECT_NE(std::find(ends.begin(), ends.end(), 995), ends.end());
  // Without a boundary near the end, a remainder below min is merged into the window before.
  AutoInterval b;
  b.steps = 35;
  b.min = 10;
  b.max = 100;
  EXPECT_EQ(schedule(ExchangeInterval::automatic(b, 1e-3), 0.0, 0.0),
            (std::vector<std::int64_t>{10, 25}));
}

TEST(ExchangeInterval, BadSettingsAreRefused) {
  AutoInterval a;
  a.steps = 10;
  a.min = 5;
  a.max = 4;
  EXPECT_THROW(ExchangeInterval::automatic(a, 1e-3), std::invalid_argument);
  a.max = 5;
  EXPECT_THROW(ExchangeInterval::automatic(a, 0.0), std::invalid_argument);
}

} // namespace
