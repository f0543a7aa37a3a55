#include "coupler/transport.hpp"

#include "coupler/clock.hpp"

#include <zmq.hpp>

#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

namespace coupler {

namespace {

using Clock = std::chrono::steady_clock;

// Long enough to flush a BYE on a local socket, short enough that exit never waits on a dead
// peer.
constexpr int kLingerMs = 200;

std::chrono::milliseconds to_ms(double seconds) {
  return std::chrono::milliseconds(static_cast<std::int64_t>(std::ceil(seconds * 1000.0)));
}

void set_common_options(zmq::socket_t& s, const TransportOptions& o) {
  s.set(zmq::sockopt::linger, kLingerMs);
  // The first line of defence: libzmq drops a connection that sends a larger frame before the
  // frame is allocated. decode() then checks the whole message against the Limits.
  s.set(zmq::sockopt::maxmsgsize,
        static_cast<int64_t>(std::min<std::size_t>(o.limits.max_message_bytes,
                                                   std::numeric_limits<int64_t>::max())));
}

// Receives every part of one message. Parts beyond the size limit are drained and dropped, so
// the caller sees an oversize error instead of a huge allocation.
std::vector<zmq::message_t> recv_parts(zmq::socket_t& s) {
  std::vector<zmq::message_t> parts;
  do {
    zmq::message_t part;
    if (!s.recv(part, zmq::recv_flags::dontwait)) {
      break;
    }
    parts.push_back(std::move(part));
  } while (parts.back().more());
  return parts;
}

// Sends the frames without copying them: each zmq message takes over its string's buffer.
void send_owned_frames(zmq::socket_t& s, std::vector<std::string>&& frames) {
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto flag = i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none;
    if (frames[i].size() < 1024) { // small: a copy is cheaper than the allocation
      s.send(zmq::buffer(frames[i]), flag);
      continue;
    }
    auto* owned = new std::string(std::move(frames[i]));
    zmq::message_t msg(
        owned->data(), owned->size(),
        [](void*, void* hint) { delete static_cast<std::string*>(hint); }, owned);
    s.send(msg, flag);
  }
}

std::vector<std::string> to_strings(const std::vector<zmq::message_t>& parts, std::size_t from) {
  std::vector<std::string> frames;
  frames.reserve(parts.size() - std::min(from, parts.size()));
  for (std::size_t i = from; i < parts.size(); ++i) {
    frames.emplace_back(static_cast<const char*>(parts[i].data()), parts[i].size());
  }
  return frames;
}

Message error_message(const std::string& sender, const std::string& code, const std::string& text) {
  Message e(MessageType::Error, sender);
  e.set("code", code);
  std::string one_line = text;
  for (char& c : one_line) {
    if (c == '\n') {
      c = ' ';
    }
  }
  e.set("text", one_line);
  return e;
}

std::string hex_identity(const std::string& id) {
  std::string out = "#";
  char buf[3];
  for (unsigned char c : id) {
    std::snprintf(buf, sizeof buf, "%02x", c);
    out += buf;
  }
  return out;
}

// Frames of a canonical HEARTBEAT (the only kind our encoders write): tag, header, no arrays.
/// A well-formed HEARTBEAT: dropped after noting the time. One that only starts like one is
/// not: it goes the way of every other message, so a malformed one is answered as malformed
/// (PROTOCOL.md §8).
bool is_heartbeat(const std::vector<zmq::message_t>& parts, std::size_t from) {
  static constexpr std::string_view prefix = "type=HEARTBEAT\n";
  if (parts.size() != from + 2 || parts[from].to_string_view() != kProtocolTag ||
      parts[from + 1].to_string_view().substr(0, prefix.size()) != prefix) {
    return false;
  }
  try {
    return decode(to_strings(parts, from)).type == MessageType::Heartbeat;
  } catch (const ProtocolError&) {
    return false;
  }
}

std::string bind_address(const std::string& endpoint) {
  // libzmq spells "any port" as '*'; the protocol lets a case say 0.
  if (endpoint.rfind("tcp://", 0) == 0 && endpoint.size() > 2 &&
      endpoint.compare(endpoint.size() - 2, 2, ":0") == 0) {
    return endpoint.substr(0, endpoint.size() - 1) + "*";
  }
  return endpoint;
}

} // namespace

