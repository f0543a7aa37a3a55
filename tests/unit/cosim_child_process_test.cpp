// Process control: exit codes and signals are reported as they happened, exec failures are
// errors at start, a hung (stopped) child is still stopped, output lands in the log.
#include "coupler/cosim/child_process.hpp"

#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <unistd.h>

using namespace coupler::cosim;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("cosim_child_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

} // namespace

TEST(CosimChildProcess, ReportsTheExitCode) {
  ChildProcess c("fluid", "/bin/sh", {"-c", "exit 3"}, {});
  const auto s = c.wait_for(10.0);
  ASSERT_TRUE(s.has_value());
  EXPECT_TRUE(s->exited);
  EXPECT_EQ(s->code, 3);
  EXPECT_EQ(s->describe(), "exited with status 3");
  EXPECT_FALSE(s->success());
}

TEST(CosimChildProcess, ReportsTheKillingSignal) {
  ChildProcess c("dem", "/bin/sh", {"-c", "kill -9 $$"}, {});
  const auto s = c.wait_for(10.0);
  ASSERT_TRUE(s.has_value());
  EXPECT_FALSE(s->exited);
  EXPECT_EQ(s->signal, SIGKILL);
  EXPECT_EQ(s->describe(), "was killed by signal 9 (SIGKILL)");
  EXPECT_NE(c.label().find("participant 'dem' (pid "), std::string::npos);
  EXPECT_NE(c.label().find(", sh)"), std::string::npos) << c.label();
}

TEST(CosimChildProcess, ExecFailureIsAnErrorAtStart) {
  try {
    ChildProcess c("dem", "/nonexistent/fake_dem", {}, {});
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/fake_dem"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("No such file"), std::string::npos) << e.what();
  }
}

TEST(CosimChildProcess, OutputGoesToTheLogFile) {
  const fs::path d = temp_dir("log");
  ChildProcess c("fluid", "/bin/sh",
                 {"-c", "for i in 1 2 3 4 5; do echo line $i; done; echo err >&2"},
                 d / "fluid.log");
  ASSERT_TRUE(c.wait_for(10.0));
  const auto tail = c.log_tail(2);
  ASSERT_EQ(tail.size(), 2u);
  EXPECT_EQ(tail[0], "line 5");
  EXPECT_EQ(tail[1], "err");
  fs::remove_all(d);
}

TEST(CosimChildProcess, NewLogLinesGivesEachFinishedLineOnce) {
  const fs::path d = temp_dir("new_lines");
  ChildProcess c("dem", "/bin/sh", {"-c", "printf 'one\\ntw'"}, d / "dem.log");
  ASSERT_TRUE(c.wait_for(10.0));
  EXPECT_EQ(c.new_log_lines(), std::vector<std::string>{"one"}); // "tw" is not finished
  {
    std::ofstream more(d / "dem.log", std::ios::app); // as the child would go on writing
    more << "o\nthree\n";
  }
  EXPECT_EQ(c.new_log_lines(), (std::vector<std::string>{"two", "three"}));
  EXPECT_TRUE(c.new_log_lines().empty());
  fs::remove_all(d);
}

TEST(CosimChildProcess, NewLogLinesReadsABoundedChunkPerCall) {
  const fs::path d = temp_dir("chunk");
  ChildProcess c("dem", "/bin/sh", {"-c", "printf 'aaaa\\nbbbb\\ncccc\\n'"}, d / "dem.log");
  ASSERT_TRUE(c.wait_for(10.0));
  // 7 bytes a call: "aaaa\nbb", then "bb\ncccc", then "\n".
  EXPECT_EQ(c.new_log_lines(7), std::vector<std::string>{"aaaa"});
  EXPECT_EQ(c.new_log_lines(7), std::vector<std::string>{"bbbb"});
  EXPECT_EQ(c.new_log_lines(7), std::vector<std::string>{"cccc"});
  EXPECT_TRUE(c.new_log_lines(7).empty());
  fs::remove_all(d);
}

TEST(CosimChildProcess, StopEndsAChildThatIgnoresNothing) {
  ChildProcess c("dem", "/bin/sleep", {"100"}, {});
  EXPECT_FALSE(c.poll());
  const auto s = c.stop(0.2);
  EXPECT_FALSE(s.exited);
  EXPECT_EQ(s.signal, SIGTERM);
}

TEST(CosimChildProcess, StopEndsAStoppedChild) {
  // What --hang-at-window does: the child stops itself; SIGTERM alone would stay pending.
  ChildProcess c("dem", "/bin/sh", {"-c", "kill -STOP $$; sleep 100"}, {});
  ::usleep(100000);
  const auto s = c.stop(0.2);
  EXPECT_FALSE(s.exited);
  EXPECT_TRUE(s.signal == SIGTERM || s.signal == SIGKILL) << s.describe();
}

TEST(CosimChildProcess, ResolvesBareNamesBesideCosimThenOnPath) {
  const fs::path d = temp_dir("resolve");
  const fs::path self = d / "bin";
  fs::create_directories(self);
  { std::ofstream(self / "fake_x") << "#!/bin/sh\n"; }
  fs::permissions(self / "fake_x", fs::perms::owner_all);
  EXPECT_EQ(resolve_program("fake_x", d, self), self / "fake_x");
  EXPECT_EQ(resolve_program("sh", d, self).filename(), "sh"); // from PATH
  // With a '/', relative to the case folder.
  EXPECT_EQ(resolve_program("bin/fake_x", d, "/nowhere"), self / "fake_x");
  EXPECT_EQ(resolve_program("./bin/../bin/fake_x", d, "/nowhere"), self / "fake_x");
  try {
    resolve_program("no_such_program_xyz", d, self);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'no_such_program_xyz' not found"), std::string::npos);
  }
  EXPECT_THROW(resolve_program("bin/missing", d, self), std::runtime_error);
  fs::remove_all(d);
}
