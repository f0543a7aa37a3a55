// libFuzzer target: the protocol codec (coupler::decode) and the checks behind it
// (read_mesh_message, read_porosity_message, read_pressure_message).
// Input: frames, each a 2-byte little-endian length and that many bytes (a short tail is a last,
// shorter frame). Properties: decode returns a Message or throws ProtocolError; what it returns
// re-encodes to frames that decode to the same Message; the mesh checks refuse with
// ProtocolError only.
#include "fuzz_common.hpp"

#include "coupler/codec.hpp"
#include "coupler/coupling_mesh.hpp"

#include <cstdint>
#include <cstring>
#include <vector>

namespace {

std::vector<std::string> split_frames(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> frames;
  std::size_t i = 0;
  while (i + 2 <= size && frames.size() < 64) {
    const std::size_t n = data[i] | (std::size_t{data[i + 1]} << 8);
    i += 2;
    const std::size_t take = std::min(n, size - i);
    frames.emplace_back(reinterpret_cast<const char*>(data + i), take);
    i += take;
  }
  return frames;
}

bool same(const coupler::Message& a, const coupler::Message& b) {
  if (a.type != b.type || a.window != b.window || a.sender != b.sender || a.fields != b.fields ||
      a.arrays.size() != b.arrays.size())
    return false;
  if (std::memcmp(&a.time, &b.time, sizeof a.time) != 0) // bitwise: NaN payloads and -0 too
    return false;
  for (std::size_t k = 0; k < a.arrays.size(); ++k)
    if (a.arrays[k].name != b.arrays[k].name || a.arrays[k].dtype != b.arrays[k].dtype ||
        a.arrays[k].bytes != b.arrays[k].bytes)
      return false;
  return true;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coupler;
  const std::vector<std::string> frames = split_frames(data, size);
  if (frames.empty())
    return 0;
  Limits limits; // small limits reach the size checks with small inputs
  limits.max_message_bytes = 1 << 16;
  limits.max_header_bytes = 4096;
  limits.max_arrays = 16;
  Message m;
  bool decoded = false;
  fuzz::expect_refusal_only<ProtocolError>("decode", [&] {
    m = decode(frames, limits);
    decoded = true;
  });
  if (!decoded)
    return 0;
  fuzz::expect_refusal_only<ProtocolError>("encode/decode round trip", [&] {
    const Message again = decode(encode(m), limits);
    if (!same(m, again))
      fuzz::finding("a decoded message does not survive encode + decode");
  });
  const Array* first = m.arrays.empty() ? nullptr : &m.arrays.front();
  const std::size_t n = first ? first->size() : 0;
  switch (m.type) {
  case MessageType::Mesh:
    fuzz::expect_refusal_only<ProtocolError>("read_mesh_message",
                                             [&] { (void)read_mesh_message(m); });
    break;
  case MessageType::Porosity:
    fuzz::expect_refusal_only<ProtocolError>("read_porosity_message",
                                             [&] { (void)read_porosity_message(m, n); });
    break;
  case MessageType::Pressure:
    fuzz::expect_refusal_only<ProtocolError>("read_pressure_message", [&] {
      const Array* flux = m.find_array("flux");
      (void)read_pressure_message(m, n, flux ? flux->size() : 0);
    });
    break;
  default:
    break;
  }
  return 0;
}
