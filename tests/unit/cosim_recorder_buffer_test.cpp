// coupling.h5 with a flush interval (what cosim uses): rows are queued and written at a flush, so a
// writer killed with SIGKILL keeps every row up to its last flush, close() writes the rest, the
// XDMF names only rows the file holds, and the /timing split comes back as recorded.
#include "coupler/cosim/recorder.hpp"
#include "recorder_test_support.hpp"

#include <gtest/gtest.h>

#include <hdf5.h>

#include <cmath>
#include <csignal>
#include <fstream>
#include <regex>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

using namespace coupler;
using namespace coupler::cosim;
namespace fs = std::filesystem;
using recorder_test::square;

namespace {

// Window k: porosity (0.1 k, 0.1 k + 0.05), pressure (k, 2k, 3k, 4k); the timing of window k-1
// with every split figure = k + its index / 10.
void write_window(Recorder& r, const ConservationChecks& conservation, const CouplingMesh& mesh,
                  int k) {
  const auto areas = mesh.triangle_areas();
  PorosityData por{{0.1 * k, 0.1 * k + 0.05}, {{"solid_area", 1.0 - 0.1 * k - 0.025}}};
  PressureData pre;
  pre.pressure = {1.0 * k, 2.0 * k, 3.0 * k, 4.0 * k};
  pre.flux = {-1.0 - k, 1.0 + k};
  WindowState w;
  w.window = k;
  w.mesh = &mesh;
  w.areas = &areas;
  w.porosity = &por;
  w.pressure = &pre;
  const auto checks = conservation.evaluate(w);
  if (k > 0) {
    WindowTiming t;
    t.wall = 1.0 * k;
    t.dem_io = k + 0.0, t.cosim_before = k + 0.1, t.fluid_outside = k + 0.2;
    t.hop_to_dem = k + 0.3, t.hop_from_dem = k + 0.4, t.rest = k + 0.5, t.cosim_after = k + 0.6;
    r.record_timing(k - 1, t);
  }
  WindowRecord rec;
  rec.window = k;
  rec.time = 0.001 * k;
  rec.porosity = &por;
  rec.pressure = &pre;
  rec.checks = &checks;
  rec.fields["dem"]["totals.solid_area"] = por.totals["solid_area"];
  r.record(rec);
}

// In a child: a recorder with a long flush interval writes windows 0..n-1, calling flush()
// after window `flush_after` (-1: never), then dies by SIGKILL, never closing the file.
void killed_writer(const fs::path& file, int n, int flush_after) {
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const CouplingMesh mesh = square();
    const ConservationChecks conservation;
    auto* r = new Recorder(file, mesh, recorder_test::info(8), conservation, false); // never closed
    r->set_flush_interval(3600.0);
    for (int k = 0; k < n; ++k) {
      write_window(*r, conservation, mesh, k);
      if (k == flush_after) {
        r->flush();
      }
    }
    ::raise(SIGKILL);
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
}

hsize_t rows_of(hid_t f, const char* path) {
  return recorder_test::dims_of(f, path)[0];
}

std::vector<double> read_doubles(hid_t f, const char* path) {
  return recorder_test::read_all<double>(f, path, H5T_NATIVE_DOUBLE);
}

} // namespace

TEST(CosimRecorderBuffer, AKilledWriterKeepsEveryRowUpToItsLastFlush) {
  const fs::path d = recorder_test::temp_dir("cosim_buf", "kill");
  // Flushed after window 4 of 7: rows 0..4 and the timing of windows 0..3 survive; the first
  // row is written at once (the interval counts from the last flush, and there was none).
  killed_writer(d / "coupling.h5", 7, 4);
  const hid_t f =
      H5Fopen((d / "coupling.h5").c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(rows_of(f, "/windows/index"), 5u);
  EXPECT_EQ(rows_of(f, "/windows/porosity"), 5u);
  EXPECT_EQ(rows_of(f, "/checks/solid_volume/value"), 5u);
  EXPECT_EQ(rows_of(f, "/timing/wall"), 4u);
  EXPECT_EQ(rows_of(f, "/timing/hop_from_dem"), 4u);
  const auto p = read_doubles(f, "/windows/pressure");
  ASSERT_EQ(p.size(), 5u * 4u);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(p[4 * k + 3], 4.0 * k) << "window " << k;
  }
  H5Fclose(f);

  // Never flushed after the first row: only that row (the documented loss on SIGKILL of cosim
  // is what was queued since the last flush, at most the interval).
  killed_writer(d / "second.h5", 6, -1);
  const hid_t g =
      H5Fopen((d / "second.h5").c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, H5P_DEFAULT);
  ASSERT_GE(g, 0);
  EXPECT_EQ(rows_of(g, "/windows/index"), 1u);
  H5Fclose(g);
  fs::remove_all(d);
}

