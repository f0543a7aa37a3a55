// map_bench: the DEM's per-exchange mapping work on the bench scene, alone (no transport, no
// other process): porosity map + pressure gradients + fluid force, per method and thread count.
//
//   map_bench SCENE.txt [REPS] [METHOD] [THREADS] [cold]
//
// SCENE.txt (written by run.py --map-bench): "n_nodes n_triangles n_particles", then the node
// x y, the triangles' three node indices, and each particle's x y radius, whitespace separated.
// Prints the best and the median ms per exchange over REPS (default 50) repetitions; METHOD
// (exact, bounding_circle, centroid) and THREADS (1 or 2) restrict the table, e.g. for perf;
// `cold` sweeps 16 MB through the caches before each repetition, as the DEM steps of a window
// do before the map in a coupled run.

#include "coupler/coupling_mesh.hpp"
#include "dem/coupling/porosity_map.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  using namespace dem::coupling;
  if (argc < 2) {
    std::cerr << "usage: map_bench SCENE.txt [REPS]\n";
    return 2;
  }
  std::ifstream in(argv[1]);
  std::size_t nn = 0, nt = 0, np = 0;
  if (!(in >> nn >> nt >> np)) {
    std::cerr << "map_bench: " << argv[1] << ": cannot read the header line\n";
    return 2;
  }
  coupler::CouplingMesh mesh;
  mesh.xy.resize(2 * nn);
  mesh.triangles.resize(3 * nt);
  for (auto& v : mesh.xy) {
    in >> v;
  }
  for (auto& v : mesh.triangles) {
    in >> v;
  }
  Shapes s;
  s.x.resize(np), s.y.resize(np), s.radius.resize(np);
  for (std::size_t i = 0; i < np; ++i) {
    in >> s.x[i] >> s.y[i] >> s.radius[i];
  }
  if (!in) {
    std::cerr << "map_bench: " << argv[1] << ": truncated\n";
    return 2;
  }
  const int reps = argc > 2 ? std::stoi(argv[2]) : 50;
  const MeshLocator loc(mesh);
  const auto areas = mesh.triangle_areas();
  std::vector<double> p(nn);
  for (std::size_t k = 0; k < nn; ++k) {
    p[k] = 1e6 * (mesh.xy[2 * k] * mesh.xy[2 * k] + mesh.xy[2 * k + 1] * mesh.xy[2 * k + 1]);
  }
  std::printf("%zu particles, %zu triangles, %d repetitions\n", np, nt, reps);
  std::printf("method           threads  best ms  median ms  us/grain  pieces/grain\n");
  const std::string only_method = argc > 3 ? argv[3] : "";
  const int only_threads = argc > 4 ? std::stoi(argv[4]) : 0;
  const bool cold = argc > 5 && std::string(argv[5]) == "cold";
  std::vector<double> sweep(cold ? 2 * 1024 * 1024 : 0, 1.0); // 16 MB
  double sink = 0.0;
  for (auto method :
       {PorosityMethod::Exact, PorosityMethod::BoundingCircle, PorosityMethod::Centroid}) {
    for (int threads : {1, 2}) {
      if ((!only_method.empty() && only_method != to_string(method)) ||
          (only_threads > 0 && threads != only_threads)) {
        continue;
      }
      CouplingSettings cfg;
      cfg.porosity_map = method;
      cfg.threads = threads;
      // Hints as dem_solver keeps them: the centre triangles of the last exchange.
      Shapes hinted = s;
      hinted.hint = map_porosity(s, loc, areas, cfg).centre_tri;
      std::vector<double> times;
      PorosityMap m;
      for (int r = 0; r < reps; ++r) {
        for (double& v : sweep) { // evict the scene (untimed)
          sink += (v += 1.0);
        }
        const auto t0 = std::chrono::steady_clock::now();
        m = map_porosity(hinted, loc, areas, cfg);
        std::vector<double> fx, fy;
        fluid_forces(hinted, m, pressure_gradients(mesh, p), 1.0, ForceModel::Overlap, 0.7, fx, fy,
                     nullptr, threads);
        times.push_back(
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
      std::sort(times.begin(), times.end());
      std::printf("%-15s  %7d  %7.3f  %9.3f  %8.3f  %12.2f\n", to_string(method), threads,
                  1e3 * times[0], 1e3 * times[times.size() / 2], 1e6 * times[0] / np,
                  static_cast<double>(m.part_tri.size()) / np);
    }
  }
  if (sink < 0.0) { // keeps the sweep from being optimised away
    std::printf("%g\n", sink);
  }
  return 0;
}
