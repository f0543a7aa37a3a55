// Hub and Link in one process (the Link's I/O thread is real; the peer is a thread here), plus
// raw zmq sockets sending garbage. Timeouts are short (0.1-0.2 s heartbeat, 0.5-1.5 s peer
// timeout) so the suite stays fast; margins are stated where a duration is compared.
#include "child_process.hpp"

#include "coupler/coupling_mesh.hpp"
#include "coupler/transport.hpp"

#include <gtest/gtest.h>
#include <zmq.hpp>

#include <future>
#include <thread>

namespace {

using namespace coupler;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

TransportOptions fast(double heartbeat = 0.1, double timeout = 1.0) {
  TransportOptions o;
  o.heartbeat_interval = heartbeat;
  o.peer_timeout = timeout;
  return o;
}

Message welcome() {
  Message w(MessageType::Welcome, "cosim");
  w.set("run_id", std::string("test"));
  w.set("windows", std::int64_t{3});
  w.set("exchange_every", std::int64_t{10});
  w.set("heartbeat_interval", 0.1);
  w.set("peer_timeout", 1.0);
  return w;
}

// Receives until a non-Error message or the deadline.
Hub::Incoming expect_message(Hub& hub, std::chrono::milliseconds timeout = 3000ms) {
  auto in = hub.receive(timeout);
  if (!in) {
    throw std::runtime_error("nothing received");
  }
  return *in;
}

std::vector<std::string> recv_frames(zmq::socket_t& s, int timeout_ms) {
  std::vector<std::string> frames;
  zmq::pollitem_t item{static_cast<void*>(s), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, std::chrono::milliseconds(timeout_ms)) == 0) {
    return frames;
  }
  zmq::message_t part;
  do {
    (void)s.recv(part);
    frames.emplace_back(static_cast<const char*>(part.data()), part.size());
  } while (part.more());
  return frames;
}

