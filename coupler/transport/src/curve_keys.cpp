#include "coupler/curve_keys.hpp"

#include <zmq.h>

#include <sys/stat.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <set>
#include <stdexcept>

namespace coupler {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kZ85Length = 40; // 32 bytes of key

bool is_z85_key(const std::string& s) {
  if (s.size() != kZ85Length) {
    return false;
  }
  std::uint8_t bytes[32];
  return zmq_z85_decode(bytes, s.c_str()) != nullptr;
}

// `name = "value"` with optional spaces; false for anything else.
bool parse_line(const std::string& line, std::string& key, std::string& value) {
  const auto eq = line.find('=');
  if (eq == std::string::npos) {
    return false;
  }
  auto trim = [](std::string s) {
    const auto a = s.find_first_not_of(" \t\r");
    const auto b = s.find_last_not_of(" \t\r");
    return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
  };
  key = trim(line.substr(0, eq));
  value = trim(line.substr(eq + 1));
  if (value.size() < 2 || value.front() != '"' || value.back() != '"') {
    return false;
  }
  value = value.substr(1, value.size() - 2);
  return true;
}

void write_text(const fs::path& file, const std::string& text, fs::perms perms) {
  // Created with the final permissions: a secret is never readable by others, not even briefly.
  const mode_t old = ::umask(0077);
  std::ofstream out(file, std::ios::trunc);
  ::umask(old);
  if (!out) {
    throw std::runtime_error(file.string() + ": cannot write");
  }
  out << text;
  out.close();
  if (!out) {
    throw std::runtime_error(file.string() + ": cannot write");
  }
  fs::permissions(file, perms);
}

} // namespace

bool curve_available() {
  return zmq_has("curve") != 0;
}

CurveKeyPair generate_curve_keys() {
  if (!curve_available()) {
    throw std::runtime_error("this libzmq has no CURVE support (it needs libsodium)");
  }
  char pub[kZ85Length + 1], sec[kZ85Length + 1];
  if (zmq_curve_keypair(pub, sec) != 0) {
    throw std::runtime_error(std::string("zmq_curve_keypair: ") + zmq_strerror(zmq_errno()));
  }
  return {pub, sec};
}

CurveKeyPair read_key_file(const fs::path& file) {
  std::ifstream in(file);
  if (!in) {
    throw std::runtime_error(file.string() +
                             ": cannot read (make a key folder with `cosim keys DIR`)");
  }
  CurveKeyPair keys;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') {
      continue;
    }
    std::string key, value;
    const std::string where = file.string() + ":" + std::to_string(number) + ": ";
    if (!parse_line(line, key, value)) {
      throw std::runtime_error(where + "expected public-key = \"...\" or secret-key = \"...\"");
    }
    if (key != "public-key" && key != "secret-key") {
      throw std::runtime_error(where + "unknown key '" + key +
                               "' (expected public-key or secret-key)");
    }
    if (!is_z85_key(value)) {
      throw std::runtime_error(where + key + " is not a CURVE key (40 Z85 characters), got " +
                               std::to_string(value.size()) + " characters");
    }
    (key == "public-key" ? keys.public_key : keys.secret_key) = value;
  }
  if (keys.public_key.empty()) {
    throw std::runtime_error(file.string() + ": no public-key line");
  }
  if (!keys.secret_key.empty()) {
    char derived[kZ85Length + 1];
    if (zmq_curve_public(derived, keys.secret_key.c_str()) != 0 || keys.public_key != derived) {
      throw std::runtime_error(file.string() +
                               ": its public-key is not the one of its secret-key (an edited "
                               "file? make new keys with `cosim keys DIR --replace`)");
    }
  }
  return keys;
}

void write_key_files(const fs::path& dir, const std::string& name, const CurveKeyPair& keys) {
  write_text(dir / (name + ".pub"),
             "# sandcosim CURVE public key of '" + name + "' (cosim keys): safe to share\n" +
                 "public-key = \"" + keys.public_key + "\"\n",
             fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                 fs::perms::others_read);
  write_text(dir / (name + ".key"),
             "# sandcosim CURVE secret key of '" + name + "' (cosim keys): keep it on " + name +
                 "'s host only\n" + "public-key = \"" + keys.public_key + "\"\n" +
                 "secret-key = \"" + keys.secret_key + "\"\n",
             fs::perms::owner_read | fs::perms::owner_write);
}

CurveSettings hub_curve_settings(const fs::path& dir) {
  if (!fs::is_directory(dir)) {
    throw std::runtime_error(dir.string() + ": no such key folder (make one with `cosim keys " +
                             dir.string() + "`)");
  }
  CurveSettings s;
  s.own = read_key_file(dir / "cosim.key");
  if (s.own.secret_key.empty()) {
    throw std::runtime_error((dir / "cosim.key").string() + ": no secret-key line");
  }
  std::vector<fs::path> pubs;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".pub" && e.path().stem() != "cosim") {
      pubs.push_back(e.path());
    }
  }
  std::sort(pubs.begin(), pubs.end());
  for (const auto& p : pubs) {
    const CurveKeyPair k = read_key_file(p);
    const auto [it, fresh] = s.accepted.emplace(k.public_key, p.stem().string());
    if (!fresh) {
      throw std::runtime_error(p.string() + ": the same key as " + it->second +
                               ".pub (each participant needs its own)");
    }
  }
  if (s.accepted.empty()) {
    throw std::runtime_error(dir.string() + ": no participant key (NAME.pub) to accept");
  }
  return s;
}

CurveSettings link_curve_settings(const fs::path& dir, const std::string& name) {
  CurveSettings s;
  s.own = read_key_file(dir / (name + ".key"));
  if (s.own.secret_key.empty()) {
    throw std::runtime_error((dir / (name + ".key")).string() + ": no secret-key line");
  }
  s.server_public = read_key_file(dir / "cosim.pub").public_key;
  return s;
}

std::vector<fs::path> make_key_folder(const fs::path& dir, const std::vector<std::string>& names,
                                      bool replace) {
  std::vector<std::string> all{"cosim"};
  std::set<std::string> seen{"cosim"};
  for (const auto& n : names) {
    if (n.empty() || n.find_first_of("/\\. ") != std::string::npos) {
      throw std::runtime_error("--names: '" + n + "' is not a participant name");
    }
    if (!seen.insert(n).second) {
      throw std::runtime_error("--names: '" + n + "' named twice");
    }
    all.push_back(n);
  }
  if (!replace) {
    for (const auto& n : all) {
      for (const char* ext : {".key", ".pub"}) {
        if (fs::exists(dir / (n + ext))) {
          throw std::runtime_error((dir / (n + ext)).string() +
                                   " exists: give --replace to make new keys (every host then "
                                   "needs the new files)");
        }
      }
    }
  }
  fs::create_directories(dir);
  fs::permissions(dir, fs::perms::owner_all);
  std::vector<fs::path> written;
  for (const auto& n : all) {
    write_key_files(dir, n, generate_curve_keys());
    written.push_back(dir / (n + ".key"));
    written.push_back(dir / (n + ".pub"));
  }
  return written;
}

} // namespace coupler
