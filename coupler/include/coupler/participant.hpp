#pragma once
/// What every participant program accepts when cosim starts it:
///   PROGRAM --cosim ENDPOINT --name NAME --case CASE.toml --out DIR [--restart CHECKPOINT]
/// plus its own options. A participant run by hand (cosim run --attach) gets the same.

#include <filesystem>
#include <optional>
#include <string>

namespace coupler {

struct ParticipantArgs {
  std::string endpoint; ///< where cosim's Hub listens
  std::string name;     ///< participant name, as the case's [participants] names it
  std::filesystem::path case_file;
  std::filesystem::path out_dir;
  /// --restart DIR: continue from the checkpoint in DIR (cosim passes it on a restart).
  std::filesystem::path restart;
};

} // namespace coupler
