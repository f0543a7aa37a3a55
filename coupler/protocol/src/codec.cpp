#include "coupler/codec.hpp"

#include "number_text.hpp"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

namespace coupler {

namespace {

bool is_key(std::string_view k) {
  if (k.empty()) {
    return false;
  }
  for (char c : k) {
    if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
          c == '.')) {
      return false;
    }
  }
  return true;
}

bool is_reserved(std::string_view k) {
  return k == "type" || k == "sender" || k == "window" || k == "time" || k == "array";
}

// Strict UTF-8 (no overlongs, no surrogates, <= U+10FFFF), as Python's bytes.decode() wants.
bool is_utf8(std::string_view s) {
  std::size_t i = 0;
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  while (i < s.size()) {
    unsigned c = p[i];
    std::size_t n = 0;
    unsigned cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      n = 1;
      cp = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
      n = 2;
      cp = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      n = 3;
      cp = c & 0x07;
    } else {
      return false;
    }
    if (i + n >= s.size()) {
      return false;
    }
    for (std::size_t j = 1; j <= n; ++j) {
      unsigned cc = p[i + j];
      if ((cc & 0xC0) != 0x80) {
        return false;
      }
      cp = (cp << 6) | (cc & 0x3F);
    }
    if ((n == 2 && cp < 0x800) || (n == 3 && (cp < 0x10000 || cp > 0x10FFFF)) ||
        (cp >= 0xD800 && cp <= 0xDFFF)) {
      return false;
    }
    i += n + 1;
  }
  return true;
}

// A header value quoted for an error message: short, one line.
std::string quote(std::string_view v) {
  std::string out;
  for (char c : v.substr(0, 60)) {
    if (c == '\n') {
      out += "\\n";
    } else if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) {
      out += '?';
    } else {
      out += c;
    }
  }
  if (v.size() > 60) {
    out += "...";
  }
  return "'" + out + "'";
}

void check_line(const std::string& key, const std::string& value) {
  if (!is_key(key)) {
    throw ProtocolError("malformed", "header key " + quote(key) + " is not [A-Za-z0-9_.]+");
  }
  if (value.find('\n') != std::string::npos) {
    throw ProtocolError("malformed", "header value of '" + key + "' contains a newline");
  }
  if (!is_utf8(value)) {
    throw ProtocolError("malformed", "header value of '" + key + "' is not UTF-8");
  }
}

struct ArraySpec {
  std::string name;
  DType dtype;
  std::size_t count;
};

std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= s.size(); ++i) {
    if (i == s.size() || s[i] == sep) {
      parts.push_back(s.substr(start, i - start));
      start = i + 1;
    }
  }
  return parts;
}

} // namespace

std::uint64_t fnv1a64(const void* data, std::size_t n, std::uint64_t seed) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t h = seed;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 1099511628211ULL;
  }
  return h;
}

std::vector<std::string> encode(const Message& m) {
  if (m.sender.empty() || m.sender.find('\n') != std::string::npos || !is_utf8(m.sender)) {
    throw ProtocolError("malformed", "sender " + quote(m.sender) + " is empty or not one line");
  }
  if (!std::isfinite(m.time)) {
    throw ProtocolError("non_finite", "message time " + format_f64(m.time) + " is not finite");
  }
  if (m.window < -1) {
    throw ProtocolError("out_of_range", "window " + std::to_string(m.window) + " is below -1");
  }
  std::string header;
  header += "type=";
  header += to_string(m.type);
  header += "\nsender=" + m.sender;
  header += "\nwindow=" + std::to_string(m.window);
  header += "\ntime=" + format_f64(m.time) + "\n";
  std::set<std::string> names;
  for (const auto& a : m.arrays) {
    if (!is_key(a.name)) {
      throw ProtocolError("bad_array", "array name " + quote(a.name) + " is not [A-Za-z0-9_.]+");
    }
    if (!names.insert(a.name).second) {
      throw ProtocolError("bad_array", "array '" + a.name + "' appears twice");
    }
    if (a.bytes.size() % dtype_size(a.dtype) != 0) {
      throw ProtocolError("bad_array", "array '" + a.name + "' has a partial element");
    }
    header += "array=" + a.name + " " + std::string(to_string(a.dtype)) + " " +
              std::to_string(a.size()) + "\n";
  }
  for (const auto& [key, value] : m.fields) {
    if (is_reserved(key)) {
      throw ProtocolError("malformed", "field '" + key + "' is a reserved header key");
    }
    check_line(key, value);
    header += key + "=" + value + "\n";
  }
  std::vector<std::string> frames;
  frames.reserve(2 + m.arrays.size());
  frames.emplace_back(kProtocolTag);
  frames.push_back(std::move(header));
  for (const auto& a : m.arrays) {
    frames.emplace_back(reinterpret_cast<const char*>(a.bytes.data()), a.bytes.size());
  }
  return frames;
}

