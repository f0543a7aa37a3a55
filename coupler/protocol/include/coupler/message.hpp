#pragma once
/// The in-memory form of one coupling-protocol message (coupler/PROTOCOL.md is the source of
/// truth for the wire layout). A message is a type, the window index and simulated time it
/// belongs to, a flat set of scalar header fields, and named little-endian arrays.

#include <bit>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace coupler {

/// Frame 0 of every message: protocol name and version. A peer that reads another tag
/// answers ERROR(bad_version) and drops the message.
inline constexpr std::string_view kProtocolTag = "SCP/1";
inline constexpr int kProtocolVersion = 1;

enum class MessageType {
  Hello,     ///< participant -> cosim: name, role, version, capabilities
  Welcome,   ///< cosim -> participant: run settings
  Mesh,      ///< fluid -> cosim -> dem: the coupling mesh
  Ready,     ///< dem -> cosim: mesh received, with the hash it computed
  Porosity,  ///< dem -> cosim -> fluid: per-triangle porosity + DEM totals
  Pressure,  ///< fluid -> cosim -> dem: nodal pressure + boundary fluxes + solver statistics
  Heartbeat, ///< either way, while alive
  Error,     ///< either way: code + text; the receiver decides whether to stop
  Bye,       ///< either way: orderly end
};

std::string_view to_string(MessageType t);
std::optional<MessageType> message_type_from_string(std::string_view s);

enum class DType { F64, I32, I64, U8 };
std::string_view to_string(DType d);
std::optional<DType> dtype_from_string(std::string_view s);
std::size_t dtype_size(DType d);

/// Raised for anything wrong with a message: `code` is the short token carried by ERROR
/// (bad_version, malformed, oversize, bad_array, length_mismatch, non_finite, out_of_range,
/// bad_mesh, unexpected; cosim adds its own, e.g. mesh_mismatch). PROTOCOL.md lists them.
class ProtocolError : public std::runtime_error {
public:
  ProtocolError(std::string code, const std::string& what)
      : std::runtime_error(what), code_(std::move(code)) {}
  const std::string& code() const { return code_; }

private:
  std::string code_;
};

/// A named array; the bytes are little-endian, tightly packed, `size()` elements of `dtype`.
struct Array {
  std::string name;
  DType dtype = DType::F64;
  std::vector<std::byte> bytes;

  std::size_t size() const { return bytes.size() / dtype_size(dtype); }

  static Array f64(std::string name, std::span<const double> v);
  static Array i32(std::string name, std::span<const std::int32_t> v);
  static Array i64(std::string name, std::span<const std::int64_t> v);
  static Array u8(std::string name, std::span<const std::uint8_t> v);
  /// Copies out; throws ProtocolError(bad_array) when the dtype differs.
  std::vector<double> to_f64() const;
  std::vector<std::int32_t> to_i32() const;
  std::vector<std::int64_t> to_i64() const;
  std::vector<std::uint8_t> to_u8() const;
};

struct Message {
  MessageType type = MessageType::Heartbeat;
  std::int64_t window = -1;                  ///< exchange window k; -1 outside the window loop
  double time = 0.0;                         ///< s, simulated time at the start of window k
  std::string sender;                        ///< participant name ("cosim" for the coupler)
  std::map<std::string, std::string> fields; ///< scalar header fields, as text
  std::vector<Array> arrays;

  Message() = default;
  Message(MessageType t, std::string sender_name) : type(t), sender(std::move(sender_name)) {}

  void set(const std::string& key, std::string value) { fields[key] = std::move(value); }
  void set(const std::string& key, double value);       ///< printed with %.17g (round-trips)
  void set(const std::string& key, std::int64_t value); ///< plain decimal
  bool has(const std::string& key) const { return fields.count(key) != 0; }
  /// Typed reads; throw ProtocolError(malformed) naming the key when missing or unparsable.
  const std::string& get(const std::string& key) const;
  double get_f64(const std::string& key) const;
  std::int64_t get_i64(const std::string& key) const;

  void add(Array a) { arrays.push_back(std::move(a)); }
  const Array* find_array(const std::string& name) const;
  /// Throws ProtocolError(bad_array) naming the array when absent.
  const Array& array(const std::string& name) const;
};

} // namespace coupler
