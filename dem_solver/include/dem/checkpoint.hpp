#pragma once
/// Checkpoints of a DEM run: everything System needs to continue bitwise from a step — the
/// particles in storage order (forces, external forces and shapes included), the contact
/// history of every pair and wall contact, the bonds intact and broken, the boundary groups
/// and their travel, the released support, the sink's log, the energy ledger, the time, the
/// step and dt — plus named figures of the caller's (the coupling's last force sum).
///
/// A checkpoint is taken at a synchronised state right after System::refresh(): the neighbour
/// list rebuilt and the forces evaluated at that state, which is the state a resumed System
/// starts from, so a run resumed from a checkpoint is bitwise the run that wrote it (a run
/// with checkpoints differs from one without by that refresh).
///
/// The file is a binary restart file of this build (like a LAMMPS restart file): a magic, a
/// format version, then named records. dem.h5 stays the inspectable record of a run.
///
/// A scene file (write_scene / read_scene) holds a generated packing and its loading in the
/// same record format (dem_solver's scene cache, docs/OUTPUT.md).

#include "dem/confinement.hpp"
#include "dem/packing.hpp"
#include "dem/system.hpp"

#include <filesystem>
#include <map>
#include <optional>
#include <string>

namespace dem {

/// Writes `s`'s state and `extra` to `path` (atomically: a temporary file renamed).
void write_checkpoint(const std::filesystem::path& path, const System& s,
                      const std::map<std::string, double>& extra);

/// Reads a checkpoint into `state` and `extra`. Throws std::runtime_error naming the file and
/// what is wrong (missing, another format version, truncated).
void read_checkpoint(const std::filesystem::path& path, RunState& state,
                     std::map<std::string, double>& extra);

/// A built scene: a generated packing and, when the case loads it, the loaded state
/// (dem_solver's scene cache, for sweeps that start several runs from one scene).
struct BuiltScene {
  PackingResult packing;
  std::optional<ConfinedState> confined;
};

/// Writes `scene` and the text `key` it was built from to `path` (same record format as a
/// checkpoint, another magic; atomically).
void write_scene(const std::filesystem::path& path, const std::string& key,
                 const BuiltScene& scene);

/// The scene in `path` if the file's key is `key`; nullopt if there is no such file or it was
/// built from another key. Throws std::runtime_error naming the file when it is unreadable.
std::optional<BuiltScene> read_scene(const std::filesystem::path& path, const std::string& key);

} // namespace dem
