#pragma once
/// ZeroMQ transport for the coupling protocol. cosim owns a Hub (one ROUTER socket it binds);
/// each participant owns a Link (a DEALER socket that connects), whose background thread keeps
/// heartbeats going while the solver computes, so a slow peer is never taken for a dead one.

#include "coupler/codec.hpp"
#include "coupler/curve_keys.hpp"
#include "coupler/message.hpp"

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace coupler {

struct TransportOptions {
  double heartbeat_interval = 0.5; ///< s between heartbeats when nothing else is sent
  double peer_timeout = 30.0;      ///< s of silence after which a peer is declared dead
  Limits limits;
  /// CURVE encryption and authentication (curve_keys.hpp); off by default. A Hub accepts only
  /// the keys in `curve.accepted`, and a HELLO only under the name its key was made for.
  CurveSettings curve;
};

/// Peer silent past TransportOptions::peer_timeout.
class TimeoutError : public std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// The peer sent ERROR; what() holds its code and text.
class PeerError : public std::runtime_error {
public:
  PeerError(std::string code, const std::string& what)
      : std::runtime_error(what), code_(std::move(code)) {}
  const std::string& code() const { return code_; }

private:
  std::string code_;
};

/// `ipc://PATH` or `tcp://HOST:PORT` (PORT 0: any free port; see Hub::endpoint()).
/// Throws std::invalid_argument for anything else, or for an ipc path too long for a socket.
void check_endpoint(const std::string& endpoint);

/// The default endpoint for a run folder: ipc://DIR/cosim.ipc, or, when that path is too long
/// for a unix socket, ipc:///tmp/sandcosim-<FNV-1a of the absolute DIR>.ipc.
std::string ipc_endpoint_in(const std::filesystem::path& dir);

class Hub {
public:
  Hub(const std::string& endpoint, TransportOptions options = {});
  ~Hub();
  Hub(const Hub&) = delete;
  Hub& operator=(const Hub&) = delete;

  /// The bound endpoint, with the real port when tcp port 0 was asked for.
  const std::string& endpoint() const;

  struct Incoming {
    std::string peer; ///< participant name from its HELLO (routing identity until then)
    Message message;
  };
  /// The next non-heartbeat message from any peer, or nothing after `timeout` (0: just poll).
  /// Heartbeats only refresh liveness. While waiting it calls send_heartbeats(). A HELLO
  /// binds its `name` field to the sender's connection unless that name is taken (then the
  /// peer stays "#<hex routing id>" so cosim can answer duplicate_participant). A malformed
  /// message is answered with ERROR to its sender and returned as an Incoming of type Error
  /// with fields code, text and source=hub, so cosim can decide.
  std::optional<Incoming> receive(std::chrono::milliseconds timeout);
  /// To a name or a "#<hex>" label; throws std::invalid_argument for a peer never heard from.
  void send(const std::string& peer, const Message& m);
  /// Sends HEARTBEAT to each known peer whose last message from us is older than the interval.
  void send_heartbeats();
  /// s since anything (heartbeat included) was heard from `peer`; infinity if never.
  double silence(const std::string& peer) const;
  bool knows(const std::string& peer) const;
  /// Names bound by HELLO, sorted.
  std::vector<std::string> peers() const;
  /// Drops a name (e.g. after its process died), so a restarted participant may take it.
  void forget(const std::string& peer);
  /// Connections refused since the last call (a CURVE key not accepted, a HELLO under another
  /// key's name), one sentence each, for cosim to report.
  std::vector<std::string> take_refusals();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class Link {
public:
  /// Connects to cosim at `endpoint` and starts the heartbeat thread.
  Link(const std::string& endpoint, const std::string& name, const std::string& role,
       TransportOptions options = {});
  ~Link();
  Link(const Link&) = delete;
  Link& operator=(const Link&) = delete;

  /// Sends HELLO (name, role, protocol, pid, capabilities = comma list of the keys, and one
  /// capability.KEY=VALUE field each) and waits for WELCOME, which it returns. Adopts the
  /// WELCOME's heartbeat_interval and peer_timeout. Throws PeerError on ERROR.
  Message handshake(const std::map<std::string, std::string>& capabilities = {});
  void send(const Message& m);
  /// The next non-heartbeat message. Throws TimeoutError when cosim is silent past the peer
  /// timeout, PeerError when it sends ERROR, ProtocolError for a malformed message (after
  /// answering it with ERROR).
  Message receive();
  /// As receive(), but gives up (returns nothing) after `timeout` even if cosim is alive.
  std::optional<Message> receive_for(std::chrono::milliseconds timeout);
  /// Sends ERROR(code, text) to cosim.
  void send_error(const std::string& code, const std::string& text);
  /// Sends frames as they are, unchecked: for test doubles that must send garbage on purpose.
  void send_frames(const std::vector<std::string>& frames);
  const std::string& name() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace coupler