void check_endpoint(const std::string& endpoint) {
  if (endpoint.rfind("ipc://", 0) == 0) {
    const std::string path = endpoint.substr(6);
    if (path.empty()) {
      throw std::invalid_argument("endpoint '" + endpoint + "': empty ipc path");
    }
    constexpr std::size_t max_path = sizeof(sockaddr_un::sun_path) - 1;
    if (path.size() > max_path) {
      throw std::invalid_argument(
          "endpoint '" + endpoint + "': ipc path of " + std::to_string(path.size()) +
          " bytes is too long for a unix socket (at most " + std::to_string(max_path) + ")");
    }
    return;
  }
  if (endpoint.rfind("tcp://", 0) == 0) {
    const std::string rest = endpoint.substr(6);
    const auto colon = rest.rfind(':');
    if (colon == std::string::npos || colon == 0) {
      throw std::invalid_argument("endpoint '" + endpoint + "': expected tcp://HOST:PORT");
    }
    const std::string port = rest.substr(colon + 1);
    bool ok = port == "*" || (!port.empty() && port.size() <= 5 &&
                              port.find_first_not_of("0123456789") == std::string::npos &&
                              std::stoi(port) <= 65535);
    if (!ok) {
      throw std::invalid_argument("endpoint '" + endpoint + "': port '" + port +
                                  "' is not 0..65535");
    }
    return;
  }
  throw std::invalid_argument("endpoint '" + endpoint +
                              "': expected ipc://PATH or tcp://HOST:PORT");
}

std::string ipc_endpoint_in(const std::filesystem::path& dir) {
  const std::string preferred = "ipc://" + (dir / "cosim.ipc").string();
  try {
    check_endpoint(preferred);
    return preferred;
  } catch (const std::invalid_argument&) {
    const std::string p = std::filesystem::absolute(dir).string();
    const auto h = fnv1a64(p.data(), p.size());
    char buf[64];
    std::snprintf(buf, sizeof buf, "ipc:///tmp/sandcosim-%016llx.ipc",
                  static_cast<unsigned long long>(h));
    return buf;
  }
}

// ---------------------------------------------------------------------------------------------
// Hub

struct Hub::Impl {
  struct Peer {
    std::string name; ///< empty until HELLO
    Clock::time_point last_heard;
    Clock::time_point last_sent;
  };

  TransportOptions options;
  zmq::context_t context{1};
  zmq::socket_t router{context, zmq::socket_type::router};
  std::string endpoint;
  std::map<std::string, Peer> by_identity;
  std::map<std::string, std::string> identity_of; ///< name -> routing identity

  // CURVE: libzmq asks the ZAP handler (RFC 27) on inproc://zeromq.zap.01 whether a client's
  // public key may connect; a thread answers, since the handshake must not wait for receive().
  std::optional<zmq::socket_t> zap;
  std::thread zap_thread;
  std::atomic<bool> zap_quit{false};
  std::mutex refusals_mutex;
  std::vector<std::string> refusals; ///< under refusals_mutex

  ~Impl() {
    zap_quit = true;
    if (zap_thread.joinable()) {
      zap_thread.join();
    }
  }

  void refuse(std::string text) {
    std::lock_guard guard(refusals_mutex);
    refusals.push_back(std::move(text));
  }

