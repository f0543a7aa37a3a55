// A C++ Hub talking to a Python Link (echo_peer.py) in another process: MESH, POROSITY and
// PRESSURE with arrays, compared bit for bit; heartbeats keeping a slow peer alive; a
// SIGSTOPped peer declared dead after peer_timeout. (test_cross_process.py does the mirror
// image: a Python Hub and the C++ scp_echo_peer.)
#include "child_process.hpp"

#include "coupler/coupling_mesh.hpp"
#include "coupler/transport.hpp"

#include <gtest/gtest.h>

#include <random>

namespace {

using namespace coupler;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// Short timeouts so a dead peer is found quickly: 0.2 s heartbeat, 1.5 s peer timeout.
constexpr double kHeartbeat = 0.2;
constexpr double kTimeout = 1.5;

TransportOptions options() {
  TransportOptions o;
  o.heartbeat_interval = kHeartbeat;
  o.peer_timeout = kTimeout;
  return o;
}

// A jittered 2x2-cell square mesh: coordinates with all 52 mantissa bits in use.
CouplingMesh jittered_mesh(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> jitter(-0.1, 0.1);
  CouplingMesh m;
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      const bool inner = i == 1 && j == 1;
      m.xy.push_back(i + (inner ? jitter(rng) : 0.0));
      m.xy.push_back(j + (inner ? jitter(rng) : 0.0));
    }
  }
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 2; ++i) {
      int a = 3 * j + i, b = a + 1, c = a + 4, d = a + 3;
      m.triangles.insert(m.triangles.end(), {a, b, c, a, c, d});
    }
  }
  m.boundary_edges = {0, 1, 1, 2, 2, 5, 5, 8, 8, 7, 7, 6, 6, 3, 3, 0};
  m.edge_tags = {0, 0, 1, 1, 0, 0, 2, 2};
  m.tag_names = {"wall", "outlet", "inlet"};
  return m;
}

struct Peer {
  Hub hub{scp_test::fresh_ipc("xp"), options()};
  std::unique_ptr<scp_test::ChildProcess> child;

  explicit Peer(std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {
        scp_test::python(), scp_test::source("tests/protocol/echo_peer.py"),
        "--cosim",          hub.endpoint(),
        "--name",           "fluid"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    child = std::make_unique<scp_test::ChildProcess>(argv, std::vector{scp_test::python_env()});
    auto hello = next(10000ms); // Python start-up on a loaded machine
    EXPECT_EQ(hello.message.type, MessageType::Hello);
    EXPECT_EQ(hello.peer, "fluid");
    Message w(MessageType::Welcome, "cosim");
    w.set("heartbeat_interval", kHeartbeat);
    w.set("peer_timeout", kTimeout);
    hub.send("fluid", w);
  }
  Hub::Incoming next(std::chrono::milliseconds t = 5000ms) {
    auto in = hub.receive(t);
    if (!in) {
      throw std::runtime_error("no message from the Python peer");
    }
    if (in->message.type == MessageType::Error) {
      throw std::runtime_error("ERROR: " + in->message.get("text"));
    }
    return *in;
  }
  void bye() {
    hub.send("fluid", Message(MessageType::Bye, "cosim"));
    EXPECT_EQ(next().message.type, MessageType::Bye);
    auto status = child->wait_for(5000ms);
    ASSERT_TRUE(status);
    EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0);
  }
};

TEST(CrossProcess, PythonPeerAgreesOnTheMeshHashAndEchoesBitForBit) {
  std::mt19937_64 rng(2026);
  Peer peer;
  auto mesh = jittered_mesh(rng);
  peer.hub.send("fluid", make_mesh_message(mesh, "cosim"));
  auto ready = peer.next();
  ASSERT_EQ(ready.message.type, MessageType::Ready);
  EXPECT_EQ(ready.message.get("hash"), mesh_hash_hex(mesh)); // Python hashed the same bytes

  std::uniform_real_distribution<double> u(0.0, 1.0);
  PorosityData por;
  for (std::size_t e = 0; e < mesh.n_triangles(); ++e) {
    por.porosity.push_back(u(rng));
  }
  por.totals = {{"solid_area", u(rng)}, {"n_particles", 1234}};
  peer.hub.send("fluid", make_porosity_message(por, 5, 5 * 1.1e-4, "cosim"));
  auto echo = peer.next();
  EXPECT_EQ(echo.message.sender, "fluid");
  EXPECT_EQ(echo.message.window, 5);
  EXPECT_EQ(echo.message.time, 5 * 1.1e-4);
  auto back = read_porosity_message(echo.message, mesh.n_triangles());
  EXPECT_EQ(back.porosity, por.porosity); // exact: doubles compared with ==
  EXPECT_EQ(back.totals, por.totals);

  PressureData prs;
  for (std::size_t n = 0; n < mesh.n_nodes(); ++n) {
    prs.pressure.push_back(1e7 * u(rng) - 5e6);
  }
  prs.flux = {-1e-6 * u(rng), 0.0, 3e-300};
  prs.stats = {{"iterations", 17}, {"residual", 1e-13}};
  peer.hub.send("fluid", make_pressure_message(prs, 5, 5 * 1.1e-4, "cosim"));
  auto pback = read_pressure_message(peer.next().message, mesh.n_nodes(), mesh.n_tags());
  EXPECT_EQ(pback.pressure, prs.pressure);
  EXPECT_EQ(pback.flux, prs.flux);
  EXPECT_EQ(pback.stats, prs.stats);
  peer.bye();
}

TEST(CrossProcess, HeartbeatsKeepASlowPythonPeerAlive) {
  // The peer sleeps 0.8 s per message: four heartbeat intervals, about half the peer timeout.
  Peer peer({"--slow-seconds", "0.8"});
  double worst = 0;
  for (int k = 0; k < 2; ++k) {
    Message m(MessageType::Porosity, "cosim");
    m.window = k;
    m.add(Array::f64("porosity", std::vector<double>{0.5}));
    peer.hub.send("fluid", m);
    std::optional<Hub::Incoming> in;
    while (!(in = peer.hub.receive(50ms))) {
      worst = std::max(worst, peer.hub.silence("fluid"));
    }
    EXPECT_EQ(in->message.window, k);
  }
  // Heard every 0.2 s while it slept (0.8 s of silence otherwise); 0.5 s of slack for Python's
  // thread switching on a loaded 2-core machine.
  EXPECT_LT(worst, 0.7);
  EXPECT_LT(worst, kTimeout);
  peer.bye();
}

TEST(CrossProcess, AStoppedPythonPeerIsDeclaredDeadAfterThePeerTimeout) {
  Peer peer({"--hang-at-message", "0"});
  peer.hub.send("fluid", Message(MessageType::Porosity, "cosim"));
  const auto t0 = Clock::now();
  while (peer.hub.silence("fluid") <= kTimeout) {
    EXPECT_FALSE(peer.hub.receive(50ms)) << "a stopped peer sent something";
    ASSERT_LT(Clock::now() - t0, 10s) << "never declared dead";
  }
  const double waited = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_TRUE(peer.child->is_stopped());
  EXPECT_GT(waited, kTimeout - kHeartbeat - 0.05); // heard at most one interval before the stop
  EXPECT_LT(waited, kTimeout + 1.0);               // plus poll slices on a loaded machine
  // The child is SIGKILLed and reaped by ChildProcess.
}

} // namespace
