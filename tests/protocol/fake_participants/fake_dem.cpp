// fake_dem: a solver dummy for the DEM side (test double, never run by `make run`).
// Follows the dialog of coupler/PROTOCOL.md: HELLO -> WELCOME, MESH -> READY (hash computed
// here), then POROSITY(k) / PRESSURE(k) for k = 0 .. N-1, the final POROSITY(N), BYE.
//
// The porosity is a plausible, deterministic erosion pattern: phi_e = phi0 + (phi_max - phi0)
// (k / N) exp(-d_e / l), d_e the distance of triangle e's centroid from the mesh's bounding-box
// centre (the well of an annulus), l a fifth of the box size. The totals close the checks exactly:
//   totals.solid_area     = sum_e (1 - phi_e) A_e                     (m^2)
//   totals.removed_area   = solid_area(window 0) - solid_area          (m^2)
//   totals.n_initial      = --particles (the initial count)
//   totals.n_particles    = round(solid_area / a_p), a_p = solid_area(0) / n_initial
//   totals.n_removed      = n_initial - n_particles (all "produced"; none leaves the domain)
//   totals.n_left         = 0
//   totals.thickness      = --thickness (m)
//   totals.fluid_force_x/y = the force applied over window k-1 (0 at k = 0), N per --thickness:
//                            -t sum_e S_e grad(p)_e with S_e = (1 - phi_e) A_e from POROSITY(k-1)
//                            and p from PRESSURE(k-1), so cosim can check action-reaction.
//
// Sample runs:
//   fake_dem --cosim ipc:///tmp/run/cosim.ipc --name dem --case c.toml --out /tmp/run
//   fake_dem --step-seconds 0.01 --bad-porosity-at-window 2 --cosim ... --name dem
//   fake_dem --wrong-hash --cosim ... --name dem
#include "fake_common.hpp"

