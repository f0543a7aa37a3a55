// What cosim makes of a case before it starts anything: programs and their defaults, the
// endpoint, the out folder and the command line each participant gets.
#include "coupler/cosim/coupling_run.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <unistd.h>

using namespace coupler;
using namespace coupler::cosim;
namespace fs = std::filesystem;

namespace {

struct TempCase {
  fs::path dir;
  fs::path file;
  explicit TempCase(const std::string& body) {
    dir = fs::temp_directory_path() / ("cosim_plan_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir / "tools");
    file = dir / "case.toml";
    std::ofstream(file) << "schema = 1\n[case]\nname = \"plan\"\n[coupling]\nwindows = 7\n" << body;
    std::ofstream(dir / "tools" / "my_fluid") << "#!/bin/sh\n";
    fs::permissions(dir / "tools" / "my_fluid", fs::perms::owner_all);
  }
  ~TempCase() { fs::remove_all(dir); }
};

const ParticipantPlan& role(const RunPlan& p, const std::string& name) {
  for (const auto& x : p.participants) {
    if (x.name == name) {
      return x;
    }
  }
  throw std::runtime_error("no participant " + name);
}

} // namespace

TEST(CosimPlan, DefaultProgramsFollowFlowModelAndMissingOnesNameTheKey) {
  TempCase t("[participants.dem]\nprogram = \"no_such_dem_xyz\"\n");
  const Case c = Case::load(t.file);
  RunOptions o;
  o.case_file = t.file;
  try {
    make_plan(c, o);
    FAIL() << "a missing program must be an error";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(t.file.string()), std::string::npos) << what;
    EXPECT_NE(what.find("key 'participants.dem.program'"), std::string::npos) << what;
    EXPECT_NE(what.find("'no_such_dem_xyz' not found"), std::string::npos) << what;
  }
  // Attached participants need not exist here (they may run on another host).
  o.attach_all = true;
  const RunPlan p = make_plan(c, o);
  EXPECT_EQ(role(p, "dem").program_text, "no_such_dem_xyz");
  EXPECT_EQ(role(p, "fluid").program_text, "flow_solver"); // flow.model defaults to cpp
  EXPECT_EQ(p.participants.size(), 2u);
  EXPECT_EQ(p.windows, 7);
  EXPECT_EQ(p.exchange_every, 10);
}

TEST(CosimPlan, FenicsxModelStartsFlowFenicsx) {
  TempCase t("[flow]\nmodel = \"fenicsx\"\n");
  RunOptions o;
  o.attach_all = true;
  const RunPlan p = make_plan(Case::load(t.file), o);
  EXPECT_EQ(role(p, "fluid").program_text, "flow_fenicsx");
}

TEST(CosimPlan, PathsAreRelativeToTheCaseAndStandardArgsComeLast) {
  TempCase t("[participants.dem]\nprogram = \"tools/my_fluid\"\nargs = [\"--cells\", \"3\"]\n"
             "[participants.fluid]\nprogram = \"./tools/my_fluid\"\n"
             "[participants.shadow]\nprogram = \"tools/my_fluid\"\n");
  RunOptions o;
  o.out_dir = t.dir / "out";
  o.windows = 3;
  const RunPlan p = make_plan(Case::load(t.file), o);
  ASSERT_EQ(p.participants.size(), 3u);
  EXPECT_EQ(role(p, "fluid").program, t.dir / "tools" / "my_fluid");
  EXPECT_EQ(role(p, "shadow").role, "fluid");
  EXPECT_EQ(p.windows, 3);
  EXPECT_EQ(p.endpoint, "ipc://" + (t.dir / "out" / "cosim.ipc").string());
  const auto argv = participant_command(role(p, "dem"), p, p.endpoint);
  const std::vector<std::string> expected = {(t.dir / "tools" / "my_fluid").string(),
                                             "--cells",
                                             "3",
                                             "--cosim",
                                             p.endpoint,
                                             "--name",
                                             "dem",
                                             "--case",
                                             t.file.string(),
                                             "--out",
                                             (t.dir / "out").string()};
  EXPECT_EQ(argv, expected);
}

TEST(CosimPlan, TcpTransportBindsTheCaseAddress) {
  TempCase t("transport = \"tcp\"\nport = 5999\n[output]\ndir = \"results\"\n");
  RunOptions o;
  o.attach_all = true;
  const RunPlan p = make_plan(Case::load(t.file), o);
  EXPECT_EQ(p.endpoint, "tcp://127.0.0.1:5999");
  EXPECT_EQ(p.out_dir, t.dir / "results"); // output.dir is relative to the case file
}
