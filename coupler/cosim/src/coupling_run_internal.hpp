#pragma once
// What coupling_run.cpp and exchange_windows.cpp share inside CouplingRun.
#include "coupler/cosim/coupling_run.hpp"

#include <memory>
#include <optional>
#include <string>

namespace coupler::cosim {

struct CouplingRun::Stop {
  int code;
  std::string message;
  std::string bye_reason; ///< error | interrupted
};

struct CouplingRun::Peer {
  ParticipantPlan plan;
  std::unique_ptr<ChildProcess> child;
  bool welcomed = false;
  bool said_bye = false;
  std::int64_t pid = 0; ///< from HELLO
  std::string capabilities;
  std::string fluid_force; ///< HELLO's capability.fluid_force (the DEM's force model), if any
  /// HELLO's capability.seepage_porosity_limit (the seepage factor's limit), if any
  std::optional<double> seepage_porosity_limit;
  int warnings_said = 0; ///< of its warning lines relayed by cosim (kMaxRelayedWarnings)
};

} // namespace coupler::cosim