TEST(CosimRecorderBuffer, CloseWritesEveryQueuedRowAndTheTimingSplit) {
  const fs::path d = recorder_test::temp_dir("cosim_buf", "close");
  const CouplingMesh mesh = square();
  const ConservationChecks conservation;
  {
    Recorder r(d / "coupling.h5", mesh, recorder_test::info(8), conservation, false);
    r.set_flush_interval(3600.0);
    for (int k = 0; k < 8; ++k) {
      write_window(r, conservation, mesh, k);
    }
    RunSummary s;
    s.timed_windows = 7;
    s.seconds.wall = 28.0;
    s.seconds.dem_io = 1.5, s.seconds.cosim_before = 2.5, s.seconds.fluid_outside = 3.5;
    s.seconds.hop_to_dem = 4.5, s.seconds.hop_from_dem = 5.5, s.seconds.rest = 6.5;
    s.seconds.cosim_after = 7.5;
    r.write_summary(s);
  } // the destructor closes: the same path as every way a cosim run ends
  const hid_t f = H5Fopen((d / "coupling.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(rows_of(f, "/windows/index"), 8u);
  const auto phi = read_doubles(f, "/windows/porosity");
  ASSERT_EQ(phi.size(), 16u);
  for (int k = 0; k < 8; ++k) {
    EXPECT_DOUBLE_EQ(phi[2 * k + 1], 0.1 * k + 0.05) << "window " << k;
  }
  const char* split[] = {"dem_io",       "cosim_before", "fluid_outside", "hop_to_dem",
                         "hop_from_dem", "rest",         "cosim_after"};
  for (int i = 0; i < 7; ++i) {
    const auto v = read_doubles(f, (std::string("/timing/") + split[i]).c_str());
    ASSERT_EQ(v.size(), 7u) << split[i];
    for (int w = 0; w < 7; ++w) { // window w was timed when window w + 1 came
      EXPECT_DOUBLE_EQ(v[w], (w + 1) + 0.1 * i) << split[i] << " window " << w;
    }
  }
  const auto sum = read_doubles(f, "/summary/transport_split");
  ASSERT_EQ(sum.size(), 7u);
  for (int i = 0; i < 7; ++i) {
    EXPECT_DOUBLE_EQ(sum[i], 1.5 + i) << split[i];
  }
  H5Fclose(f);
  // The XDMF names every row once the file is closed.
  std::ifstream in(d / "coupling.xdmf");
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t grids = 0;
  for (std::size_t pos = 0; (pos = xml.find("GridType=\"Uniform\"", pos)) != std::string::npos;
       ++pos) {
    ++grids;
  }
  EXPECT_EQ(grids, 8u);
  fs::remove_all(d);
}

TEST(CosimRecorderBuffer, FlushIfDueWritesOnceTheIntervalHasPassed) {
  const fs::path d = recorder_test::temp_dir("cosim_buf", "due");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const CouplingMesh mesh = square();
    const ConservationChecks conservation;
    auto* r = new Recorder(d / "coupling.h5", mesh, recorder_test::info(8), conservation, false);
    r->set_flush_interval(0.05); // s
    for (int k = 0; k < 4; ++k) {
      write_window(*r, conservation, mesh, k); // row 0 at once, 1..3 queued (well under 50 ms)
    }
    // What cosim does while it waits for a message: the queued rows land within the interval.
    std::this_thread::sleep_for(std::chrono::milliseconds(80));
    r->flush_if_due();
    ::raise(SIGKILL);
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  const hid_t f =
      H5Fopen((d / "coupling.h5").c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(rows_of(f, "/windows/index"), 4u);
  EXPECT_EQ(rows_of(f, "/timing/rest"), 3u);
  H5Fclose(f);
  fs::remove_all(d);
}
