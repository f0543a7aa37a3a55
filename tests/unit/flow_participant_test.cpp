// flow_solver's participant dialog against a Hub that plays cosim and the DEM: HELLO/WELCOME,
// MESH (hash checked), POROSITY -> PRESSURE with fluxes that match Thiem on the ring mesh, a
// NaN porosity answered by ERROR naming the triangle, then BYE.

#include "coupler/coupling_mesh.hpp"
#include "coupler/transport.hpp"
#include "flow/flow_config.hpp"
#include "flow/flow_participant.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <limits>
#include <numbers>
#include <thread>

namespace {

using namespace std::chrono_literals;

/// The next message, or the participant's own exception if it stopped instead of answering.
coupler::Hub::Incoming next(coupler::Hub& hub, std::future<int>& participant) {
  for (int i = 0; i < 200; ++i) {
    if (auto in = hub.receive(100ms)) {
      return *in;
    }
    if (participant.wait_for(0s) == std::future_status::ready) {
      throw std::runtime_error("participant returned " + std::to_string(participant.get()) +
                               " instead of answering");
    }
  }
  throw std::runtime_error("participant silent for 20 s");
}

TEST(FlowParticipant, AnswersPorosityWithPressureAndReportsBadTriangles) {
  // Arrange
  const auto dir =
      std::filesystem::temp_directory_path() / ("flow_participant_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string endpoint = "ipc://" + (dir / "c.ipc").string();
  const flow::FlowConfig config = flow::parse_flow_config(R"(
schema = 1
[case]
name = "t"
[coupling]
windows = 1
[flow]
thickness = 1.0
viscosity = 1.0e-3
[flow.mesh]
kind = "rings"
well_radius = 0.01
outer_radius = 0.1
n_rings = 12
n_sectors = 32
[flow.boundary.outer]
pressure = 1.0e5
[flow.boundary.well]
pressure = 0.0
[flow.permeability]
law = "constant"
value = 1.0e-12
[flow.solver]
type = "cg_amg"
rtol = 1.0e-12
)",
                                                          "case.toml", dir);
  coupler::Hub hub(endpoint);
  coupler::ParticipantArgs args{endpoint, "fluid", dir / "case.toml", dir, {}, {}};
  auto participant =
      std::async(std::launch::async, [&] { return flow::run_participant(args, config); });

  // Act + Assert: the dialog, step by step.
  auto hello = next(hub, participant);
  ASSERT_EQ(hello.message.type, coupler::MessageType::Hello);
  EXPECT_EQ(hello.peer, "fluid");
  EXPECT_EQ(hello.message.get("role"), "fluid");
  coupler::Message welcome(coupler::MessageType::Welcome, "cosim");
  welcome.set("run_id", std::string("test"));
  welcome.set("windows", std::int64_t{2});
  welcome.set("exchange_every", std::int64_t{1});
  welcome.set("heartbeat_interval", 0.2);
  welcome.set("peer_timeout", 20.0);
  hub.send("fluid", welcome);

  auto mesh_in = next(hub, participant);
  ASSERT_EQ(mesh_in.message.type, coupler::MessageType::Mesh);
  const coupler::CouplingMesh mesh = coupler::read_mesh_message(mesh_in.message);
  ASSERT_EQ(mesh.tag_names, (std::vector<std::string>{"well", "outer"}));

  coupler::PorosityData phi{std::vector<double>(mesh.n_triangles(), 0.3), {}};
  hub.send("fluid", coupler::make_porosity_message(phi, 0, 0.0, "dem"));
  auto reply = next(hub, participant);
  ASSERT_EQ(reply.message.type, coupler::MessageType::Pressure);
  EXPECT_EQ(reply.message.window, 0);
  const auto p = coupler::read_pressure_message(reply.message, mesh.n_nodes(), mesh.n_tags());
  // Thiem at the nodes of the log-graded rings: exact up to the CG tolerance (1e-12 relative
  // residual, times a condition number ~1e3 for this small mesh).
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const double r = std::hypot(mesh.xy[2 * i], mesh.xy[2 * i + 1]);
    EXPECT_NEAR(p.pressure[i], 1.0e5 * std::log(r / 0.01) / std::log(10.0), 1e-6);
  }
  EXPECT_GT(p.flux[0], 0.0);                                 // into the well = out of the domain
  EXPECT_NEAR(p.flux[0] + p.flux[1], 0.0, 1e-9 * p.flux[0]); // CG tolerance, reaction sum
  EXPECT_TRUE(p.stats.count("iterations"));
  EXPECT_LE(p.stats.at("residual"), 1e-12);