Message decode(const std::vector<std::string>& frames, const Limits& limits) {
  // 1. Envelope: enough frames, total size, tag.
  if (frames.size() < 2) {
    throw ProtocolError("malformed", "a message has at least 2 frames (tag, header), got " +
                                         std::to_string(frames.size()));
  }
  std::size_t total = 0;
  for (const auto& f : frames) {
    total += f.size();
  }
  if (total > limits.max_message_bytes) {
    throw ProtocolError("oversize", "message of " + std::to_string(total) +
                                        " bytes exceeds the limit of " +
                                        std::to_string(limits.max_message_bytes));
  }
  if (frames[0] != kProtocolTag) {
    throw ProtocolError("bad_version", "protocol tag " + quote(frames[0]) + ", expected '" +
                                           std::string(kProtocolTag) + "'");
  }
  const std::string& header = frames[1];
  if (header.size() > limits.max_header_bytes) {
    throw ProtocolError("oversize", "header of " + std::to_string(header.size()) +
                                        " bytes exceeds the limit of " +
                                        std::to_string(limits.max_header_bytes));
  }

  // 2. Header lines.
  if (!is_utf8(header)) {
    throw ProtocolError("malformed", "header is not UTF-8");
  }
  if (header.empty() || header.back() != '\n') {
    throw ProtocolError("malformed", "header does not end with a newline");
  }
  Message m;
  bool seen_type = false, seen_sender = false, seen_window = false, seen_time = false;
  std::vector<ArraySpec> specs;
  std::set<std::string> names;
  auto lines = split(std::string_view(header).substr(0, header.size() - 1), '\n');
  for (std::size_t n = 0; n < lines.size(); ++n) {
    std::string_view line = lines[n];
    std::string where = "header line " + std::to_string(n + 1);
    auto eq = line.find('=');
    if (eq == std::string_view::npos) {
      throw ProtocolError("malformed", where + " " + quote(line) + " is not key=value");
    }
    std::string key(line.substr(0, eq));
    std::string value(line.substr(eq + 1));
    if (!is_key(key)) {
      throw ProtocolError("malformed", where + ": key " + quote(key) + " is not [A-Za-z0-9_.]+");
    }
    auto once = [&](bool& seen) {
      if (seen) {
        throw ProtocolError("malformed", where + ": '" + key + "' appears twice");
      }
      seen = true;
    };
    if (key == "type") {
      once(seen_type);
      auto t = message_type_from_string(value);
      if (!t) {
        throw ProtocolError("malformed", where + ": unknown message type " + quote(value));
      }
      m.type = *t;
    } else if (key == "sender") {
      once(seen_sender);
      if (value.empty()) {
        throw ProtocolError("malformed", where + ": empty sender");
      }
      m.sender = value;
    } else if (key == "window") {
      once(seen_window);
      auto w = parse_i64(value);
      if (!w) {
        throw ProtocolError("malformed", where + ": window " + quote(value) + " is not an integer");
      }
      if (*w < -1) {
        throw ProtocolError("out_of_range", where + ": window " + value + " is below -1");
      }
      m.window = *w;
    } else if (key == "time") {
      once(seen_time);
      auto t = parse_f64(value);
      if (!t) {
        throw ProtocolError("malformed", where + ": time " + quote(value) + " is not a number");
      }
      if (!std::isfinite(*t)) {
        throw ProtocolError("non_finite", where + ": time " + value + " is not finite");
      }
      m.time = *t;
    } else if (key == "array") {
      auto parts = split(value, ' ');
      if (parts.size() != 3) {
        throw ProtocolError("malformed",
                            where + ": array " + quote(value) + " is not 'NAME DTYPE COUNT'");
      }
      std::string name(parts[0]);
      if (!is_key(name)) {
        throw ProtocolError("malformed",
                            where + ": array name " + quote(name) + " is not [A-Za-z0-9_.]+");
      }
      auto dtype = dtype_from_string(parts[1]);
      if (!dtype) {
        throw ProtocolError("bad_array", where + ": array '" + name + "' has unknown dtype " +
                                             quote(parts[1]) + " (f64|i32|i64|u8)");
      }
      auto count = parse_i64(parts[2]);
      if (!count || *count < 0 || parts[2][0] == '-') {
        throw ProtocolError("malformed", where + ": array '" + name + "' count " + quote(parts[2]) +
                                             " is not a non-negative integer");
      }
      if (!names.insert(name).second) {
        throw ProtocolError("bad_array", where + ": array '" + name + "' appears twice");
      }
      if (specs.size() + 1 > limits.max_arrays) {
        throw ProtocolError("oversize", "more than " + std::to_string(limits.max_arrays) +
                                            " arrays in one message");
      }
      // Checked before anything is allocated: a header may promise any size.
      auto n_elements = static_cast<std::uint64_t>(*count);
      if (n_elements > limits.max_message_bytes / dtype_size(*dtype)) {
        throw ProtocolError("oversize", where + ": array '" + name + "' of " +
                                            std::string(parts[2]) +
                                            " elements exceeds the limit of " +
                                            std::to_string(limits.max_message_bytes) + " bytes");
      }
      specs.push_back({name, *dtype, static_cast<std::size_t>(n_elements)});
    } else {
      if (m.fields.count(key)) {
        throw ProtocolError("malformed", where + ": '" + key + "' appears twice");
      }
      m.fields.emplace(std::move(key), std::move(value));
    }
  }
  const char* missing = !seen_type     ? "type"
                        : !seen_sender ? "sender"
                        : !seen_window ? "window"
                        : !seen_time   ? "time"
                                       : nullptr;
  if (missing) {
    throw ProtocolError("malformed", std::string("header has no '") + missing + "' line");
  }

  // 3. Array frames against the header.
  if (frames.size() - 2 != specs.size()) {
    throw ProtocolError("bad_array", std::string(to_string(m.type)) + " from '" + m.sender +
                                         "': header lists " + std::to_string(specs.size()) +
                                         " arrays, message has " +
                                         std::to_string(frames.size() - 2) + " array frames");
  }
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const auto& s = specs[i];
    std::size_t want = s.count * dtype_size(s.dtype);
    if (frames[i + 2].size() != want) {
      throw ProtocolError("length_mismatch", std::string(to_string(m.type)) + " from '" + m.sender +
                                                 "': array '" + s.name + "' declares " +
                                                 std::to_string(s.count) + " " +
                                                 std::string(to_string(s.dtype)) + " (" +
                                                 std::to_string(want) + " bytes), frame has " +
                                                 std::to_string(frames[i + 2].size()) + " bytes");
    }
  }
  m.arrays.reserve(specs.size());
  for (std::size_t i = 0; i < specs.size(); ++i) {
    Array a;
    a.name = specs[i].name;
    a.dtype = specs[i].dtype;
    const std::string& f = frames[i + 2];
    a.bytes.resize(f.size());
    if (!f.empty()) {
      std::memcpy(a.bytes.data(), f.data(), f.size());
    }
    m.arrays.push_back(std::move(a));
  }
  return m;
}

