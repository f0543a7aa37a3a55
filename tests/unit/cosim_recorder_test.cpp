// coupling.h5 and coupling.xdmf: shapes and values read back with the HDF5 C API, the XDMF
// naming only datasets that exist, and a writer killed with SIGKILL leaving a readable file.
#include "coupler/cosim/recorder.hpp"
#include "recorder_test_support.hpp"

#include <gtest/gtest.h>

#include <hdf5.h>

#include <cmath>
#include <csignal>
#include <fstream>
#include <regex>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

using namespace coupler;
using namespace coupler::cosim;
namespace fs = std::filesystem;
using recorder_test::dims_of;
using recorder_test::read_all;
using recorder_test::square;

namespace {

// Writes windows 0..n-1 with values that encode (window, index) so reads can be checked.
void write_windows(Recorder& r, const ConservationChecks& conservation, const CouplingMesh& mesh,
                   int n, bool final) {
  const auto areas = mesh.triangle_areas();
  for (int k = 0; k < n + (final ? 1 : 0); ++k) {
    PorosityData por{{0.1 * k, 0.1 * k + 0.05}, {{"solid_area", 1.0 - 0.1 * k - 0.025}}};
    PressureData pre;
    pre.pressure = {1.0 * k, 2.0 * k, 3.0 * k, 4.0 * k};
    pre.flux = {-1.0 - k, 1.0 + k};
    pre.stats = {{"iterations", 5.0 + k}};
    const bool has_pressure = k < n;
    WindowState w;
    w.window = k;
    w.mesh = &mesh;
    w.areas = &areas;
    w.porosity = &por;
    w.pressure = has_pressure ? &pre : nullptr;
    const auto checks = conservation.evaluate(w);
    WindowRecord rec;
    rec.window = k;
    rec.time = 0.001 * k;
    rec.porosity = &por;
    rec.pressure = has_pressure ? &pre : nullptr;
    rec.checks = &checks;
    rec.fields["dem"]["totals.solid_area"] = por.totals["solid_area"];
    if (has_pressure) {
      rec.fields["fluid"]["stats.iterations"] = pre.stats["iterations"];
    }
    r.record(rec);
  }
}

} // namespace