int main(int argc, char** argv) {
  CLI::App app{"fake_dem: solver dummy for the DEM participant"};
  coupler::ParticipantArgs args;
  args.name = "dem";
  fake::Faults faults;
  int bad_porosity_at = -1;
  bool wrong_hash = false;
  double step_seconds = 0.0;
  double dt = 1.0e-5;     // s, DEM step when WELCOME gives none
  double thickness = 1.0; // m
  double phi0 = 0.3, phi_max = 0.9;
  int particles = 2000;
  fake::add_participant_args(app, args);
  faults.add_to(app);
  app.add_option("--bad-porosity-at-window", bad_porosity_at, "send a NaN porosity at window K");
  app.add_flag("--wrong-hash", wrong_hash, "answer MESH with a READY carrying a wrong hash");
  app.add_option("--step-seconds", step_seconds, "s of 'computing' per window");
  app.add_option("--dt", dt, "s, DEM time step (WELCOME's dt wins)");
  app.add_option("--thickness", thickness, "m, out-of-plane thickness");
  app.add_option("--phi0", phi0, "initial porosity");
  app.add_option("--phi-max", phi_max, "porosity reached at the well at the last window");
  app.add_option("--particles", particles, "initial particle count");
  CLI11_PARSE(app, argc, argv);

  const std::string who = "fake_dem " + args.name;
  return fake::run_reporting(who, [&] {
    coupler::Participant coupling(args, "dem", {{"totals", "1"}, {"fluid_force", "1"}});
    const coupler::Message& welcome = coupling.welcome();
    const auto n_windows = welcome.get_i64("windows");
    const auto every = welcome.has("exchange_every") ? welcome.get_i64("exchange_every") : 1;
    if (welcome.has("dt")) {
      dt = welcome.get_f64("dt");
    }

    // 2. Mesh agreement (a wrong hash on purpose goes round the Participant's READY).
    coupler::CouplingMesh mesh;
    if (wrong_hash) {
      coupler::Message mesh_msg = coupling.link().receive();
      mesh = coupler::read_mesh_message(mesh_msg);
      coupler::Message ready(coupler::MessageType::Ready, args.name);
      std::string hash = coupler::mesh_hash_hex(mesh);
      hash[0] = hash[0] == '0' ? '1' : '0';
      ready.set("hash", hash);
      coupling.link().send(ready);
    } else {
      mesh = coupling.receive_mesh();
    }

    // Geometry the porosity pattern and the force need.
    const auto areas = mesh.triangle_areas();
    double xmin = mesh.xy[0], xmax = xmin, ymin = mesh.xy[1], ymax = ymin;
    for (std::size_t n = 0; n < mesh.n_nodes(); ++n) {
      xmin = std::min(xmin, mesh.xy[2 * n]);
      xmax = std::max(xmax, mesh.xy[2 * n]);
      ymin = std::min(ymin, mesh.xy[2 * n + 1]);
      ymax = std::max(ymax, mesh.xy[2 * n + 1]);
    }
    const double cx = 0.5 * (xmin + xmax), cy = 0.5 * (ymin + ymax);
    const double length = 0.2 * std::max(xmax - xmin, ymax - ymin);
    std::vector<double> distance(mesh.n_triangles());
    for (std::size_t e = 0; e < distance.size(); ++e) {
      double x = 0, y = 0;
      for (int v = 0; v < 3; ++v) {
        x += mesh.xy[2 * mesh.triangles[3 * e + v]] / 3;
        y += mesh.xy[2 * mesh.triangles[3 * e + v] + 1] / 3;
      }
      distance[e] = std::hypot(x - cx, y - cy);
    }
    auto porosity_at = [&](std::int64_t k) {
      std::vector<double> phi(mesh.n_triangles());
      const double s =
          static_cast<double>(k) / static_cast<double>(std::max<std::int64_t>(n_windows, 1));
      for (std::size_t e = 0; e < phi.size(); ++e) {
        phi[e] = phi0 + (phi_max - phi0) * s * std::exp(-distance[e] / length);
      }
      return phi;
    };
    auto solid_area = [&](const std::vector<double>& phi) {
      double s = 0;
      for (std::size_t e = 0; e < phi.size(); ++e) {
        s += (1 - phi[e]) * areas[e];
      }
      return s;
    };
    const double solid0 = solid_area(porosity_at(0));
    const double particle_area = solid0 / particles;

    // 3. The window loop; window N is the final state (POROSITY only).
    double force_x = 0, force_y = 0;
    for (std::int64_t k = 0; k <= n_windows; ++k) {
      const double t_k = static_cast<double>(k * every) * dt;
      if (faults.strike(coupling.link(), k, who)) {
        coupling.finalize(); // garbage sent: wait for cosim's verdict (BYE, or ERROR: status 2)
        return;
      }
      coupler::PorosityData d;
      d.porosity = porosity_at(k);
      const double solid = solid_area(d.porosity);
      const double n_remaining = std::round(solid / particle_area);
      d.totals = {{"solid_area", solid},
                  {"removed_area", solid0 - solid},
                  {"n_initial", static_cast<double>(particles)},
                  {"n_particles", n_remaining},
                  {"n_removed", particles - n_remaining},
                  {"n_left", 0.0},
                  {"thickness", thickness},
                  {"fluid_force_x", force_x},
                  {"fluid_force_y", force_y}};
      if (k == bad_porosity_at) {
        d.porosity[d.porosity.size() / 2] = std::nan("");
      }
      coupling.send_porosity(coupler::make_porosity_message(d, k, t_k, args.name));
      if (k == n_windows) {
        break;
      }

      const std::optional<coupler::Message> answer = coupling.receive_pressure();
      if (!answer) {
        return; // cosim said BYE (answered)
      }
      const coupler::Message& m = *answer;
      const auto p = coupler::read_pressure_message(m, mesh.n_nodes(), mesh.n_tags());
      if (m.window != k) {
        throw coupler::ProtocolError("unexpected", "PRESSURE for window " +
                                                       std::to_string(m.window) + " in window " +
                                                       std::to_string(k));
      }
      // F = -t sum_e S_e grad(p)_e, grad p of the linear triangle.
      force_x = force_y = 0;
      for (std::size_t e = 0; e < mesh.n_triangles(); ++e) {
        const int a = mesh.triangles[3 * e], b = mesh.triangles[3 * e + 1],
                  c = mesh.triangles[3 * e + 2];
        const double xa = mesh.xy[2 * a], ya = mesh.xy[2 * a + 1];
        const double xb = mesh.xy[2 * b], yb = mesh.xy[2 * b + 1];
        const double xc = mesh.xy[2 * c], yc = mesh.xy[2 * c + 1];
        const double two_a = 2 * areas[e];
        const double gx =
            (p.pressure[a] * (yb - yc) + p.pressure[b] * (yc - ya) + p.pressure[c] * (ya - yb)) /
            two_a;
        const double gy =
            (p.pressure[a] * (xc - xb) + p.pressure[b] * (xa - xc) + p.pressure[c] * (xb - xa)) /
            two_a;
        const double s_e = (1 - d.porosity[e]) * areas[e];
        force_x -= thickness * s_e * gx;
        force_y -= thickness * s_e * gy;
      }
      if (step_seconds > 0) {
        std::this_thread::sleep_for(std::chrono::duration<double>(step_seconds));
      }
    }
    // 4. Wait for BYE.
    coupling.finalize();
  });
}
