// cosim's end-of-run cost lines for both coupling schemes (docs/OUTPUT.md /summary).
#include "coupler/cosim/coupling_run.hpp"

#include <gtest/gtest.h>

using namespace coupler::cosim;

namespace {

RunSummary summary(const char* scheme, double wait) {
  RunSummary s;
  s.scheme = scheme;
  s.timed_windows = 10;
  s.fluid_solves = 10;
  s.seconds.wall = 2.0;
  s.seconds.dem = 1.5;
  s.seconds.fluid = 0.1;
  s.seconds.map = 0.3;
  s.seconds.transport = 0.1;
  s.seconds.handoff = 0.02;
  s.seconds.wait = wait;
  return s;
}

} // namespace

TEST(CostSummary, StaggeredSharesAddUpToTheWall) {
  const std::string text = cost_summary(summary("staggered", 0.0), true, true);
  EXPECT_NE(text.find("fluid: 10 solves, 0 skipped"), std::string::npos) << text;
  EXPECT_NE(text.find("cost of coupling (10 windows, wall 2.000 s): DEM 75.0 %, fluid 5.0 %, "
                      "mapping 15.0 %, transport 5.0 %"),
            std::string::npos)
      << text;
  // Map + transport + fluid 25 % of the run, each exchange shorter than a DEM window.
  EXPECT_NE(text.find("the DEM waited 25 % of the run for its exchanges"), std::string::npos)
      << text;
  EXPECT_NE(text.find("coupling.scheme = \"pipelined\""), std::string::npos) << text;
}

TEST(CostSummary, StaggeredSaysNothingOfPipeliningWhereItCannotHelp) {
  RunSummary small = summary("staggered", 0.0); // the exchanges 15 % of the run
  small.seconds.map = 0.1;
  small.seconds.dem = 1.7;
  EXPECT_EQ(cost_summary(small, true, true).find("pipelined"), std::string::npos);
  RunSummary long_exchanges = summary("staggered", 0.0); // exchanges longer than the windows
  long_exchanges.seconds.dem = 0.4;
  long_exchanges.seconds.map = 1.4;
  EXPECT_EQ(cost_summary(long_exchanges, true, true).find("pipelined"), std::string::npos);
  EXPECT_EQ(cost_summary(summary("staggered", 0.0), false, true).find("pipelined"),
            std::string::npos); // no DEM seconds: nothing to compare
}

TEST(CostSummary, PipelinedShowsTheDemPathThenWhatRanBesideIt) {
  const std::string text = cost_summary(summary("pipelined", 0.1), true, true);
  EXPECT_NE(text.find("cost of coupling (pipelined, 10 windows, wall 2.000 s): DEM 75.0 %, "
                      "hand-over 1.0 %, waiting for the force 5.0 %; beside the DEM: mapping "
                      "15.0 %, fluid 5.0 %, transport 5.0 %"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("waited for its exchanges"), std::string::npos) << text;
}

TEST(CostSummary, PipelinedRunThatMostlyWaitsSaysStaggeredCostsLess) {
  // 0.6 s of 2 s waiting (30 %): above the quarter that triggers the hint.
  const std::string text = cost_summary(summary("pipelined", 0.6), true, true);
  EXPECT_NE(text.find("waiting for the force 30.0 %"), std::string::npos) << text;
  EXPECT_NE(text.find("the DEM waited for its exchanges for most of the run"), std::string::npos)
      << text;
}

TEST(CostSummary, MissingDemSecondsAreNotApplicable) {
  const std::string text = cost_summary(summary("pipelined", 0.6), false, true);
  EXPECT_NE(text.find("DEM n/a, hand-over n/a, waiting for the force n/a"), std::string::npos)
      << text;
  EXPECT_NE(text.find("(a participant did not report its seconds)"), std::string::npos) << text;
  EXPECT_EQ(text.find("waited for its exchanges"), std::string::npos) << text;
}
