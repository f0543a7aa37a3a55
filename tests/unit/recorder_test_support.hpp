#pragma once
// Shared by the coupling.h5 recorder tests: a two-triangle mesh, a fresh temporary folder, the
// run description, and reading datasets back with the HDF5 C API.

#include "coupler/cosim/recorder.hpp"

#include <gtest/gtest.h>

#include <hdf5.h>

#include <filesystem>
#include <string>
#include <unistd.h>
#include <vector>

namespace recorder_test {

inline coupler::CouplingMesh square() {
  coupler::CouplingMesh m;
  m.xy = {0, 0, 1, 0, 1, 1, 0, 1};
  m.triangles = {0, 1, 2, 0, 2, 3};
  m.boundary_edges = {0, 1, 1, 2, 2, 3, 3, 0};
  m.edge_tags = {0, 1, 1, 0};
  m.tag_names = {"outer", "well"};
  return m;
}

/// An empty folder <tmp>/<prefix>_<name>_<pid>.
inline std::filesystem::path temp_dir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path d = std::filesystem::temp_directory_path() /
                                  (prefix + "_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline coupler::cosim::RunInfo info(int windows) {
  coupler::cosim::RunInfo i;
  i.case_name = "unit";
  i.case_file = "/x/case.toml";
  i.run_id = "0123456789abcdef";
  i.windows = windows;
  i.exchange_every = 10;
  i.participants = {{"dem", "dem", "fake_dem", 1, ""}, {"fluid", "fluid", "fake_fluid", 2, ""}};
  return i;
}

inline std::vector<hsize_t> dims_of(hid_t f, const char* path) {
  const hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
  EXPECT_GE(d, 0) << path;
  const hid_t s = H5Dget_space(d);
  const int rank = H5Sget_simple_extent_ndims(s);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(s, dims.data(), nullptr);
  H5Sclose(s);
  H5Dclose(d);
  return dims;
}

template <class T> std::vector<T> read_all(hid_t f, const char* path, hid_t type) {
  const hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
  const hid_t s = H5Dget_space(d);
  std::vector<T> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s)));
  H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(s);
  H5Dclose(d);
  return v;
}

} // namespace recorder_test
