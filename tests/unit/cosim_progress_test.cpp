// The progress line's text, and that it is silent when disabled (not a terminal).
#include "coupler/cosim/progress.hpp"

#include <gtest/gtest.h>

#include <cstdio>

using namespace coupler::cosim;

TEST(CosimProgress, FormatsWindowTimeRateAndEta) {
  EXPECT_EQ(Progress::format(17, 100, 0.017, 41.5),
            "window 17/100  t = 0.017 s  41.5 windows/s  ETA 2 s");
  EXPECT_EQ(Progress::format(0, 1000, 0.0, 2.0),
            "window 0/1000  t = 0 s  2.0 windows/s  ETA 8 min 20 s");
  EXPECT_EQ(Progress::format(3, 10, 1.5, 0.0), "window 3/10  t = 1.5 s");
  // exchange_every = "auto": the run's length is known in DEM steps.
  EXPECT_EQ(Progress::format(5000, 20000, 0.0026, 1000.0, "step"),
            "step 5000/20000  t = 0.0026 s  1000.0 steps/s  ETA 15 s");
}

TEST(CosimProgress, DisabledWritesNothing) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  Progress p(false, 10, f);
  p.update(1, 0.1);
  p.clear();
  EXPECT_EQ(std::ftell(f), 0);
  Progress q(true, 10, f);
  q.update(1, 0.1);
  EXPECT_GT(std::ftell(f), 0);
  std::fclose(f);
}