  phi.porosity[5] = std::numeric_limits<double>::quiet_NaN();
  hub.send("fluid", coupler::make_porosity_message(phi, 1, 1.0, "dem"));
  auto error = next(hub, participant);
  ASSERT_EQ(error.message.type, coupler::MessageType::Error);
  EXPECT_NE(error.message.get("text").find("triangle 5"), std::string::npos)
      << error.message.get("text");

  hub.send("fluid", coupler::Message(coupler::MessageType::Bye, "cosim"));
  auto bye = next(hub, participant);
  EXPECT_EQ(bye.message.type, coupler::MessageType::Bye);
  ASSERT_EQ(participant.wait_for(20s), std::future_status::ready);
  EXPECT_EQ(participant.get(), 0);
  EXPECT_TRUE(std::filesystem::exists(dir / "flow.h5"));
  std::filesystem::remove_all(dir);
}

} // namespace

namespace {

// flow.update = "on_change": a window whose porosity moved less than update_tolerance gets the
// last pressure back without a solve; a larger change is solved.
TEST(FlowParticipant, OnChangeReusesThePressureForSmallPorosityChanges) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("flow_participant_oc_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string endpoint = "ipc://" + (dir / "c.ipc").string();
  const flow::FlowConfig config = flow::parse_flow_config(R"(
schema = 1
[case]
name = "t"
[coupling]
windows = 1
[flow]
update = "on_change"
update_tolerance = 0.01
[flow.mesh]
kind = "rings"
n_rings = 6
n_sectors = 16
[flow.boundary.outer]
pressure = 1.0e5
[flow.boundary.well]
pressure = 0.0
[flow.solver]
type = "direct"
)",
                                                          "case.toml", dir);
  coupler::Hub hub(endpoint);
  coupler::ParticipantArgs args{endpoint, "fluid", dir / "case.toml", dir, {}, {}};
  auto participant =
      std::async(std::launch::async, [&] { return flow::run_participant(args, config); });
  ASSERT_EQ(next(hub, participant).message.type, coupler::MessageType::Hello);
  coupler::Message welcome(coupler::MessageType::Welcome, "cosim");
  welcome.set("windows", std::int64_t{3});
  hub.send("fluid", welcome);
  const auto mesh = coupler::read_mesh_message(next(hub, participant).message);

  auto exchange = [&](double phi, std::int64_t window) {
    coupler::PorosityData d{std::vector<double>(mesh.n_triangles(), phi), {}};
    hub.send("fluid", coupler::make_porosity_message(d, window, 0.0, "dem"));
    auto in = next(hub, participant);
    EXPECT_EQ(in.message.type, coupler::MessageType::Pressure);
    return coupler::read_pressure_message(in.message, mesh.n_nodes(), mesh.n_tags());
  };
  const auto first = exchange(0.30, 0);
  const auto small = exchange(0.305, 1); // |dphi| = 0.005 < 0.01: reused
  EXPECT_EQ(small.stats.count("reused_solution"), 1u);
  EXPECT_EQ(small.flux, first.flux);
  const auto large = exchange(0.35, 2); // 0.05 > 0.01: solved, k grew, so did the flux
  EXPECT_GT(large.flux[0], 1.1 * first.flux[0]);

  hub.send("fluid", coupler::Message(coupler::MessageType::Bye, "cosim"));
  EXPECT_EQ(next(hub, participant).message.type, coupler::MessageType::Bye);
  EXPECT_EQ(participant.get(), 0);
  std::filesystem::remove_all(dir);
}

} // namespace
