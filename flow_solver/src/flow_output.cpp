#include "flow/flow_output.hpp"

#include <hdf5.h>

#include <fstream>
#include <stdexcept>
#include <utility>

namespace flow {
namespace {

class H5File {
public:
  explicit H5File(const std::filesystem::path& p) : path_(p.string()) {
    id_ = H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (id_ < 0) {
      throw std::runtime_error(path_ + ": cannot create the HDF5 file");
    }
  }
  ~H5File() { H5Fclose(id_); }
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;

  void group(const std::string& name) {
    hid_t g = H5Gcreate2(id_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    check(g, name);
    H5Gclose(g);
  }
  template <class T>
  void write(const std::string& name, const std::vector<T>& v, hsize_t cols, hid_t type) {
    hsize_t dims[2] = {cols > 0 ? v.size() / cols : v.size(), cols};
    hid_t space = H5Screate_simple(cols > 1 ? 2 : 1, dims, nullptr);
    hid_t ds = H5Dcreate2(id_, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    check(ds, name);
    if (!v.empty()) {
      check(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), name);
    }
    H5Dclose(ds);
    H5Sclose(space);
  }
  void string_attr(const std::string& obj, const std::string& name, const std::string& value) {
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, value.empty() ? 1 : value.size());
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t o = H5Oopen(id_, obj.c_str(), H5P_DEFAULT);
    hid_t a = H5Acreate2(o, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
    check(a, obj + "@" + name);
    H5Awrite(a, type, value.empty() ? "" : value.c_str());
    H5Aclose(a);
    H5Oclose(o);
    H5Sclose(space);
    H5Tclose(type);
  }
  void double_attr(const std::string& obj, const std::string& name, double value) {
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t o = H5Oopen(id_, obj.c_str(), H5P_DEFAULT);
    hid_t a = H5Acreate2(o, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);
    check(a, obj + "@" + name);
    H5Awrite(a, H5T_NATIVE_DOUBLE, &value);
    H5Aclose(a);
    H5Oclose(o);
    H5Sclose(space);
  }

private:
  void check(long long status, const std::string& what) const {
    if (status < 0) {
      throw std::runtime_error(path_ + ": HDF5 failed writing " + what);
    }
  }
  std::string path_;
  hid_t id_;
};

} // namespace

void write_flow_output(const std::filesystem::path& dir, const coupler::CouplingMesh& mesh,
                       const FlowFields& f) {
  std::filesystem::create_directories(dir);
  std::string tags;
  for (const auto& t : mesh.tag_names) {
    tags += (tags.empty() ? "" : ",") + t;
  }
  const auto h5_part = dir / "flow.h5.part", xdmf_part = dir / "flow.xdmf.part";
  {
    H5File h5(h5_part);
    h5.group("/mesh");
    h5.write("/mesh/xy", mesh.xy, 2, H5T_NATIVE_DOUBLE);
    h5.write("/mesh/triangles", mesh.triangles, 3, H5T_NATIVE_INT32);
    h5.write("/mesh/boundary_edges", mesh.boundary_edges, 2, H5T_NATIVE_INT32);
    h5.write("/mesh/edge_tags", mesh.edge_tags, 1, H5T_NATIVE_INT32);
    h5.string_attr("/mesh", "tag_names", tags);
    h5.write("/porosity", f.porosity, 1, H5T_NATIVE_DOUBLE);
    h5.write("/permeability", f.permeability, 1, H5T_NATIVE_DOUBLE);
    h5.write("/pressure", f.pressure, 1, H5T_NATIVE_DOUBLE);
    h5.write("/velocity", f.velocity, 2, H5T_NATIVE_DOUBLE);
    h5.write("/flux", f.flux, 1, H5T_NATIVE_DOUBLE);
    h5.string_attr("/flux", "tag_names", tags);
    // Units as attributes (docs/OUTPUT.md), for h5py and HDFView.
    for (const auto& [name, units] : {std::pair{"/mesh/xy", "m"},
                                      {"/porosity", "1"},
                                      {"/permeability", "m^2"},
                                      {"/pressure", "Pa"},
                                      {"/velocity", "m/s"},
                                      {"/flux", "m^3/s"}}) {
      h5.string_attr(name, "units", units);
    }
    if (!f.end.empty()) {
      h5.string_attr("/", "end", f.end);
      h5.double_attr("/", "window", static_cast<double>(f.window));
    }
    h5.group("/stats");
    for (const auto& [k, v] : f.stats) {
      h5.double_attr("/stats", k, v);
    }
  }
  const std::size_t nn = mesh.n_nodes(), nt = mesh.n_triangles();
  std::ofstream x(xdmf_part);
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
    << "  <Grid Name=\"flow\" GridType=\"Uniform\">\n"
    << "   <Topology TopologyType=\"Triangle\" NumberOfElements=\"" << nt << "\">\n"
    << "    <DataItem Dimensions=\"" << nt << " 3\" NumberType=\"Int\" Precision=\"4\" "
    << "Format=\"HDF\">flow.h5:/mesh/triangles</DataItem>\n   </Topology>\n"
    << "   <Geometry GeometryType=\"XY\">\n    <DataItem Dimensions=\"" << nn
    << " 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">flow.h5:/mesh/xy</DataItem>\n"
    << "   </Geometry>\n";
  auto attr = [&](const char* name, const char* center, std::size_t n, int cols) {
    x << "   <Attribute Name=\"" << name << "\" AttributeType=\""
      << (cols == 1 ? "Scalar" : "Vector") << "\" Center=\"" << center << "\">\n"
      << "    <DataItem Dimensions=\"" << n << (cols == 1 ? "" : " 2")
      << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">flow.h5:/" << name
      << "</DataItem>\n   </Attribute>\n";
  };
  attr("pressure", "Node", nn, 1);
  attr("porosity", "Cell", nt, 1);
  attr("permeability", "Cell", nt, 1);
  attr("velocity", "Cell", nt, 2);
  x << "  </Grid>\n </Domain>\n</Xdmf>\n";
  if (!x) {
    throw std::runtime_error((dir / "flow.xdmf").string() + ": cannot write");
  }
  x.close();
  // The fields first: an XDMF in place always names a flow.h5 that is there.
  std::filesystem::rename(h5_part, dir / "flow.h5");
  std::filesystem::rename(xdmf_part, dir / "flow.xdmf");
}

void clear_flow_output(const std::filesystem::path& dir) {
  std::error_code ec; // nothing to remove is fine
  for (const char* name : {"flow.h5", "flow.xdmf", "flow.h5.part", "flow.xdmf.part"}) {
    std::filesystem::remove(dir / name, ec);
  }
}

} // namespace flow