TEST(CosimRecorder, WritesEveryDatasetWithOneRowPerWindow) {
  const fs::path d = recorder_test::temp_dir("cosim_rec", "rows");
  const CouplingMesh mesh = square();
  const ConservationChecks conservation({{"solid_volume", {1e-12, CheckAction::Fail}}});
  {
    Recorder r(d / "coupling.h5", mesh, recorder_test::info(3), conservation, false);
    write_windows(r, conservation, mesh, 3, true);
    EXPECT_EQ(r.n_rows(), 4);
  }
  const hid_t f = H5Fopen((d / "coupling.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(dims_of(f, "/mesh/xy"), (std::vector<hsize_t>{4, 2}));
  EXPECT_EQ(dims_of(f, "/mesh/triangles"), (std::vector<hsize_t>{2, 3}));
  EXPECT_EQ(dims_of(f, "/mesh/boundary_edges"), (std::vector<hsize_t>{4, 2}));
  EXPECT_EQ(dims_of(f, "/windows/porosity"), (std::vector<hsize_t>{4, 2}));
  EXPECT_EQ(dims_of(f, "/windows/pressure"), (std::vector<hsize_t>{4, 4}));
  EXPECT_EQ(dims_of(f, "/windows/flux"), (std::vector<hsize_t>{4, 2}));
  EXPECT_EQ(dims_of(f, "/windows/index"), (std::vector<hsize_t>{4}));
  EXPECT_EQ(dims_of(f, "/checks/solid_volume/status"), (std::vector<hsize_t>{4}));

  const auto idx = read_all<std::int64_t>(f, "/windows/index", H5T_NATIVE_INT64);
  EXPECT_EQ(idx, (std::vector<std::int64_t>{0, 1, 2, 3}));
  const auto p = read_all<double>(f, "/windows/pressure", H5T_NATIVE_DOUBLE);
  EXPECT_EQ(p[1 * 4 + 3], 4.0); // window 1, node 3
  EXPECT_TRUE(std::isnan(p[3 * 4 + 0])) << "the final state has no pressure";
  const auto por = read_all<double>(f, "/windows/porosity", H5T_NATIVE_DOUBLE);
  EXPECT_EQ(por[2 * 2 + 1], 0.1 * 2 + 0.05);
  const auto areas = read_all<double>(f, "/mesh/areas", H5T_NATIVE_DOUBLE);
  EXPECT_DOUBLE_EQ(areas[0], 0.5);
  const auto status = read_all<int>(f, "/checks/solid_volume/status", H5T_NATIVE_INT);
  EXPECT_EQ(status, (std::vector<int>{0, 0, 0, 0})); // solid_area matches by construction
  const auto fluid_inventory = read_all<int>(f, "/checks/inventory/status", H5T_NATIVE_INT);
  EXPECT_EQ(fluid_inventory, (std::vector<int>{-1, -1, -1, -1})); // n/a
  const auto fields = read_all<double>(f, "/participants/fluid/fields", H5T_NATIVE_DOUBLE);
  EXPECT_EQ(fields[0 * Recorder::kMaxFields + 0], 5.0);
  EXPECT_EQ(fields[2 * Recorder::kMaxFields + 0], 7.0);
  // Field names: fixed-length strings, first slot filled.
  {
    const hid_t ds = H5Dopen2(f, "/participants/fluid/field_names", H5P_DEFAULT);
    const hid_t t = H5Dget_type(ds);
    const std::size_t len = H5Tget_size(t);
    std::vector<char> buf(len * Recorder::kMaxFields);
    H5Dread(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
    EXPECT_EQ(std::string(buf.data(), strnlen(buf.data(), len)), "stats.iterations");
    H5Tclose(t);
    H5Dclose(ds);
  }
  H5Fclose(f);

  // The XDMF: one grid per row, every HDF reference names an existing dataset.
  std::ifstream x(d / "coupling.xdmf");
  std::stringstream ss;
  ss << x.rdbuf();
  const std::string xml = ss.str();
  std::size_t grids = 0;
  for (std::size_t pos = 0; (pos = xml.find("GridType=\"Uniform\"", pos)) != std::string::npos;
       ++pos) {
    ++grids;
  }
  EXPECT_EQ(grids, 4u);
  std::smatch time;
  ASSERT_TRUE(std::regex_search(
      xml, time, std::regex("window_3\" GridType=\"Uniform\">\\s*<Time Value=\"([^\"]+)\"")));
  EXPECT_DOUBLE_EQ(std::stod(time[1].str()), 0.001 * 3); // %.17g round-trips
  const std::regex ref("coupling\\.h5:(/[A-Za-z_/]+)<");
  const hid_t f2 = H5Fopen((d / "coupling.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  std::size_t refs = 0;
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), ref); it != std::sregex_iterator();
       ++it, ++refs) {
    EXPECT_GT(H5Lexists(f2, (*it)[1].str().c_str(), H5P_DEFAULT), 0) << (*it)[1];
  }
  EXPECT_EQ(refs, 4u * 3 + 3); // mesh x2 + porosity per grid, pressure in the 3 windows
  H5Fclose(f2);
  EXPECT_FALSE(fs::exists(d / "coupling.xdmf.tmp"));
  fs::remove_all(d);
}

TEST(CosimRecorder, AKilledWriterLeavesEveryCompletedWindowReadable) {
  const fs::path d = recorder_test::temp_dir("cosim_rec", "kill");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const CouplingMesh mesh = square();
    const ConservationChecks conservation;
    auto* r = new Recorder(d / "coupling.h5", mesh, recorder_test::info(3), conservation,
                           true); // never closed
    write_windows(*r, conservation, mesh, 2, false);
    ::raise(SIGKILL);
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  // A file left open for SWMR writing opens for SWMR reading (h5py: swmr=True).
  const hid_t f =
      H5Fopen((d / "coupling.h5").c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(dims_of(f, "/windows/index"), (std::vector<hsize_t>{2}));
  EXPECT_EQ(dims_of(f, "/windows/shadow_pressure"), (std::vector<hsize_t>{2, 4}));
  const auto p = read_all<double>(f, "/windows/pressure", H5T_NATIVE_DOUBLE);
  ASSERT_EQ(p.size(), 8u);
  EXPECT_EQ(p[4 + 2], 3.0);
  H5Fclose(f);
  fs::remove_all(d);
}
