// scp_decode TRANSCRIPT: decodes every entry of a transcript with the C++ codec (and, with a
// `read` line, the typed reader) and prints one line per entry: "NAME ok" or "NAME CODE".
// test_differential.py feeds it mutated messages and compares with the Python codec.
#include "../transcript_reader.hpp"

#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: scp_decode TRANSCRIPT\n";
    return 1;
  }
  try {
    for (const auto& e : scp_test::read_transcript_file(argv[1])) {
      std::string result = "ok";
      try {
        auto m = coupler::decode(e.frames, e.limits.value_or(coupler::Limits{}));
        scp_test::read_against_mesh_sizes(e, m);
        // A decodable message must re-encode to a message that decodes the same way.
        if (coupler::encode(coupler::decode(coupler::encode(m))) != coupler::encode(m)) {
          result = "reencode_differs";
        }
      } catch (const coupler::ProtocolError& err) {
        result = err.code();
      }
      std::cout << e.name << " " << result << "\n";
    }
  } catch (const std::exception& err) {
    std::cerr << "scp_decode: " << err.what() << "\n";
    return 1;
  }
  return 0;
}
