// Checkpoints of the DEM: a run resumed from a checkpoint is bitwise the run that wrote it —
// particles, bonds intact and broken, the sink's log, groups, the released support, the energy
// ledger — on the bonded perforation scene (bonds break and grains are produced across the
// checkpoint) and on the periodic frictional scene of the LAMMPS benchmark (a floor wall, pair
// and wall contact history, periodic images).

#include "coupler/case_file.hpp"
#include "dem/checkpoint.hpp"
#include "dem/dem_case.hpp"
#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace {

using namespace dem;
namespace fs = std::filesystem;

System make(const DemCase& d) {
  System s(d.particles, d.walls, d.domain, d.law, d.settings);
  if (d.bonds.enabled()) {
    s.set_bond_law(d.bonds);
  }
  for (const BoundaryGroup& g : d.groups) {
    s.add_group(g);
  }
  s.set_sink(d.sink, d.limit);
  return s;
}

void expect_same(const System& a, const System& b) {
  const Particles &p = a.particles(), &q = b.particles();
  ASSERT_EQ(p.id, q.id); // the same storage order, too
  EXPECT_EQ(p.x, q.x);
  EXPECT_EQ(p.y, q.y);
  EXPECT_EQ(p.vx, q.vx);
  EXPECT_EQ(p.vy, q.vy);
  EXPECT_EQ(p.theta, q.theta);
  EXPECT_EQ(p.omega, q.omega);
  EXPECT_EQ(p.fx, q.fx);
  ASSERT_EQ(a.bonds().size(), b.bonds().size());
  for (std::size_t k = 0; k < a.bonds().size(); ++k) {
    EXPECT_EQ(a.bonds().bonds[k].shear, b.bonds().bonds[k].shear);
  }
  ASSERT_EQ(a.bonds().breaks.size(), b.bonds().breaks.size());
  for (std::size_t k = 0; k < a.bonds().breaks.size(); ++k) {
    EXPECT_EQ(a.bonds().breaks[k].time, b.bonds().breaks[k].time);
  }
  ASSERT_EQ(a.removals().size(), b.removals().size());
  for (std::size_t k = 0; k < a.removals().size(); ++k) {
    EXPECT_EQ(a.removals()[k].id, b.removals()[k].id);
    EXPECT_EQ(a.removals()[k].time, b.removals()[k].time);
  }
  EXPECT_EQ(a.time(), b.time());
  EXPECT_EQ(a.step_index(), b.step_index());
  const EnergyLedger la = a.ledger(), lb = b.ledger();
  EXPECT_EQ(la.dissipated(), lb.dissipated());
  EXPECT_EQ(la.external_work, lb.external_work);
  EXPECT_EQ(la.elastic(), lb.elastic());
}

// Runs `before` steps, checkpoints (refresh, write), runs `after` more; resumes a second
// System from the file and runs `after`: both must agree bit for bit.
void split_run(const fs::path& case_file, std::int64_t before, std::int64_t after,
               std::size_t* breaks_after = nullptr, std::size_t* removed_after = nullptr) {
  const DemCase d = read_dem_case(coupler::Case::load(case_file));
  System full = make(d);
  full.setup();
  full.run(before);
  full.refresh();
  const fs::path file =
      fs::temp_directory_path() / ("dem_checkpoint_" + case_file.parent_path().filename().string());
  write_checkpoint(file, full, {{"fluid_force_x", 1.5}});
  const std::size_t breaks0 = full.bonds().breaks.size(), removed0 = full.removals().size();
  full.run(after);

  RunState st;
  std::map<std::string, double> extra;
  read_checkpoint(file, st, extra);
  EXPECT_EQ(extra.at("fluid_force_x"), 1.5);
  System resumed = make(d);
  resumed.resume(std::move(st));
  resumed.run(after);
  expect_same(full, resumed);
  if (breaks_after) {
    *breaks_after = full.bonds().breaks.size() - breaks0;
  }
  if (removed_after) {
    *removed_after = full.removals().size() - removed0;
  }
  fs::remove(file);
}

TEST(DemCheckpoint, ResumedBondedPerforationIsBitwiseTheFullRun) {
  std::size_t breaks = 0, removed = 0;
  split_run(fs::path(SANDCOSIM_SOURCE_DIR) / "cases/dem_bonded_perforation/small.toml", 100, 2500,
            &breaks, &removed);
  // The checkpoint must fall where things happen, or the test shows little.
  EXPECT_GT(breaks, 10u);
  EXPECT_GT(removed, 2u);
}

TEST(DemCheckpoint, ResumedFrictionalSettlingIsBitwiseTheFullRun) {
  split_run(fs::path(SANDCOSIM_SOURCE_DIR) / "bench/dem_vs_lammps/case.toml", 700, 700);
}

TEST(DemCheckpoint, RefusesWhatIsNotACheckpoint) {
  const fs::path bad = fs::temp_directory_path() / "dem_checkpoint_bad";
  {
    std::ofstream f(bad);
    f << "not a checkpoint";
  }
  RunState st;
  std::map<std::string, double> extra;
  EXPECT_THROW(read_checkpoint(bad, st, extra), std::runtime_error);
  EXPECT_THROW(read_checkpoint(bad.string() + ".missing", st, extra), std::runtime_error);
  fs::remove(bad);
}

} // namespace