  void serve_zap() {
    while (!zap_quit) {
      zmq::pollitem_t item{static_cast<void*>(*zap), 0, ZMQ_POLLIN, 0};
      zmq::poll(&item, 1, std::chrono::milliseconds(100));
      if (!(item.revents & ZMQ_POLLIN)) {
        continue;
      }
      std::vector<zmq::message_t> req;
      do {
        zmq::message_t part;
        if (!zap->recv(part, zmq::recv_flags::dontwait)) {
          break;
        }
        req.push_back(std::move(part));
      } while (req.back().more());
      // version, request id, domain, address, routing id, mechanism, credentials...
      std::string status = "400", text = "not a CURVE request", user;
      if (req.size() >= 7 && req[5].to_string_view() == "CURVE" && req[6].size() == 32) {
        char z85[41];
        zmq_z85_encode(z85, static_cast<const std::uint8_t*>(req[6].data()), 32);
        auto it = options.curve.accepted.find(z85);
        if (it != options.curve.accepted.end()) {
          status = "200";
          text = "OK";
          user = it->second;
        } else {
          text = "key not accepted";
          refuse("refused a connection from " + req[3].to_string() +
                 ": its CURVE key is none of the participants' keys cosim accepts");
        }
      }
      const std::string version = req.empty() ? "1.0" : req[0].to_string();
      const std::string id = req.size() > 1 ? req[1].to_string() : "";
      for (const std::string* f :
           std::initializer_list<const std::string*>{&version, &id, &status, &text, &user}) {
        zap->send(zmq::buffer(*f), zmq::send_flags::sndmore);
      }
      zap->send(zmq::buffer(std::string()), zmq::send_flags::none);
    }
  }

  std::string label(const std::string& identity) const {
    auto it = by_identity.find(identity);
    if (it != by_identity.end() && !it->second.name.empty()) {
      return it->second.name;
    }
    return hex_identity(identity);
  }

  const std::string* resolve(const std::string& peer) const {
    auto it = identity_of.find(peer);
    if (it != identity_of.end()) {
      return &it->second;
    }
    for (const auto& [id, p] : by_identity) {
      if (hex_identity(id) == peer) {
        return &id;
      }
    }
    return nullptr;
  }

  void send_to(const std::string& identity, const Message& m) {
    auto frames = encode(m);
    router.send(zmq::buffer(identity), zmq::send_flags::sndmore);
    send_owned_frames(router, std::move(frames));
    auto& p = by_identity[identity];
    p.last_sent = Clock::now();
  }
};

Hub::Hub(const std::string& endpoint, TransportOptions options) : impl_(std::make_unique<Impl>()) {
  check_endpoint(endpoint);
  impl_->options = options;
  set_common_options(impl_->router, options);
  if (options.curve.enabled()) {
    if (!curve_available()) {
      throw std::runtime_error("coupling keys need CURVE, and this libzmq has none (libsodium)");
    }
    auto& I = *impl_;
    I.zap.emplace(I.context, zmq::socket_type::rep);
    I.zap->set(zmq::sockopt::linger, 0);
    I.zap->bind("inproc://zeromq.zap.01"); // before any connection can start a handshake
    I.zap_thread = std::thread([&I] { I.serve_zap(); });
    I.router.set(zmq::sockopt::curve_server, true);
    I.router.set(zmq::sockopt::curve_secretkey, options.curve.own.secret_key);
    I.router.set(zmq::sockopt::zap_domain, "sandcosim");
  }
  try {
    impl_->router.bind(bind_address(endpoint));
  } catch (const zmq::error_t& e) {
    throw std::runtime_error("cannot bind '" + endpoint + "': " + e.what());
  }
  impl_->endpoint = impl_->router.get(zmq::sockopt::last_endpoint);
}

Hub::~Hub() = default;

const std::string& Hub::endpoint() const {
  return impl_->endpoint;
}

