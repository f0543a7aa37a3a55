// libFuzzer target: the .msh reader (flow::read_msh_text, flow_solver/src/msh_reader.cpp: MSH
// 2.2 and 4.1, ASCII and binary) and the coupling-mesh validation every mesh goes through
// before it is used. Input: the bytes of a .msh file. Property: the reader returns a mesh or
// throws flow::MeshError; validate() refuses with coupler::ProtocolError only.
#include "fuzz_common.hpp"

#include "flow/mesh_builder.hpp"

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  coupler::CouplingMesh mesh;
  bool read = false;
  fuzz::expect_refusal_only<flow::MeshError>("read_msh_text", [&] {
    mesh = flow::read_msh_text(std::string(reinterpret_cast<const char*>(data), size), "fuzz.msh");
    read = true;
  });
  if (read)
    fuzz::expect_refusal_only<coupler::ProtocolError>("CouplingMesh::validate",
                                                      [&] { mesh.validate(); });
  return 0;
}
