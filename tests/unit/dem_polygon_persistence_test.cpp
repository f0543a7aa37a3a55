// Polygon shapes in packing.h5 / dem.h5: a mixed disc/polygon packing written and read back is
// bitwise the same state (vertices, masses, inertias, positions, angles), a run from the
// reloaded state is bitwise the run from the in-memory one, the case's source = "file" path
// reads the shapes, and a file without the shape datasets loads as discs.

#include "coupler/case_file.hpp"
#include "dem/dem_case.hpp"
#include "dem/packing.hpp"
#include "dem/snapshot_file.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>

namespace {

using namespace dem;
namespace fs = std::filesystem;

constexpr double kDensity = 2650.0; // kg/m^3
constexpr double kThickness = 1e-3; // m

ContactLaw law() {
  ContactLaw l;
  l.kn = 1e4;
  l.damping = DampingModel::Restitution;
  l.restitution = 0.3;
  l.tangential = TangentialModel::LinearHistory;
  l.kt = 2.0 / 7.0 * l.kn;
  l.mu = 0.5;
  return l;
}

Settings settings() {
  Settings s;
  s.thickness = kThickness;
  s.gravity_y = -9.81;
  s.threads = 1; // one thread: bitwise comparisons of two runs
  return s;
}

const Domain kDomain{0.0, 0.02, 0.0, 0.016, true, false};
const std::vector<Wall> kWalls{Wall::line(0.0, 0.0, 0.0, 1.0)};

// A settled mixed packing (so the state carries contacts and rotated grains), with a few
// grains removed so the shape table has holes the file must not depend on. Built once.
Particles make_mixed_state() {
  PackingSpec spec;
  spec.n = 150;
  spec.radius_min = 4e-4;
  spec.radius_max = 6e-4;
  spec.seed = 5;
  spec.settle_steps = 20000;
  spec.polygon_fraction = 0.5;
  spec.aspect_min = 0.6;
  spec.exponent_min = 2.0;
  spec.exponent_max = 4.0;
  spec.vertices_min = 5;
  spec.vertices_max = 8;
  // Strong gravity settles it in a few thousand steps, so the state is dense and in contact.
  Settings heavy = settings();
  heavy.gravity_y = -1000.0; // m/s^2
  PackingResult r = make_packing(spec, law(), heavy, kDomain, kWalls, kDensity);
  std::vector<char> gone(r.particles.size(), 0);
  for (std::size_t k = 0; k < gone.size(); k += 7) {
    gone[k] = 1;
  }
  r.particles.remove(gone);
  // Stir it (the packing comes at rest) so velocities round-trip too and the runs collide.
  Particles& p = r.particles;
  for (std::size_t k = 0; k < p.size(); ++k) {
    p.vx[k] = 0.05 * std::sin(1.7 * static_cast<double>(k));    // m/s
    p.vy[k] = 0.05 * std::cos(2.3 * static_cast<double>(k));    // m/s
    p.omega[k] = 20.0 * std::sin(0.9 * static_cast<double>(k)); // rad/s
  }
  return r.particles;
}

const Particles& mixed_state() {
  static const Particles p = make_mixed_state();
  return p;
}

fs::path temp_file(const std::string& name) {
  return fs::temp_directory_path() / ("polysave_" + std::to_string(::getpid()) + "_" + name);
}

// The state a case would write: the System's particles after setup (which may re-sort them).
System ready(Particles p) {
  System s(std::move(p), kWalls, kDomain, law(), settings());
  s.setup();
  return s;
}

void expect_same_state(const Particles& a, const Particles& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    SCOPED_TRACE("particle id " + std::to_string(a.id[k]));
    // EXPECT_EQ on doubles: the file stores the bits, so nothing less than equality passes.
    ASSERT_EQ(a.id[k], b.id[k]);
    EXPECT_EQ(a.shape[k], b.shape[k]);
    EXPECT_EQ(a.x[k], b.x[k]);
    EXPECT_EQ(a.y[k], b.y[k]);
    EXPECT_EQ(a.theta[k], b.theta[k]);
    EXPECT_EQ(a.vx[k], b.vx[k]);
    EXPECT_EQ(a.vy[k], b.vy[k]);
    EXPECT_EQ(a.omega[k], b.omega[k]);
    EXPECT_EQ(a.radius[k], b.radius[k]);
    EXPECT_EQ(a.mass[k], b.mass[k]);
    EXPECT_EQ(a.inv_mass[k], b.inv_mass[k]);
    EXPECT_EQ(a.inv_inertia[k], b.inv_inertia[k]);
    const Polygon *pa = a.polygon_at(k), *pb = b.polygon_at(k);
    ASSERT_EQ(pa == nullptr, pb == nullptr);
    if (!pa) {
      continue;
    }
    EXPECT_EQ(pa->vx, pb->vx);
    EXPECT_EQ(pa->vy, pb->vy);
    EXPECT_EQ(pa->area, pb->area);
    EXPECT_EQ(pa->second_moment, pb->second_moment);
    EXPECT_EQ(pa->bounding_radius, pb->bounding_radius);
  }
}