std::optional<Hub::Incoming> Hub::receive(std::chrono::milliseconds timeout) {
  auto& I = *impl_;
  const auto deadline = Clock::now() + timeout;
  const auto slice = to_ms(I.options.heartbeat_interval / 2);
  while (true) {
    send_heartbeats();
    const auto now = Clock::now();
    if (now >= deadline && timeout.count() > 0) {
      return std::nullopt;
    }
    auto wait =
        std::min(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now), slice);
    zmq::pollitem_t item{static_cast<void*>(I.router), 0, ZMQ_POLLIN, 0};
    zmq::poll(&item, 1, std::max(wait, std::chrono::milliseconds(0)));
    if (!(item.revents & ZMQ_POLLIN)) {
      if (timeout.count() <= 0) {
        return std::nullopt;
      }
      continue;
    }
    auto parts = recv_parts(I.router);
    if (parts.empty()) {
      continue;
    }
    const std::string identity = parts[0].to_string();
    auto& peer = I.by_identity[identity];
    peer.last_heard = Clock::now();
    if (is_heartbeat(parts, 1)) {
      continue;
    }
    Message m;
    try {
      m = decode(to_strings(parts, 1), I.options.limits);
    } catch (const ProtocolError& e) {
      I.send_to(identity, error_message("cosim", e.code(), e.what()));
      Message report = error_message(I.label(identity), e.code(), e.what());
      report.set("source", "hub");
      return Incoming{I.label(identity), std::move(report)};
    }
    if (m.type == MessageType::Heartbeat) {
      continue;
    }
    if (m.type == MessageType::Hello && peer.name.empty()) {
      const std::string name = m.has("name") ? m.get("name") : m.sender;
      if (I.options.curve.enabled()) {
        // A key speaks for the participant it was made for, and for no other.
        const char* user = parts.back().gets("User-Id");
        if (!user || name != user) {
          const std::string owner = user ? user : "?";
          const std::string text = "a connection with the CURVE key of '" + owner +
                                   "' cannot say HELLO as '" + name + "'";
          I.send_to(identity, error_message("cosim", "unauthorised", text));
          I.refuse("refused " + text);
          Message report = error_message(I.label(identity), "unauthorised", text);
          report.set("source", "hub");
          return Incoming{I.label(identity), std::move(report)};
        }
      }
      if (!I.identity_of.count(name)) {
        peer.name = name;
        I.identity_of[name] = identity;
      }
    }
    return Incoming{I.label(identity), std::move(m)};
  }
}

void Hub::send(const std::string& peer, const Message& m) {
  const std::string* id = impl_->resolve(peer);
  if (!id) {
    throw std::invalid_argument("Hub: no peer named '" + peer + "'");
  }
  impl_->send_to(std::string(*id), m);
}

void Hub::send_heartbeats() {
  auto& I = *impl_;
  const auto now = Clock::now();
  for (auto& [identity, p] : I.by_identity) {
    if (p.name.empty()) {
      continue;
    }
    if (std::chrono::duration<double>(now - p.last_sent).count() >= I.options.heartbeat_interval) {
      I.send_to(identity, Message(MessageType::Heartbeat, "cosim"));
    }
  }
}

double Hub::silence(const std::string& peer) const {
  const std::string* id = impl_->resolve(peer);
  if (!id) {
    return std::numeric_limits<double>::infinity();
  }
  return seconds_since(impl_->by_identity.at(*id).last_heard);
}

bool Hub::knows(const std::string& peer) const {
  return impl_->identity_of.count(peer) != 0;
}

std::vector<std::string> Hub::peers() const {
  std::vector<std::string> names;
  for (const auto& [name, id] : impl_->identity_of) {
    names.push_back(name);
  }
  return names;
}

void Hub::forget(const std::string& peer) {
  auto it = impl_->identity_of.find(peer);
  if (it == impl_->identity_of.end()) {
    return;
  }
  impl_->by_identity.erase(it->second);
  impl_->identity_of.erase(it);
}

std::vector<std::string> Hub::take_refusals() {
  std::lock_guard guard(impl_->refusals_mutex);
  return std::exchange(impl_->refusals, {});
}

// ---------------------------------------------------------------------------------------------
// Link

