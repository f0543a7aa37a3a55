// coupler::Participant against a Hub in this process playing cosim: each side's dialog
// (HELLO/WELCOME, the mesh agreement, the windows, BYE at any point answered with reason=done),
// a POROSITY that fails its checks or a stray message answered with ERROR without ending the
// run, and the DEM's timing stamps. The Python twin is test_participant.py.
#include "coupler/coupling_mesh.hpp"
#include "coupler/participant.hpp"
#include "coupler/transport.hpp"

#include <gtest/gtest.h>

#include <future>
#include <unistd.h>

namespace {

using namespace coupler;
using namespace std::chrono_literals;

std::string fresh_ipc() {
  static int n = 0;
  return "ipc:///tmp/scp-cpart-" + std::to_string(getpid()) + "-" + std::to_string(++n) + ".ipc";
}

CouplingMesh square() {
  CouplingMesh m;
  m.xy = {0, 0, 1, 0, 1, 1, 0, 1};
  m.triangles = {0, 1, 2, 0, 2, 3};
  m.boundary_edges = {3, 0, 1, 2};
  m.edge_tags = {0, 1};
  m.tag_names = {"left", "right"};
  return m;
}

Message next(Hub& hub) {
  for (int i = 0; i < 30; ++i) {
    if (auto in = hub.receive(100ms)) {
      return in->message;
    }
  }
  throw std::runtime_error("nothing from the participant");
}

void welcome(Hub& hub, const std::string& peer) {
  Message w(MessageType::Welcome, "cosim");
  w.set("windows", std::int64_t{2});
  w.set("exchange_every", std::int64_t{10});
  w.set("heartbeat_interval", 0.1);
  w.set("peer_timeout", 2.0);
  hub.send(peer, w);
}

TEST(Participant, FluidSideDialogRefusalsAndBye) {
  const CouplingMesh mesh = square();
  Hub hub(fresh_ipc());
  ParticipantArgs args;
  args.endpoint = hub.endpoint();
  args.name = "fluid";
  auto fluid = std::async(std::launch::async, [&] {
    Participant p(args, "fluid", {{"steady", "1"}});
    p.publish_mesh(mesh);
    std::vector<std::int64_t> windows;
    while (auto w = p.receive_porosity(mesh.n_triangles())) {
      windows.push_back(w->window);
      PressureData d;
      d.pressure = {1.0, 2.0, 3.0, 4.0};
      d.flux = {-0.5, 0.5};
      d.stats = {{"iterations", 3.0}};
      p.send_pressure(d);
    }
    EXPECT_FALSE(p.ongoing());
    return windows;
  });
  const Message hello = next(hub);
  ASSERT_EQ(hello.type, MessageType::Hello);
  EXPECT_EQ(hello.get("capability.steady"), "1");
  welcome(hub, "fluid");
  const Message m = next(hub);
  ASSERT_EQ(m.type, MessageType::Mesh);
  EXPECT_EQ(m.get("hash"), mesh_hash_hex(mesh));
  // A stray message: ERROR unexpected, and the participant waits on.
  hub.send("fluid", Message(MessageType::Ready, "cosim"));
  Message err = next(hub);
  EXPECT_EQ(err.type, MessageType::Error);
  EXPECT_EQ(err.get("code"), "unexpected");
  // A POROSITY of the wrong length: ERROR for its window, the run goes on.
  PorosityData bad;
  bad.porosity = {0.3};
  hub.send("fluid", make_porosity_message(bad, 0, 0.0, "cosim"));
  err = next(hub);
  EXPECT_EQ(err.type, MessageType::Error);
  EXPECT_EQ(err.get("code"), "length_mismatch");
  EXPECT_EQ(err.window, 0);
  PorosityData good;
  good.porosity = {0.3, 0.4};
  hub.send("fluid", make_porosity_message(good, 0, 0.25, "cosim"));
  const Message pressure = next(hub);
  ASSERT_EQ(pressure.type, MessageType::Pressure);
  EXPECT_EQ(pressure.window, 0);
  EXPECT_EQ(pressure.time, 0.25);
  EXPECT_EQ(read_pressure_message(pressure, 4, 2).flux, (std::vector<double>{-0.5, 0.5}));
  Message bye(MessageType::Bye, "cosim");
  bye.set("reason", std::string("done"));
  hub.send("fluid", bye);
  const Message answer = next(hub);
  EXPECT_EQ(answer.type, MessageType::Bye);
  EXPECT_EQ(answer.get("reason"), "done");
  EXPECT_EQ(fluid.get(), (std::vector<std::int64_t>{0}));
}

TEST(Participant, DemSideMeshAgreementStampsAndByeInPlaceOfPressure) {
  const CouplingMesh mesh = square();
  Hub hub(fresh_ipc());
  ParticipantArgs args;
  args.endpoint = hub.endpoint();
  args.name = "dem";
  auto dem = std::async(std::launch::async, [&] {
    Participant p(args, "dem");
    const CouplingMesh got = p.receive_mesh();
    PorosityData d;
    d.porosity = {0.3, 0.3};
    p.send_porosity(make_porosity_message(d, 0, 0.0, "dem"));
    const auto first = p.receive_pressure();
    p.send_porosity(make_porosity_message(d, 1, 1e-3, "dem"));
    const auto second = p.receive_pressure(); // cosim says BYE instead
    EXPECT_TRUE(first.has_value());
    EXPECT_FALSE(second.has_value());
    EXPECT_FALSE(p.ongoing());
    return got.n_triangles();
  });
  ASSERT_EQ(next(hub).type, MessageType::Hello);
  welcome(hub, "dem");
  hub.send("dem", make_mesh_message(mesh, "cosim"));
  const Message ready = next(hub);
  ASSERT_EQ(ready.type, MessageType::Ready);
  EXPECT_EQ(ready.get("hash"), mesh_hash_hex(mesh));
  const Message p0 = next(hub);
  const double sent_at = p0.get_f64("stats.sent_at");
  EXPECT_LT(std::abs(sent_at - clock_seconds()), 5.0); // the same steady clock
  EXPECT_FALSE(p0.has("stats.pressure_at"));           // no PRESSURE yet
  PressureData answer;
  answer.pressure = {0, 0, 0, 0};
  answer.flux = {0, 0};
  hub.send("dem", make_pressure_message(answer, 0, 0.0, "fluid"));
  const Message p1 = next(hub);
  EXPECT_GE(p1.get_f64("stats.pressure_at"), sent_at);
  EXPECT_GE(p1.get_f64("stats.sent_at"), p1.get_f64("stats.pressure_at"));
  Message bye(MessageType::Bye, "cosim");
  bye.set("reason", std::string("interrupted"));
  hub.send("dem", bye);
  const Message reply = next(hub);
  EXPECT_EQ(reply.type, MessageType::Bye);
  EXPECT_EQ(reply.get("reason"), "done");
  EXPECT_EQ(dem.get(), 2u);
}

TEST(Participant, ARoleOtherThanDemOrFluidIsRefused) {
  ParticipantArgs args;
  args.endpoint = fresh_ipc();
  args.name = "x";
  EXPECT_THROW(Participant(args, "solid"), std::invalid_argument);
}

} // namespace
