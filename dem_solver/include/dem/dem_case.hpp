#pragma once
/// The [dem] section of a case file (schema: coupler/case/schema/dem.toml) turned into a System's
/// ingredients. Errors name the case file, the key and the value.

#include "dem/confinement.hpp"
#include "dem/lab_test.hpp"
#include "dem/packing.hpp"
#include "dem/system.hpp"

#include <filesystem>
#include <optional>

namespace coupler {
class Case;
}

namespace dem {

struct DemCase {
  Particles particles;
  std::vector<Wall> walls;
  Domain domain;
  ContactLaw law;
  Settings settings;
  double density = 2650.0;          ///< kg/m^3
  std::int64_t steps = 0;           ///< standalone run length
  std::int64_t output_every = 1000; ///< steps between snapshots
  bool output_contacts = true;
  bool progress = true;
  std::optional<PackingSpec> packing;   ///< particles.source = "packing": generate first
  std::filesystem::path packing_output; ///< relative to the output folder
  BondLaw bonds;                        ///< [dem.bonds]; bonds.enabled() false without it
  std::vector<BoundaryGroup> groups;    ///< [[dem.groups]]
  /// [dem.confinement]: the packing loaded by an outer ring of arcs, the hole held, then
  /// released in the run (confinement.hpp)
  std::optional<ConfinementSpec> confinement;
  /// [dem.lab]: a virtual laboratory test instead of a run (lab_test.hpp)
  std::optional<LabTestSpec> lab;
  Sink sink;         ///< [dem.sink]
  DomainLimit limit; ///< [dem.limit]
};

/// Reads everything but does not generate a packing (see make_packing).
DemCase read_dem_case(const coupler::Case& c);

/// The case's [dem] table without [dem.bonds], as text in a fixed key order: what a generated
/// packing and its loading are built from (bonds are made after the loading), so two cases
/// with the same text build the same scene with the same binary (dem_solver's scene cache).
std::string scene_text(const coupler::Case& c);

} // namespace dem