// The caller's thread owns the DEALER whenever it is inside send() or receive(): a message goes
// straight from the solver to the socket and back, with no hand-off through another thread (two
// thread wake-ups per message less). A keeper thread takes the socket only while the caller is
// away (it never waits for the lock), to send the heartbeats a long solve would otherwise
// silence and to drain what cosim sends meanwhile (heartbeats refresh liveness, anything else
// is queued for the next receive()). The mutex is also the memory fence libzmq asks for when a
// socket changes threads.
struct Link::Impl {
  std::string endpoint, name, role;
  TransportOptions options;
  zmq::context_t context{1};
  zmq::socket_t dealer{context, zmq::socket_type::dealer};
  std::mutex mutex; ///< owns `dealer`, `inbox`, `last_sent`, `heartbeats_on`
  std::deque<std::vector<zmq::message_t>> inbox; ///< non-heartbeats the keeper took off
  Clock::time_point last_sent = Clock::now();
  bool heartbeats_on = false; // from the first message on: HELLO opens the conversation
  std::vector<std::string> heartbeat;
  std::thread keeper;
  std::condition_variable wake;
  bool quit = false;                          ///< under `mutex`
  std::atomic<std::int64_t> last_heard_ns{0}; ///< steady clock
  std::atomic<std::int64_t> heartbeat_ms{500};
  std::atomic<std::int64_t> timeout_ms{30000};
  // With CURVE, the socket's monitor reports a refused handshake, which otherwise looks like
  // a silent cosim until the peer timeout.
  std::optional<zmq::socket_t> monitor;
  std::string handshake_failure; ///< under `mutex`

  // With `mutex` held.
  void check_monitor() {
    if (!monitor) {
      return;
    }
    while (true) {
      zmq::message_t event, address;
      if (!monitor->recv(event, zmq::recv_flags::dontwait)) {
        return;
      }
      if (event.more()) {
        (void)monitor->recv(address, zmq::recv_flags::none);
      }
      if (event.size() < 6 || !handshake_failure.empty()) {
        continue;
      }
      std::uint16_t id;
      std::uint32_t value;
      std::memcpy(&id, event.data(), 2);
      std::memcpy(&value, static_cast<const char*>(event.data()) + 2, 4);
      if (id == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH) {
        handshake_failure = "cosim at " + endpoint + " refused the CURVE key of '" + name +
                            "' (status " + std::to_string(value) + "): its key folder holds no " +
                            name + ".pub of this " + name + ".key";
      } else {
        handshake_failure = "the CURVE handshake with cosim at " + endpoint +
                            " failed: is cosim.pub the key of this cosim, and does it run with "
                            "coupling.keys?";
      }
    }
  }

  static std::int64_t now_ns() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
        .count();
  }
  double silence() const { return (now_ns() - last_heard_ns.load()) * 1e-9; }
  std::chrono::milliseconds interval() const {
    return std::chrono::milliseconds(heartbeat_ms.load());
  }

  // With `mutex` held.
  void send_heartbeat_if_due() {
    if (heartbeats_on && Clock::now() - last_sent >= interval()) {
      // Never blocks: with no connection up (a handshake refused, cosim gone) a DEALER would
      // wait for one, and a heartbeat nobody can receive is worth nothing. A HEARTBEAT is the
      // tag and one header frame, so it goes whole or not at all.
      if (dealer.send(zmq::buffer(heartbeat[0]),
                      zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
        dealer.send(zmq::buffer(heartbeat[1]), zmq::send_flags::none);
      }
      last_sent = Clock::now();
    }
  }
  // With `mutex` held: everything waiting on the socket, heartbeats dropped after noting the
  // time, the rest queued.
  void drain() {
    while (true) {
      zmq::pollitem_t item{static_cast<void*>(dealer), 0, ZMQ_POLLIN, 0};
      zmq::poll(&item, 1, std::chrono::milliseconds(0));
      if (!(item.revents & ZMQ_POLLIN)) {
        return;
      }
      auto parts = recv_parts(dealer);
      last_heard_ns = now_ns();
      if (!parts.empty() && !is_heartbeat(parts, 0)) {
        inbox.push_back(std::move(parts));
      }
    }
  }

  void keep() {
    std::unique_lock lock(mutex, std::defer_lock);
    while (true) {
      {
        // Sleep until the next heartbeat is due (at most 100 ms: liveness stays fresh).
        std::unique_lock guard(mutex);
        auto wait = std::chrono::duration_cast<Clock::duration>(std::chrono::milliseconds(100));
        if (heartbeats_on) {
          wait = std::clamp(last_sent + interval() - Clock::now(), Clock::duration::zero(), wait);
        }
        wake.wait_for(guard, wait, [&] { return quit; });
        if (quit) {
          return;
        }
      }
      // The caller in send()/receive() holds the socket and sends the heartbeats itself.
      if (!lock.try_lock()) {
        continue;
      }
      drain();
      send_heartbeat_if_due();
      lock.unlock();
    }
  }
};