void write_message_file(const std::string& path, const Message& m) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) {
      throw std::runtime_error("cannot write " + tmp);
    }
    for (const std::string& frame : encode(m)) {
      const auto n = static_cast<std::uint64_t>(frame.size());
      f.write(reinterpret_cast<const char*>(&n), sizeof n);
      f.write(frame.data(), static_cast<std::streamsize>(frame.size()));
    }
    if (!f.flush()) {
      throw std::runtime_error("cannot write " + tmp + " (disk full?)");
    }
  }
  std::filesystem::rename(tmp, path);
}

Message read_message_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    throw std::runtime_error(path + ": no such file");
  }
  std::vector<std::string> frames;
  for (;;) {
    std::uint64_t n = 0;
    if (!f.read(reinterpret_cast<char*>(&n), sizeof n)) {
      break;
    }
    if (n > (std::uint64_t{1} << 32)) {
      throw std::runtime_error(path + ": frame of " + std::to_string(n) +
                               " bytes: not a message file");
    }
    std::string frame(n, '\0');
    if (!f.read(frame.data(), static_cast<std::streamsize>(n))) {
      throw std::runtime_error(path + ": truncated (a frame runs past the end)");
    }
    frames.push_back(std::move(frame));
  }
  return decode(frames);
}

} // namespace coupler
