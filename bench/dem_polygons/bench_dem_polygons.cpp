// Cost of polygon contacts beside discs: the same dense periodic hexagonal lattice (every grain
// pressed against its six neighbours, 0.5 % closer than touching) once with regular hexagons
// and once with discs of the hexagons' inscribed radius, the same law, dt and steps, one
// thread. Prints particle-steps per second for both, the cost per polygon-polygon contact
// evaluation, and their ratio; then what a simulated second costs each at its own automatic
// time step (the run's wall time per step over safety 0.1 x dt_crit, which for polygons also
// counts the normal force's lever arm, System::choose_time_step). With THREADS > 1 the
// polygons run again on that many threads (the kernel's contacts as tasks of the team): the
// speed-up, and whether the end state is bitwise the one-thread state.
//
// Then the hexagons again at random orientations on a wider lattice (the general case: vertex
// to edge contacts, near pairs that do not touch): the cost per touching contact.
//
// Usage: bench_dem_polygons [nx] [ny] [steps] [threads]   defaults 100 100 200 1 (10,000 grains)

#include "dem/superquadric.hpp"
#include "dem/system.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <vector>

namespace {

using namespace dem;

struct Figure {
  double particle_steps_per_s = 0.0;
  double force_seconds = 0.0;
  double contacts = 0.0;         // touching pairs at the end
  double seconds_per_step = 0.0; // s of wall
  double dt_crit = 0.0;          // s, the scene's automatic critical step
  std::vector<double> state;     // x, y, theta, omega at the end, for the bitwise comparison
};

// `disordered`: the hexagons at random orientations on the lattice widened so that
// neighbours' centres are 1.9 r apart (between the 1.73 r of two faces and the 2 r of two
// vertices): a pair touches when the two supports along its line sum to more, ~half of them,
// vertex to edge or vertex to vertex, up to 0.1 r deep.
Figure run(bool polygons, int nx, int ny, int steps, int threads = 1, bool disordered = false) {
  const double r_vertex = 1.0e-3;                                   // m, hexagon circumradius
  const double h = r_vertex * std::cos(std::numbers::pi / 6.0);     // m, apothem
  const double f = disordered ? 1.9 * r_vertex / (2.0 * h) : 0.995; // lattice scale
  const double dxl = 1.5 * r_vertex * f, dyl = 2.0 * h * f;         // m
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi);
  Particles p;
  if (polygons) {
    p.polygons.push_back(Superquadric{r_vertex, r_vertex, 2.0, 6, 0.0}.polygon());
  }
  std::int64_t id = 0;
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < ny; ++j) {
      const double x = (i + 0.5) * dxl, y = (j + 0.25 + (i % 2 ? 0.5 : 0.0)) * dyl;
      if (polygons) {
        p.add_polygon(id++, 0, x, y, disordered ? angle(rng) : 0.0, 2650.0, 1e-3);
      } else {
        p.add_disc(id++, x, y, h, 2650.0, 1e-3);
      }
    }
  }
  ContactLaw law;
  law.kn = 1.0e4;
  law.damping = DampingModel::Restitution;
  law.restitution = 0.5;
  law.tangential = TangentialModel::LinearHistory;
  law.kt = 0.5e4;
  law.mu = 0.5;
  Settings set;
  set.thickness = 1e-3;
  set.dt = 1.0e-7; // s, the same for both (below both critical steps)
  set.threads = threads;
  set.overlap_tolerance = 0.02;
  const Domain dom{0.0, nx * dxl, 0.0, ny * dyl, true, true};
  System s(std::move(p), {}, dom, law, set);
  s.setup();
  const auto t0 = std::chrono::steady_clock::now();
  s.run(steps);
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Figure out;
  out.particle_steps_per_s = static_cast<double>(nx) * ny * steps / sec;
  out.force_seconds = s.seconds_forces;
  out.contacts = static_cast<double>(s.contacts().size());
  out.seconds_per_step = sec / steps;
  out.dt_crit = s.dt_crit();
  const Particles& q = s.particles();
  for (const auto* v : {&q.x, &q.y, &q.theta, &q.omega}) {
    out.state.insert(out.state.end(), v->begin(), v->end());
  }
  return out;
}

} // namespace

int main(int argc, char** argv) {
  const int nx = argc > 1 ? std::atoi(argv[1]) : 100;
  const int ny = argc > 2 ? std::atoi(argv[2]) : 100;
  const int steps = argc > 3 ? std::atoi(argv[3]) : 200;
  const int threads = argc > 4 ? std::atoi(argv[4]) : 1;
  if (nx < 4 || nx % 2 || ny < 4 || steps < 1 || threads < 1) {
    std::fprintf(stderr, "usage: bench_dem_polygons [nx (even, >= 4)] [ny >= 4] [steps >= 1] "
                         "[threads >= 1]\n");
    return 2;
  }
  const Figure disc = run(false, nx, ny, steps);
  const Figure poly = run(true, nx, ny, steps);
  const double n = static_cast<double>(nx) * ny;
  // Every grain has six neighbours in the lattice: 3 n pairs, all touching.
  const double pairs = 3.0 * n;
  std::printf("grains %d, steps %d, pairs in contact %.0f (lattice: %.0f)\n", nx * ny, steps,
              poly.contacts, pairs);
  std::printf("discs    particle-steps/s: %.4g  (force time per contact %.3g ns)\n",
              disc.particle_steps_per_s, 1e9 * disc.force_seconds / (pairs * steps));
  std::printf("polygons particle-steps/s: %.4g  (force time per polygon-polygon contact %.3g ns)\n",
              poly.particle_steps_per_s, 1e9 * poly.force_seconds / (pairs * steps));
  std::printf("ratio polygons/discs particle-steps/s: %.4g\n",
              poly.particle_steps_per_s / disc.particle_steps_per_s);
  // A simulated second at each scene's automatic dt (safety 0.1, the default): the step's cost
  // times the steps it takes.
  const double safety = 0.1;
  const double disc_cost = disc.seconds_per_step / (safety * disc.dt_crit);
  const double poly_cost = poly.seconds_per_step / (safety * poly.dt_crit);
  std::printf("automatic dt_crit: discs %.4g s, polygons %.4g s (ratio %.3g)\n", disc.dt_crit,
              poly.dt_crit, poly.dt_crit / disc.dt_crit);
  std::printf("wall per simulated second at 0.1 dt_crit: discs %.4g s, polygons %.4g s (ratio "
              "%.3g)\n",
              disc_cost, poly_cost, poly_cost / disc_cost);
  (void)n;
  // The general case: random orientations, most contacts vertex to edge, near pairs that do
  // not touch still clipped (their cost is counted per touching contact).
  const Figure mixed = run(true, nx, ny, steps, 1, true);
  std::printf("disordered hexagons (random orientations, centres 1.9 r apart): touching pairs "
              "%.0f of %.0f neighbour pairs, force time per touching contact %.3g ns, "
              "particle-steps/s %.4g\n",
              mixed.contacts, pairs, 1e9 * mixed.force_seconds / (mixed.contacts * steps),
              mixed.particle_steps_per_s);
  if (threads > 1) {
    const Figure team = run(true, nx, ny, steps, threads);
    std::printf("polygons on %d threads: particle-steps/s %.4g, %.3gx one thread; end state "
                "%s\n",
                threads, team.particle_steps_per_s,
                team.particle_steps_per_s / poly.particle_steps_per_s,
                team.state == poly.state ? "bitwise the same" : "DIFFERS");
    return team.state == poly.state ? 0 : 1;
  }
  return 0;
}