Link::Link(const std::string& endpoint, const std::string& name, const std::string& role,
           TransportOptions options)
    : impl_(std::make_unique<Impl>()) {
  check_endpoint(endpoint);
  auto& I = *impl_;
  I.endpoint = endpoint;
  I.name = name;
  I.role = role;
  I.options = options;
  I.heartbeat_ms = to_ms(options.heartbeat_interval).count();
  I.timeout_ms = to_ms(options.peer_timeout).count();
  I.last_heard_ns = Impl::now_ns(); // the peer timeout runs from the moment we connect
  I.heartbeat = encode(Message(MessageType::Heartbeat, name));
  set_common_options(I.dealer, options);
  if (options.curve.enabled()) {
    if (!curve_available()) {
      throw std::runtime_error("coupling keys need CURVE, and this libzmq has none (libsodium)");
    }
    I.dealer.set(zmq::sockopt::curve_serverkey, options.curve.server_public);
    I.dealer.set(zmq::sockopt::curve_publickey, options.curve.own.public_key);
    I.dealer.set(zmq::sockopt::curve_secretkey, options.curve.own.secret_key);
    char address[64];
    std::snprintf(address, sizeof address, "inproc://link-monitor-%p", static_cast<void*>(&I));
    if (zmq_socket_monitor(static_cast<void*>(I.dealer), address,
                           ZMQ_EVENT_HANDSHAKE_FAILED_AUTH | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
                               ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL) != 0) {
      throw std::runtime_error(std::string("zmq_socket_monitor: ") + zmq_strerror(zmq_errno()));
    }
    I.monitor.emplace(I.context, zmq::socket_type::pair);
    I.monitor->set(zmq::sockopt::linger, 0);
    I.monitor->connect(address);
  }
  I.dealer.connect(endpoint);
  I.keeper = std::thread([&I] { I.keep(); });
}

Link::~Link() {
  {
    std::lock_guard guard(impl_->mutex);
    impl_->quit = true;
  }
  impl_->wake.notify_all();
  if (impl_->keeper.joinable()) {
    impl_->keeper.join();
  }
  if (impl_->monitor) {
    zmq_socket_monitor(static_cast<void*>(impl_->dealer), nullptr, 0);
  }
}

const std::string& Link::name() const {
  return impl_->name;
}

void Link::send(const Message& m) {
  auto& I = *impl_;
  auto frames = encode(m);
  std::lock_guard guard(I.mutex);
  send_owned_frames(I.dealer, std::move(frames));
  I.last_sent = Clock::now();
  I.heartbeats_on = true;
}

void Link::send_frames(const std::vector<std::string>& frames) {
  if (frames.empty()) {
    throw std::invalid_argument("Link::send_frames: a message has at least one frame");
  }
  auto& I = *impl_;
  std::lock_guard guard(I.mutex);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    I.dealer.send(zmq::buffer(frames[i]),
                  i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
  }
  I.last_sent = Clock::now();
  I.heartbeats_on = true;
}

void Link::send_error(const std::string& code, const std::string& text) {
  send(error_message(impl_->name, code, text));
}

