#pragma once
/// flow_solver as a cosim participant (protocol v1, coupler/PROTOCOL.md):
///   F: HELLO -> C: WELCOME;  F: MESH;
///   per window: C: POROSITY(k) -> F: PRESSURE(k) (pressure per node, flux per tag, stats.*);
///   C: BYE -> F: BYE, exit 0.
/// A bad porosity (non-finite, outside [0, 1], wrong length) is answered with ERROR naming the
/// triangle and the window; the model keeps its last good state and waits for cosim's verdict.

#include "coupler/participant.hpp"
#include "flow/flow_config.hpp"

namespace flow {

/// Runs the dialog until BYE; returns the process exit status. Writes out_dir/flow.h5 (the
/// last solved state) and, for generated meshes, out_dir/mesh.msh.
int run_participant(const coupler::ParticipantArgs& args, const FlowConfig& config);

} // namespace flow
