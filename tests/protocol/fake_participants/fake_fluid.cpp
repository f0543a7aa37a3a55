// fake_fluid: a solver dummy for the fluid side (test double, never run by `make run`).
// Publishes a structured annulus mesh (tags outer, well) and answers each POROSITY(k) with the
// exact steady Darcy answer for a uniform permeability: the Thiem profile
//   p(r) = p_well + (p_outer - p_well) ln(r / r_well) / ln(r_outer / r_well)
// at the nodes, and the fluxes Q_outer = -Q, Q_well = +Q with
//   Q = 2 pi t (k / mu) (p_outer - p_well) / ln(r_outer / r_well)   (m^3/s, + out of domain)
// which balance exactly. k follows the area-weighted mean porosity (Kozeny-Carman), so the
// fluxes move when the DEM's porosity does.
//
// Sample runs (cosim starts it like this; the tests do too):
//   fake_fluid --cells 4 --cosim ipc:///tmp/run/cosim.ipc --name fluid --case c.toml --out /tmp/run
//   fake_fluid --cells 8 --slow-seconds 0.5 --cosim ... --name shadow
//   fake_fluid --hang-at-window 3 --cosim ... --name fluid
#include "fake_common.hpp"

#include <chrono>

int main(int argc, char** argv) {
  CLI::App app{"fake_fluid: solver dummy for the fluid participant"};
  coupler::ParticipantArgs args;
  args.name = "fluid";
  fake::Faults faults;
  int cells = 4;
  double r_well = 0.1, r_outer = 1.0;   // m
  double p_outer = 1.0e6, p_well = 0.0; // Pa
  double thickness = 1.0;               // m
  double viscosity = 1.0e-3;            // Pa s
  double k0 = 1.0e-12;                  // m^2, Kozeny-Carman prefactor
  int bad_pressure_at = -1;
  fake::add_participant_args(app, args);
  faults.add_to(app);
  app.add_option("--cells", cells, "radial cells; 4x as many around (at least 8)")
      ->check(CLI::Range(1, 2000));
  app.add_option("--r-well", r_well, "m");
  app.add_option("--r-outer", r_outer, "m");
  app.add_option("--p-outer", p_outer, "Pa");
  app.add_option("--p-well", p_well, "Pa");
  app.add_option("--thickness", thickness, "m");
  app.add_option("--viscosity", viscosity, "Pa s");
  app.add_option("--k0", k0, "m^2, k = k0 phi^3 / (1 - phi)^2");
  app.add_option("--bad-pressure-at-window", bad_pressure_at, "send a NaN pressure at window K");
  CLI11_PARSE(app, argc, argv);

  const std::string who = "fake_fluid " + args.name;
  return fake::run_reporting(who, [&] {
    const int n_r = cells, n_theta = std::max(8, 4 * cells);
    const coupler::CouplingMesh mesh = fake::annulus(n_r, n_theta, r_well, r_outer);
    const auto areas = mesh.triangle_areas();
    const double log_ratio = std::log(r_outer / r_well);
    std::vector<double> pressure(mesh.n_nodes());
    for (std::size_t n = 0; n < pressure.size(); ++n) {
      const int i = static_cast<int>(n) / n_theta;
      const double r = r_well * std::pow(r_outer / r_well, static_cast<double>(i) / n_r);
      pressure[n] = p_well + (p_outer - p_well) * std::log(r / r_well) / log_ratio;
    }

    coupler::Participant coupling(args, "fluid", {{"model", "thiem"}, {"transient", "0"}});
    coupling.publish_mesh(mesh);
    while (std::optional<coupler::PorosityWindow> w =
               coupling.receive_porosity(mesh.n_triangles())) {
      const auto t0 = std::chrono::steady_clock::now();
      const auto k = w->window;
      if (faults.strike(coupling.link(), k, who)) {
        continue;
      }
      const coupler::PorosityData& por = w->data;
      double area = 0, pore = 0;
      for (std::size_t e = 0; e < areas.size(); ++e) {
        area += areas[e];
        pore += por.porosity[e] * areas[e];
      }
      // Clamped so phi -> 0 and phi -> 1 stay finite.
      const double phi = std::clamp(pore / area, 0.01, 0.99);
      const double k_perm = k0 * phi * phi * phi / ((1 - phi) * (1 - phi));
      const double two_pi = 2.0 * std::acos(-1.0);
      const double q = two_pi * thickness * (k_perm / viscosity) * (p_outer - p_well) / log_ratio;
      coupler::PressureData out;
      out.pressure = pressure;
      if (k == bad_pressure_at) {
        out.pressure[out.pressure.size() / 2] = std::nan("");
      }
      out.flux = {-q, q};
      out.stats = {{"iterations", 1.0},
                   {"residual", 0.0},
                   {"permeability", k_perm},
                   {"storage_change", 0.0},
                   {"solve_seconds",
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
      coupling.send_pressure(out);
    }
  });
}
