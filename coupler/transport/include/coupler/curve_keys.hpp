#pragma once
/// CURVE keys for participants on other hosts (PROTOCOL.md §12): ZeroMQ's CurveZMQ encrypts
/// every frame and authenticates both ends. cosim holds its own key pair and the public keys of
/// the participants it accepts; each participant holds its own pair and cosim's public key.
///
/// A key folder, made by `cosim keys DIR`:
///   cosim.key  cosim.pub        cosim's pair (cosim.key is secret: mode 0600)
///   NAME.key   NAME.pub         one pair per participant name (dem, fluid, shadow)
/// A .pub file holds `public-key = "<40 Z85 characters>"`, a .key file that line and
/// `secret-key = "..."`. cosim needs cosim.key and every NAME.pub; participant NAME needs
/// NAME.key and cosim.pub, so on a cluster each host gets only its own secret.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace coupler {

struct CurveKeyPair {
  std::string public_key; ///< Z85, 40 characters
  std::string secret_key; ///< Z85, 40 characters; empty when only the public key is known
};

/// The CURVE side of TransportOptions: off when `own.public_key` is empty.
struct CurveSettings {
  CurveKeyPair own;
  std::string server_public;                   ///< Link: cosim's public key
  std::map<std::string, std::string> accepted; ///< Hub: public key -> participant name
  bool enabled() const { return !own.public_key.empty(); }
};

/// True when this libzmq was built with CURVE (libsodium).
bool curve_available();
/// A fresh key pair; throws std::runtime_error when CURVE is not available.
CurveKeyPair generate_curve_keys();

/// Reads NAME.key (pair) or NAME.pub (public only). Throws std::runtime_error naming the file,
/// the line and what is wrong.
CurveKeyPair read_key_file(const std::filesystem::path& file);
/// Writes `dir/NAME.key` (mode 0600) and `dir/NAME.pub`.
void write_key_files(const std::filesystem::path& dir, const std::string& name,
                     const CurveKeyPair& keys);

/// cosim's side of a key folder: cosim.key and every other NAME.pub, accepted as NAME.
CurveSettings hub_curve_settings(const std::filesystem::path& dir);
/// Participant `name`'s side: dir/NAME.key and dir/cosim.pub.
CurveSettings link_curve_settings(const std::filesystem::path& dir, const std::string& name);

/// `cosim keys DIR`: creates the folder (mode 0700) with a pair for cosim and one per name.
/// Refuses to replace existing keys unless `replace`. Returns the files written.
std::vector<std::filesystem::path> make_key_folder(const std::filesystem::path& dir,
                                                   const std::vector<std::string>& names,
                                                   bool replace);

} // namespace coupler
