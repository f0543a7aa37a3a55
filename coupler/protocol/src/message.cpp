#include "coupler/message.hpp"

#include "number_text.hpp"

#include <array>
#include <cstring>

namespace coupler {

namespace {

constexpr std::array<std::pair<MessageType, std::string_view>, 9> kTypeNames{{
    {MessageType::Hello, "HELLO"},
    {MessageType::Welcome, "WELCOME"},
    {MessageType::Mesh, "MESH"},
    {MessageType::Ready, "READY"},
    {MessageType::Porosity, "POROSITY"},
    {MessageType::Pressure, "PRESSURE"},
    {MessageType::Heartbeat, "HEARTBEAT"},
    {MessageType::Error, "ERROR"},
    {MessageType::Bye, "BYE"},
}};

constexpr std::array<std::pair<DType, std::string_view>, 4> kDTypeNames{{
    {DType::F64, "f64"},
    {DType::I32, "i32"},
    {DType::I64, "i64"},
    {DType::U8, "u8"},
}};

// The wire is little-endian; every platform this project targets is too, so a copy suffices.
static_assert(std::endian::native == std::endian::little, "the codec assumes a little-endian host");

template <typename T> Array make_array(std::string name, DType d, std::span<const T> v) {
  Array a;
  a.name = std::move(name);
  a.dtype = d;
  a.bytes.resize(v.size_bytes());
  if (!v.empty()) {
    std::memcpy(a.bytes.data(), v.data(), v.size_bytes());
  }
  return a;
}

template <typename T> std::vector<T> copy_out(const Array& a, DType want) {
  if (a.dtype != want) {
    throw ProtocolError("bad_array", "array '" + a.name + "' is " +
                                         std::string(to_string(a.dtype)) + ", expected " +
                                         std::string(to_string(want)));
  }
  std::vector<T> v(a.bytes.size() / sizeof(T));
  if (!v.empty()) {
    std::memcpy(v.data(), a.bytes.data(), v.size() * sizeof(T));
  }
  return v;
}

} // namespace

std::string_view to_string(MessageType t) {
  for (const auto& [type, name] : kTypeNames) {
    if (type == t) {
      return name;
    }
  }
  return "UNKNOWN";
}

std::optional<MessageType> message_type_from_string(std::string_view s) {
  for (const auto& [type, name] : kTypeNames) {
    if (name == s) {
      return type;
    }
  }
  return std::nullopt;
}

std::string_view to_string(DType d) {
  for (const auto& [dtype, name] : kDTypeNames) {
    if (dtype == d) {
      return name;
    }
  }
  return "unknown";
}

std::optional<DType> dtype_from_string(std::string_view s) {
  for (const auto& [dtype, name] : kDTypeNames) {
    if (name == s) {
      return dtype;
    }
  }
  return std::nullopt;
}

std::size_t dtype_size(DType d) {
  switch (d) {
  case DType::F64:
  case DType::I64:
    return 8;
  case DType::I32:
    return 4;
  case DType::U8:
    return 1;
  }
  return 1;
}

Array Array::f64(std::string name, std::span<const double> v) {
  return make_array(std::move(name), DType::F64, v);
}
Array Array::i32(std::string name, std::span<const std::int32_t> v) {
  return make_array(std::move(name), DType::I32, v);
}
Array Array::i64(std::string name, std::span<const std::int64_t> v) {
  return make_array(std::move(name), DType::I64, v);
}
Array Array::u8(std::string name, std::span<const std::uint8_t> v) {
  return make_array(std::move(name), DType::U8, v);
}
std::vector<double> Array::to_f64() const {
  return copy_out<double>(*this, DType::F64);
}
std::vector<std::int32_t> Array::to_i32() const {
  return copy_out<std::int32_t>(*this, DType::I32);
}
std::vector<std::int64_t> Array::to_i64() const {
  return copy_out<std::int64_t>(*this, DType::I64);
}
std::vector<std::uint8_t> Array::to_u8() const {
  return copy_out<std::uint8_t>(*this, DType::U8);
}

void Message::set(const std::string& key, double value) {
  fields[key] = format_f64(value);
}
void Message::set(const std::string& key, std::int64_t value) {
  fields[key] = std::to_string(value);
}

const std::string& Message::get(const std::string& key) const {
  auto it = fields.find(key);
  if (it == fields.end()) {
    throw ProtocolError("malformed", std::string(to_string(type)) + " from '" + sender +
                                         "': missing field '" + key + "'");
  }
  return it->second;
}

double Message::get_f64(const std::string& key) const {
  const std::string& text = get(key);
  auto v = parse_f64(text);
  if (!v) {
    throw ProtocolError("malformed", std::string(to_string(type)) + " from '" + sender +
                                         "': field '" + key + "' = '" + text + "' is not a number");
  }
  return *v;
}

std::int64_t Message::get_i64(const std::string& key) const {
  const std::string& text = get(key);
  auto v = parse_i64(text);
  if (!v) {
    throw ProtocolError("malformed", std::string(to_string(type)) + " from '" + sender +
                                         "': field '" + key + "' = '" + text +
                                         "' is not an integer");
  }
  return *v;
}

const Array* Message::find_array(const std::string& name) const {
  for (const auto& a : arrays) {
    if (a.name == name) {
      return &a;
    }
  }
  return nullptr;
}

const Array& Message::array(const std::string& name) const {
  const Array* a = find_array(name);
  if (!a) {
    throw ProtocolError("bad_array", std::string(to_string(type)) + " from '" + sender +
                                         "': no array '" + name + "'");
  }
  return *a;
}

} // namespace coupler