std::size_t count_polygons(const Particles& p) {
  std::size_t n = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    n += p.polygon_at(k) != nullptr;
  }
  return n;
}

TEST(DemPolygonPersistence, PackingRoundTripsBitwiseAndRunsTheSame) {
  System mem = ready(mixed_state());
  const std::size_t n_poly = count_polygons(mem.particles());
  ASSERT_GT(n_poly, 20u); // the test means nothing without many polygons and discs
  ASSERT_GT(mem.particles().size() - n_poly, 20u);
  const fs::path file = temp_file("packing.h5");
  write_packing(file, mem);
  const Particles back = read_last_snapshot(file, kDensity, kThickness);
  expect_same_state(mem.particles(), back);
  // The table holds only the shapes present (the removed grains' shapes are dropped).
  EXPECT_EQ(back.polygons.size(), n_poly);
  // ParaView sees the shape kind beside the radius.
  std::ifstream xdmf(fs::path(file).replace_extension(".xdmf"));
  const std::string text((std::istreambuf_iterator<char>(xdmf)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("/snapshots/000000/shape<"), std::string::npos);

  // A short run from each: same steps, same contacts, so the same bits (one thread).
  System a = ready(mem.particles()), b = ready(back);
  a.run(400);
  b.run(400);
  // The run did something that could differ: grains moved and contacts carried load.
  double moved = 0.0;
  const auto at = mem.particles().index_of_ids();
  for (std::size_t k = 0; k < a.particles().size(); ++k) {
    const std::size_t j = at[static_cast<std::size_t>(a.particles().id[k])];
    moved = std::max(moved, std::abs(a.particles().x[k] - mem.particles().x[j]));
  }
  EXPECT_GT(moved, 1e-6); // m, a thousandth of a grain radius at least
  EXPECT_GT(a.contacts().size(), 50u);
  expect_same_state(a.particles(), b.particles());
  fs::remove(file);
  fs::remove(fs::path(file).replace_extension(".xdmf"));
}

TEST(DemPolygonPersistence, CaseStartsFromASavedPolygonPacking) {
  System mem = ready(mixed_state());
  const fs::path dir = temp_file("case");
  fs::create_directories(dir);
  write_packing(dir / "packing.h5", mem);
  {
    std::ofstream f(dir / "case.toml");
    f << "schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = 1\n[dem]\nthickness = "
         "1.0e-3\ndensity = 2650.0\n"
      << "[dem.domain]\nxmin = 0.0\nxmax = 0.02\nymin = 0.0\nymax = 0.04\nperiodic_x = true\n"
      << "[dem.contact]\nkn = 1.0e4\nrestitution = 0.3\n"
      << "[dem.time]\nsteps = 10\n"
      << "[dem.particles]\nsource = \"file\"\nfile = \"packing.h5\"\n";
  }
  const DemCase d = read_dem_case(coupler::Case::load(dir / "case.toml"));
  expect_same_state(mem.particles(), d.particles);
  fs::remove_all(dir);
}

TEST(DemPolygonPersistence, FileWithoutShapeDatasetsLoadsAsDiscs) {
  System mem = ready(mixed_state());
  const fs::path file = temp_file("old.h5");
  write_packing(file, mem);
  // Make it look like a file from before polygons: drop the shape datasets.
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  for (const char* name :
       {"snapshots/000000/shape", "snapshots/000000/polygon", "snapshots/000000/polygons"}) {
    ASSERT_GE(H5Ldelete(f, name, H5P_DEFAULT), 0) << name;
  }
  H5Fclose(f);
  const Particles back = read_last_snapshot(file, kDensity, kThickness);
  const Particles& p = mem.particles();
  ASSERT_EQ(back.size(), p.size());
  EXPECT_FALSE(back.has_polygons());
  for (std::size_t k = 0; k < p.size(); ++k) {
    EXPECT_EQ(back.shape[k], ShapeKind::Disc);
    EXPECT_EQ(back.x[k], p.x[k]);
    EXPECT_EQ(back.theta[k], p.theta[k]);
    EXPECT_EQ(back.radius[k], p.radius[k]); // the bounding radius becomes the disc's
  }
  fs::remove(file);
  fs::remove(fs::path(file).replace_extension(".xdmf"));
}

TEST(DemPolygonPersistence, DiscSceneWritesNoShapeDatasets) {
  Particles discs;
  discs.add_disc(0, 0.005, 0.001, 5e-4, kDensity, kThickness);
  discs.add_disc(1, 0.010, 0.001, 5e-4, kDensity, kThickness);
  System s = ready(discs);
  const fs::path file = temp_file("discs.h5");
  write_packing(file, s);
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(H5Lexists(f, "snapshots/000000/polygon", H5P_DEFAULT), 0);
  H5Fclose(f);
  const Particles back = read_last_snapshot(file, kDensity, kThickness);
  expect_same_state(s.particles(), back);
  fs::remove(file);
  fs::remove(fs::path(file).replace_extension(".xdmf"));
}

} // namespace