std::optional<Message> Link::receive_for(std::chrono::milliseconds timeout) {
  auto& I = *impl_;
  const auto deadline = Clock::now() + timeout;
  while (true) {
    const double limit = I.timeout_ms.load() * 1e-3;
    std::vector<zmq::message_t> parts;
    {
      std::unique_lock guard(I.mutex);
      if (!I.inbox.empty()) {
        parts = std::move(I.inbox.front());
        I.inbox.pop_front();
      } else {
        // Wait on the socket itself, waking for the heartbeats due meanwhile.
        auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
        wait = std::min(wait, std::chrono::milliseconds(50));
        if (I.heartbeats_on) {
          wait = std::min(wait, std::chrono::duration_cast<std::chrono::milliseconds>(
                                    I.last_sent + I.interval() - Clock::now()) +
                                    std::chrono::milliseconds(1));
        }
        zmq::pollitem_t item{static_cast<void*>(I.dealer), 0, ZMQ_POLLIN, 0};
        zmq::poll(&item, 1, std::max(wait, std::chrono::milliseconds(0)));
        if (item.revents & ZMQ_POLLIN) {
          parts = recv_parts(I.dealer);
          I.last_heard_ns = Impl::now_ns();
          if (parts.empty() || is_heartbeat(parts, 0)) {
            parts.clear();
          }
        }
        I.send_heartbeat_if_due();
      }
      I.check_monitor();
      if (!I.handshake_failure.empty()) {
        throw PeerError("unauthorised", I.handshake_failure);
      }
    }
    if (!parts.empty()) {
      Message m;
      try {
        m = decode(to_strings(parts, 0), I.options.limits);
      } catch (const ProtocolError& e) {
        send_error(e.code(), e.what());
        throw;
      }
      if (m.type == MessageType::Heartbeat) {
        continue;
      }
      if (m.type == MessageType::Error) {
        const std::string code = m.has("code") ? m.get("code") : "unknown";
        const std::string text = m.has("text") ? m.get("text") : "";
        throw PeerError(code, "'" + m.sender + "' sent ERROR " + code + ": " + text);
      }
      return m;
    }
    const double quiet = I.silence();
    if (quiet > limit) {
      throw TimeoutError("no message from cosim at " + I.endpoint + " for " +
                         std::to_string(quiet) + " s (peer_timeout " + std::to_string(limit) +
                         " s)" +
                         (I.options.curve.enabled()
                              ? ": with CURVE keys, a cosim.pub that is not this cosim's key "
                                "looks like this"
                              : ""));
    }
    if (Clock::now() >= deadline) {
      return std::nullopt;
    }
  }
}

Message Link::receive() {
  while (true) {
    if (auto m = receive_for(std::chrono::hours(24))) {
      return *m;
    }
  }
}

Message Link::handshake(const std::map<std::string, std::string>& capabilities) {
  auto& I = *impl_;
  Message hello(MessageType::Hello, I.name);
  hello.set("name", I.name);
  hello.set("role", I.role);
  hello.set("protocol", static_cast<std::int64_t>(kProtocolVersion));
  hello.set("pid", static_cast<std::int64_t>(::getpid()));
  std::string list;
  for (const auto& [key, value] : capabilities) {
    list += (list.empty() ? "" : ",") + key;
    hello.set("capability." + key, value);
  }
  hello.set("capabilities", list);
  send(hello);
  Message welcome = receive();
  if (welcome.type != MessageType::Welcome) {
    throw ProtocolError("unexpected", std::string(to_string(welcome.type)) + " from '" +
                                          welcome.sender + "' where WELCOME was expected");
  }
  // cosim's settings win: both ends then use the same clock for liveness.
  if (welcome.has("heartbeat_interval")) {
    I.heartbeat_ms = to_ms(welcome.get_f64("heartbeat_interval")).count();
  }
  if (welcome.has("peer_timeout")) {
    I.timeout_ms = to_ms(welcome.get_f64("peer_timeout")).count();
  }
  return welcome;
}

} // namespace coupler