void send_frames(zmq::socket_t& s, const std::vector<std::string>& frames) {
  for (std::size_t i = 0; i < frames.size(); ++i) {
    s.send(zmq::buffer(frames[i]),
           i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
  }
}

TEST(Endpoint, ChecksSchemeAndIpcLength) {
  EXPECT_NO_THROW(check_endpoint("ipc:///tmp/a.ipc"));
  EXPECT_NO_THROW(check_endpoint("tcp://127.0.0.1:0"));
  EXPECT_NO_THROW(check_endpoint("tcp://127.0.0.1:65535"));
  EXPECT_THROW(check_endpoint("tcp://127.0.0.1:65536"), std::invalid_argument);
  EXPECT_THROW(check_endpoint("tcp://127.0.0.1"), std::invalid_argument);
  EXPECT_THROW(check_endpoint("udp://x:1"), std::invalid_argument);
  EXPECT_THROW(check_endpoint("ipc://"), std::invalid_argument);
  const std::string long_path = "ipc:///tmp/" + std::string(100, 'x') + ".ipc";
  try {
    check_endpoint(long_path);
    ADD_FAILURE() << "a 108-byte ipc path was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("too long"), std::string::npos);
  }
  EXPECT_EQ(ipc_endpoint_in("/run/x"), "ipc:///run/x/cosim.ipc");
  auto fallback = ipc_endpoint_in("/tmp/" + std::string(120, 'd'));
  EXPECT_EQ(fallback.rfind("ipc:///tmp/sandcosim-", 0), 0u);
  EXPECT_NO_THROW(check_endpoint(fallback));
}

TEST(Hub, TcpPortZeroReportsTheRealPort) {
  Hub hub("tcp://127.0.0.1:0", fast());
  const auto& ep = hub.endpoint();
  ASSERT_EQ(ep.rfind("tcp://127.0.0.1:", 0), 0u) << ep;
  const int port = std::stoi(ep.substr(ep.rfind(':') + 1));
  EXPECT_GT(port, 0);
  EXPECT_LE(port, 65535);
  // A Link reaches it there.
  auto peer = std::async(std::launch::async, [&] {
    Link link(ep, "dem", "dem", fast());
    return link.handshake();
  });
  auto hello = expect_message(hub);
  EXPECT_EQ(hello.message.type, MessageType::Hello);
  hub.send("dem", welcome());
  EXPECT_EQ(peer.get().get("run_id"), "test");
}

TEST(HubLink, HandshakeAndArraysArriveIntact) {
  Hub hub(scp_test::fresh_ipc("hs"), fast());
  std::vector<double> phi(1000);
  for (std::size_t i = 0; i < phi.size(); ++i) {
    phi[i] = 1.0 / static_cast<double>(i + 3);
  }
  auto peer = std::async(std::launch::async, [&] {
    Link link(hub.endpoint(), "dem", "dem", fast());
    Message w = link.handshake({{"totals", "1"}});
    link.send(make_porosity_message({phi, {{"solid_area", 0.25}}}, 0, 0.0, "dem"));
    Message bye = link.receive();
    link.send(Message(MessageType::Bye, "dem"));
    return std::pair{w, bye};
  });
  auto hello = expect_message(hub);
  EXPECT_EQ(hello.peer, "dem");
  EXPECT_EQ(hello.message.get("role"), "dem");
  EXPECT_EQ(hello.message.get("protocol"), "1");
  EXPECT_EQ(hello.message.get("capabilities"), "totals");
  EXPECT_EQ(hello.message.get("capability.totals"), "1");
  EXPECT_EQ(hello.message.get_i64("pid"), ::getpid());
  EXPECT_TRUE(hub.knows("dem"));
  EXPECT_EQ(hub.peers(), std::vector<std::string>{"dem"});
  hub.send("dem", welcome());
  auto por = expect_message(hub);
  auto d = read_porosity_message(por.message, phi.size());
  EXPECT_EQ(d.porosity, phi);
  EXPECT_EQ(d.totals.at("solid_area"), 0.25);
  Message bye(MessageType::Bye, "cosim");
  bye.set("reason", std::string("done"));
  hub.send("dem", bye);
  EXPECT_EQ(expect_message(hub).message.type, MessageType::Bye);
  auto [w, b] = peer.get();
  EXPECT_EQ(w.get_i64("windows"), 3);
  EXPECT_EQ(b.get("reason"), "done");
  EXPECT_THROW(hub.send("nobody", bye), std::invalid_argument);
}

TEST(HubLink, HeartbeatsKeepAnIdleLinkFresh) {
  Hub hub(scp_test::fresh_ipc("hb"), fast(0.1, 1.0));
  std::promise<void> done;
  auto peer = std::async(std::launch::async, [&] {
    Link link(hub.endpoint(), "fluid", "fluid", fast(0.1, 1.0));
    link.send(Message(MessageType::Hello, "fluid"));
    done.get_future().wait(); // the caller does nothing: only the I/O thread talks
  });
  expect_message(hub);
  double worst = 0;
  const auto end = Clock::now() + 1200ms;
  while (Clock::now() < end) {
    EXPECT_FALSE(hub.receive(50ms)); // heartbeats never surface
    worst = std::max(worst, hub.silence("fluid"));
  }
  done.set_value();
  peer.get();
  // Without heartbeats the silence would reach the full 1.2 s; with a 0.1 s interval it stays
  // near 0.1-0.2 s. 0.6 s leaves room for a descheduled thread on a loaded 2-core machine.
  EXPECT_LT(worst, 0.6);
  EXPECT_EQ(hub.silence("stranger"), std::numeric_limits<double>::infinity());
}

TEST(HubLink, LinkTimesOutOnASilentHubAndHubHeartbeatsPreventIt) {
  Hub hub(scp_test::fresh_ipc("to"), fast(0.1, 0.5));
  {
    // Nobody calls hub.receive(): no heartbeats come back, so the Link must give up.
    Link link(hub.endpoint(), "dem", "dem", fast(0.1, 0.5));
    link.send(Message(MessageType::Hello, "dem"));
    const auto t0 = Clock::now();
    EXPECT_THROW(link.receive(), TimeoutError);
    const double waited = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_GT(waited, 0.4); // the 0.5 s timeout, minus the time since connect
    EXPECT_LT(waited, 1.5); // plus a 50 ms poll slice; generous for a loaded machine
  }
  Hub hub2(scp_test::fresh_ipc("to2"), fast(0.1, 0.5));
  std::atomic<bool> stop{false};
  std::thread cosim([&] {
    while (!stop) {
      hub2.receive(20ms); // sends heartbeats while it waits
    }
  });
  {
    Link link(hub2.endpoint(), "dem", "dem", fast(0.1, 0.5));
    link.send(Message(MessageType::Hello, "dem"));
    // Three peer timeouts of nothing but heartbeats: alive, so no TimeoutError.
    EXPECT_NO_THROW(EXPECT_FALSE(link.receive_for(1500ms)));
  }
  stop = true;
  cosim.join();
}

TEST(HubLink, PeerErrorSurfacesAsPeerError) {
  Hub hub(scp_test::fresh_ipc("pe"), fast());
  auto peer = std::async(std::launch::async, [&] {
    Link link(hub.endpoint(), "dem", "dem", fast());
    try {
      link.handshake();
    } catch (const PeerError& e) {
      return e.code();
    }
    return std::string("no error");
  });
  expect_message(hub);
  Message e(MessageType::Error, "cosim");
  e.set("code", std::string("bad_version"));
  e.set("text", std::string("protocol=2 is not supported"));
  hub.send("dem", e);
  EXPECT_EQ(peer.get(), "bad_version");
}

TEST(Hub, DuplicateNameStaysAnonymous) {
  Hub hub(scp_test::fresh_ipc("dup"), fast());
  Link a(hub.endpoint(), "fluid", "fluid", fast());
  Link b(hub.endpoint(), "fluid", "fluid", fast());
  Message hello(MessageType::Hello, "fluid");
  hello.set("name", std::string("fluid"));
  a.send(hello);
  EXPECT_EQ(expect_message(hub).peer, "fluid");
  b.send(hello);
  auto second = expect_message(hub);
  EXPECT_EQ(second.peer[0], '#'); // cosim answers it duplicate_participant by this label
  Message err(MessageType::Error, "cosim");
  err.set("code", std::string("duplicate_participant"));
  hub.send(second.peer, err);
  try {
    b.receive_for(2000ms);
    ADD_FAILURE() << "no error";
  } catch (const PeerError& e) {
    EXPECT_EQ(e.code(), "duplicate_participant");
  }
  hub.forget("fluid");
  EXPECT_FALSE(hub.knows("fluid"));
}

TEST(Hub, GarbageGetsAnErrorAndTheHubCarriesOn) {
  Hub hub(scp_test::fresh_ipc("gb"), fast());
  zmq::context_t ctx;
  zmq::socket_t raw(ctx, zmq::socket_type::dealer);
  raw.set(zmq::sockopt::linger, 0);
  raw.connect(hub.endpoint());
  const std::vector<std::vector<std::string>> garbage = {
      {"hello"},
      {"SCP/0", "type=HELLO\n"},
      {"SCP/1", "type=HELLO\nsender=x\nwindow=-1\ntime=0\narray=a f64 2\n", "short"},
      {"SCP/1", std::string("\xff\xfe\x00", 3)},
      {"SCP/1", "type=NOPE\nsender=x\nwindow=-1\ntime=0\n"},
      // A HEARTBEAT in name only: answered like any malformed message, not taken for liveness.
      {"SCP/1", "type=HEARTBEAT\nsender=x\nwindow=abc\ntime=0\n"},
      {"SCP/1", "type=HEARTBEAT\n"},
  };
  const std::vector<std::string> codes = {"malformed", "bad_version", "length_mismatch",
                                          "malformed", "malformed",   "malformed",
                                          "malformed"};
  for (std::size_t i = 0; i < garbage.size(); ++i) {
    SCOPED_TRACE(i);
    send_frames(raw, garbage[i]);
    auto in = expect_message(hub);
    EXPECT_EQ(in.message.type, MessageType::Error);
    EXPECT_EQ(in.message.get("code"), codes[i]);
    EXPECT_EQ(in.message.get("source"), "hub");
    EXPECT_EQ(in.peer[0], '#');
    auto reply = recv_frames(raw, 2000);
    ASSERT_GE(reply.size(), 2u);
    Message err = decode(reply);
    EXPECT_EQ(err.type, MessageType::Error);
    EXPECT_EQ(err.get("code"), codes[i]);
  }
  // The same hub still serves a well-behaved participant.
  auto peer = std::async(std::launch::async, [&] {
    Link link(hub.endpoint(), "dem", "dem", fast());
    return link.handshake().get("run_id");
  });
  EXPECT_EQ(expect_message(hub).message.type, MessageType::Hello);
  hub.send("dem", welcome());
  EXPECT_EQ(peer.get(), "test");
}

TEST(Hub, FramesOverTheSocketLimitAreDroppedWithoutHarm) {
  TransportOptions o = fast();
  o.limits.max_message_bytes = 4096;
  Hub hub(scp_test::fresh_ipc("big"), o);
  zmq::context_t ctx;
  zmq::socket_t raw(ctx, zmq::socket_type::dealer);
  raw.set(zmq::sockopt::linger, 0);
  raw.connect(hub.endpoint());
  send_frames(raw, {"SCP/1", std::string(100000, 'x')});
  // ZMQ_MAXMSGSIZE: libzmq drops the connection before allocating; nothing reaches cosim.
  EXPECT_FALSE(hub.receive(300ms));
  Link link(hub.endpoint(), "dem", "dem", o);
  link.send(Message(MessageType::Hello, "dem"));
  EXPECT_EQ(expect_message(hub).message.type, MessageType::Hello);
  // Under the socket limit but over the message limit: ERROR(oversize).
  Message m(MessageType::Porosity, "dem");
  m.add(Array::f64("porosity", std::vector<double>(400, 0.5)));
  m.add(Array::f64("more", std::vector<double>(400, 0.5)));
  link.send(m);
  auto in = expect_message(hub);
  EXPECT_EQ(in.message.get("code"), "oversize");
}

TEST(Link, GarbageFromCosimIsAnsweredAndThrown) {
  zmq::context_t ctx;
  zmq::socket_t router(ctx, zmq::socket_type::router);
  router.set(zmq::sockopt::linger, 0);
  const std::string ep = scp_test::fresh_ipc("lg");
  router.bind(ep);
  Link link(ep, "dem", "dem", fast(0.1, 5.0));
  link.send(Message(MessageType::Hello, "dem"));
  auto hello = recv_frames(router, 2000);
  ASSERT_GE(hello.size(), 3u);
  const std::string identity = hello[0];
  send_frames(router, {identity, "SCP/1",
                       "type=PRESSURE\nsender=cosim\nwindow=0\ntime=0\n"
                       "array=pressure f64 3\n",
                       std::string(16, '\0')});
  try {
    link.receive_for(2000ms);
    ADD_FAILURE() << "garbage accepted";
  } catch (const ProtocolError& e) {
    EXPECT_EQ(e.code(), "length_mismatch");
  }
  // The Link told cosim (heartbeats may come first).
  for (int i = 0; i < 50; ++i) {
    auto f = recv_frames(router, 200);
    if (f.size() < 3) {
      continue;
    }
    Message m = decode({f.begin() + 1, f.end()});
    if (m.type == MessageType::Heartbeat) {
      continue;
    }
    EXPECT_EQ(m.type, MessageType::Error);
    EXPECT_EQ(m.get("code"), "length_mismatch");
    return;
  }
  ADD_FAILURE() << "no ERROR reached cosim";
}

} // namespace
