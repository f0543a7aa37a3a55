#pragma once
/// Wire encoding of a Message as ZeroMQ multipart frames (layout in coupler/PROTOCOL.md).

#include "coupler/message.hpp"

#include <string>
#include <vector>

namespace coupler {

/// Limits a receiver enforces before it allocates anything.
struct Limits {
  std::size_t max_message_bytes = std::size_t{1} << 30; ///< all frames together
  std::size_t max_header_bytes = 1 << 16;
  std::size_t max_arrays = 64;
};

/// Frames in wire order: tag, header, one frame per array.
std::vector<std::string> encode(const Message& m);

/// Parses and checks the frames: tag/version, header syntax, array count/dtype/length
/// against the header, size limits. Throws ProtocolError with the matching code.
Message decode(const std::vector<std::string>& frames, const Limits& limits = {});

/// A message kept in a file (a checkpoint's last exchange): its frames, each preceded by its
/// length (u64, little-endian). Written to a temporary file and renamed.
void write_message_file(const std::string& path, const Message& m);
/// Reads and decodes it; throws std::runtime_error naming the file (missing, truncated) or
/// ProtocolError (frames that do not decode).
Message read_message_file(const std::string& path);

/// 64-bit FNV-1a, the hash the protocol uses for mesh agreement (same in the Python codec).
std::uint64_t fnv1a64(const void* data, std::size_t n,
                      std::uint64_t seed = 14695981039346656037ULL);

} // namespace coupler
