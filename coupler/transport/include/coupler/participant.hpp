#pragma once
/// The participant side of the coupling protocol (PROTOCOL.md), so that a solver keeps only its
/// physics. A Participant owns the dialog: HELLO / WELCOME with the solver's capabilities, the
/// mesh agreement (the fluid's MESH, the DEM's READY with the hash), each window's POROSITY and
/// PRESSURE with their checks, ERROR for a message it cannot use, the heartbeats (the Link's
/// thread keeps them going while the solver computes), the timing stamps cosim's cost split
/// reads, and the end: cosim's BYE, at any point, answered with BYE reason=done.
///
/// A fluid model:
///     coupler::Participant p(args, "fluid", {{"steady", "1"}});
///     p.publish_mesh(mesh);
///     while (auto w = p.receive_porosity(mesh.n_triangles()))
///       p.send_pressure(solve(w->data.porosity));
///     return 0;   // cosim said BYE, answered
/// A DEM: receive_mesh(), then per window send_porosity() and receive_pressure(), finalize().
///
/// What every participant program accepts when cosim starts it:
///   PROGRAM --cosim ENDPOINT --name NAME --case CASE.toml --out DIR [--restart CHECKPOINT]
///           [--keys KEYDIR]
/// plus its own options. A participant run by hand (cosim run --attach) gets the same.

#include "coupler/clock.hpp"
#include "coupler/coupling_mesh.hpp"
#include "coupler/message.hpp"
#include "coupler/transport.hpp"

#include <filesystem>
#include <map>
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
  /// --keys DIR: CURVE keys (curve_keys.hpp): this participant's NAME.key and cosim.pub.
  std::filesystem::path keys;
};

/// One window's porosity, as the fluid side receives it.
struct PorosityWindow {
  std::int64_t window = 0;
  double time = 0.0; ///< s, the simulated time at the window's start
  PorosityData data; ///< decoded and checked against the mesh
  Message message;   ///< as received: its other fields (checkpoint, scale.*, stats.*)
};

class Participant {
public:
  /// Connects to cosim and introduces itself: HELLO(role, capabilities) -> WELCOME.
  /// `role` is "dem" or "fluid". Throws PeerError when cosim refuses (ERROR), TimeoutError
  /// when it is silent past the peer timeout.
  Participant(const ParticipantArgs& args, const std::string& role,
              const std::map<std::string, std::string>& capabilities = {},
              TransportOptions options = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  /// cosim's WELCOME: windows, exchange_every, scheme, start_window, auto.* ...
  const Message& welcome() const { return welcome_; }
  const std::string& name() const { return name_; }
  /// False once cosim has ended the coupling (its BYE answered) or finalize() ran.
  bool ongoing() const { return ongoing_; }
  /// The reason of cosim's BYE once it came ("done" for a run that ended cleanly; "error",
  /// "interrupted", ... when cosim ends a failed run); empty before.
  const std::string& end_reason() const { return end_reason_; }

  // --- the mesh agreement
  /// Fluid: sends MESH (checked and hashed; throws ProtocolError for a bad mesh).
  void publish_mesh(const CouplingMesh& mesh);
  /// DEM: waits for cosim's MESH, checks it and answers READY with its hash. Throws
  /// std::runtime_error when cosim ends the run instead.
  CouplingMesh receive_mesh();

  // --- the windows, fluid side
  /// The next POROSITY, decoded against `n_triangles`; nothing once cosim said BYE (answered).
  /// A message that is not POROSITY or BYE, or a POROSITY that fails its checks, is answered
  /// with ERROR (the check's code, for its window) and skipped: the run goes on.
  std::optional<PorosityWindow> receive_porosity(std::size_t n_triangles);
  /// Answers the window last received with PRESSURE, plus `fields` as they are (scale.*).
  void send_pressure(const PressureData& d, const std::map<std::string, double>& fields = {});
  /// Answers the window last received with ERROR(code, text) and integer fields (e.g.
  /// triangle): the solver could not use it; cosim decides what follows.
  void refuse(const std::string& code, const std::string& text,
              const std::map<std::string, std::int64_t>& fields = {});

  // --- the windows, DEM side
  /// Sends a POROSITY the solver made (make_porosity_message), with the timing stamps:
  /// stats.pressure_at (when the last PRESSURE arrived) and, last, stats.sent_at.
  void send_porosity(Message m);
  /// The window's PRESSURE; nothing once cosim said BYE (answered). Anything else is answered
  /// with ERROR(unexpected) and ends the coupling (std::runtime_error).
  std::optional<Message> receive_pressure();

  // --- either side
  /// ERROR(code, text) not tied to a window (bad_case, unstable, ...).
  void send_error(const std::string& code, const std::string& text);
  /// Waits for cosim's BYE (heartbeats go on) and answers it; at once if it came already.
  void finalize();
  /// The transport, for what the dialog does not cover (test doubles sending garbage).
  Link& link() { return link_; }

private:
  /// A BYE answered (ongoing_ false) returns true.
  bool answer_bye(const Message& m);

  std::string name_;
  Link link_;
  Message welcome_;
  bool ongoing_ = true;
  std::string end_reason_;
  std::int64_t window_ = -1; ///< of the last POROSITY received (fluid)
  double time_ = 0.0;
  double pressure_at_ = -1.0; ///< steady clock, s, when the last PRESSURE arrived (DEM)
};

} // namespace coupler
