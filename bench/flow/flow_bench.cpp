// flow_bench: time per exchange of the C++ Darcy solver on gmsh perforation meshes, with the
// error against the Thiem solution beside each time (speed against error).
//
// Sample runs:
//   flow_bench --sizes 1e4,1e5 --solvers direct,cg_amg,cg_jacobi --exchanges 4
//   flow_bench --sizes 1e6 --solvers cg_amg --csv out/bench/flow.csv
//   flow_bench --sizes 1e4,1e5,1e6 --solvers cg_amg,cg_gmg --refinements auto
//   flow_bench --mesh graded.msh --solvers cg_gmg --rtol-only   # DOLFINx's stopping rule
//
// 1. mesh the radial_well geometry (r_w = 0.01 m, r_e = 0.1 m, graded) at ~N nodes, directly
//    or (--refinements L) as a gmsh mesh with sizes x 2^L refined L times; every solver solves
//    the same finest mesh, which is also the one written to the mesh cache
// 2. exchange 0: uniform porosity (Thiem is exact) -> error, plus first-exchange times
//    (symbolic analysis / AMG setup included)
// 3. exchanges 1..E-1: porosity perturbed by a small moving wave (|dphi| <= 0.003), as a DEM
//    exchange would: value refresh (k from phi, matrix values, rhs), factor/setup, solve and
//    total time per exchange

#include "flow/darcy_model.hpp"
#include "flow/flow_config.hpp"
#include "flow/mesh_builder.hpp"
#include "flow/mesh_hierarchy.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace {

constexpr double kPe = 1.0e6, kPw = 0.0, kMu = 1.0e-3;
// The annulus's radii: the generated meshes', or a mesh file's innermost and outermost node
// (a user's graded annulus about the origin, tags "well" and "outer").
double kRw = 0.01, kRe = 0.1;

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    out.push_back(item);
  }
  return out;
}

struct Options {
  std::vector<double> sizes = {1e4, 1e5};
  std::vector<std::string> solvers = {"direct", "cg_amg", "cg_jacobi"};
  int exchanges = 4;
  double rtol = 1e-8;
  std::string csv;
  double direct_limit = 2e6;       // unknowns above which direct is skipped
  std::string mesh_cache;          // folder of generated meshes reused by later runs
  int refinements = 0;             // -1 = auto: the coarse mesh keeps >= ~600 nodes
  std::vector<std::string> meshes; // .msh files to run instead of the generated sizes
  bool cold = false; // every exchange a full re-solve: the preconditioner rebuilt, CG from zero
  // Iterative solves stop at rtol alone, as DOLFINx's do: no flux-balance rule
  // (SolverOptions::flux_balance, which a coupled run keeps at 1e-9).
  bool rtol_only = false;
  std::string factorisation = "auto"; // direct: CHOLMOD's simplicial, supernodal or auto
};

/// --refinements auto: as many levels as leave a coarse mesh of >= ~600 nodes, which CHOLMOD
/// factorises in well under a millisecond.
int auto_refinements(double target) {
  int l = 0;
  while (target / std::pow(4.0, l + 1) >= 600.0) {
    ++l;
  }
  return l;
}

double thiem(double x, double y) {
  return kPw + (kPe - kPw) * std::log(std::hypot(x, y) / kRw) / std::log(kRe / kRw);
}

/// Relative L2 error ||p_h - p|| / (dp sqrt|Omega|), 3-point edge-midpoint rule (degree 2).
double l2_relative(const coupler::CouplingMesh& m, const std::vector<double>& p) {
  double sum = 0.0, area_sum = 0.0;
  for (std::size_t e = 0; e < m.n_triangles(); ++e) {
    const std::int32_t* t = &m.triangles[3 * e];
    const double *a = &m.xy[2 * t[0]], *b = &m.xy[2 * t[1]], *c = &m.xy[2 * t[2]];
    const double area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
    for (int k = 0; k < 3; ++k) {
      const int i = k, j = (k + 1) % 3;
      const double* xi = &m.xy[2 * t[i]];
      const double* xj = &m.xy[2 * t[j]];
      const double d =
          0.5 * (p[t[i]] + p[t[j]]) - thiem(0.5 * (xi[0] + xj[0]), 0.5 * (xi[1] + xj[1]));
      sum += area / 3.0 * d * d;
    }
    area_sum += area;
  }
  return std::sqrt(sum / area_sum) / (kPe - kPw);
}

/// CPU time of this process (s): on a shared machine the wall time also counts the time the
/// scheduler gave to other processes; the CPU time does not (it still sees their cache and
/// memory-bandwidth contention).
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::vector<double> wave(const coupler::CouplingMesh& m, int exchange) {
  std::vector<double> phi(m.n_triangles(), 0.3);
  if (exchange == 0) {
    return phi;
  }
  for (std::size_t e = 0; e < phi.size(); ++e) {
    const std::int32_t* t = &m.triangles[3 * e];
    const double x = (m.xy[2 * t[0]] + m.xy[2 * t[1]] + m.xy[2 * t[2]]) / 3.0;
    const double y = (m.xy[2 * t[0] + 1] + m.xy[2 * t[1] + 1] + m.xy[2 * t[2] + 1]) / 3.0;
    phi[e] = 0.3 + 0.003 * std::sin(60.0 * x + 0.7 * exchange) * std::cos(45.0 * y);
  }
  return phi;
}

} // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "flow_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--sizes") {
      o.sizes.clear();
      for (const auto& s : split(value())) {
        o.sizes.push_back(std::stod(s));
      }
    } else if (a == "--solvers") {
      o.solvers = split(value());
    } else if (a == "--exchanges") {
      o.exchanges = std::stoi(value());
    } else if (a == "--rtol") {
      o.rtol = std::stod(value());
    } else if (a == "--csv") {
      o.csv = value();
    } else if (a == "--mesh-cache") {
      o.mesh_cache = value();
    } else if (a == "--refinements") {
      const std::string v = value();
      o.refinements = v == "auto" ? -1 : std::stoi(v);
    } else if (a == "--direct-limit") {
      o.direct_limit = std::stod(value());
    } else if (a == "--mesh") {
      o.meshes = split(value());
    } else if (a == "--cold") {
      o.cold = true;
    } else if (a == "--rtol-only") {
      o.rtol_only = true;
    } else if (a == "--factorisation") {
      o.factorisation = value();
    } else {
      std::fprintf(stderr,
                   "usage: flow_bench [--sizes 1e4,1e5,1e6] [--solvers direct,cg_amg,cg_jacobi]\n"
                   "                  [--exchanges E] [--rtol R] [--csv FILE] [--direct-limit N]\n"
                   "                  [--mesh-cache DIR] [--refinements L|auto]\n"
                   "                  [--mesh A.msh,B.msh] [--cold] [--rtol-only]\n"
                   "                  [--factorisation auto|simplicial|supernodal]\n");
      return a == "--help" ? 0 : 2;
    }
  }
  std::ofstream csv;
  if (!o.csv.empty()) {
    csv.open(o.csv);
    csv << "target_nodes,refinements,n_nodes,n_unknowns,mesh_seconds,solver,l2_error,flux_error,"
           "first_refresh_s,first_setup_s,first_solve_s,first_total_s,first_iterations,"
           "refresh_s,setup_s,solve_s,total_s,iterations,setup_reused,mass_balance,"
           "first_cpu_s,cpu_s\n";
  }
  std::printf("%9s %9s %-9s %10s %10s | %9s %9s %9s %9s %5s | %9s %9s %9s %9s %5s %9s\n", "nodes",
              "unknowns", "solver", "L2 err", "flux err", "refresh", "setup", "solve", "total",
              "its", "refresh", "setup", "solve", "total", "its", "cpu");
  std::printf("%9s %9s %-9s %10s %10s | %-45s | %-45s\n", "", "", "", "(rel)", "(rel)",
              "first exchange (s)", "mean of later exchanges (s)");
  // A mesh file runs as its own "size" (target = its index, negative: -1, -2, ...).
  std::vector<double> targets = o.sizes;
  if (!o.meshes.empty()) {
    targets.clear();
    for (std::size_t k = 0; k < o.meshes.size(); ++k) {
      targets.push_back(-1.0 - static_cast<double>(k));
    }
  }
  for (double target : targets) {
    // 7131 nodes at f = 1 (measured); nodes scale as 1/f^2.
    const double f = std::sqrt(7131.0 / target);
    flow::PerforationSpec s = flow::schema_defaults().mesh.perforation;
    s.outer_radius = kRe;
    s.well_radius = kRw;
    s.size_well = 0.0005 * f;
    s.size_outer = 0.005 * f;
    s.algorithm = target > 2e5 ? 5 : 6;
    const auto t0 = std::chrono::steady_clock::now();
    // Meshing 1e6 nodes takes minutes; a cache folder keeps them for the next run.
    const std::filesystem::path cached =
        o.mesh_cache.empty()
            ? std::filesystem::path{}
            : std::filesystem::path(o.mesh_cache) /
                  ("perforation_" + std::to_string(static_cast<long>(target)) + ".msh");
    const int levels = target < 0          ? 0
                       : o.refinements < 0 ? auto_refinements(target)
                                           : o.refinements;
    flow::MeshHierarchy hierarchy;
    if (target < 0) { // a user's mesh: read as is, no nested levels (cg_gmg coarsens it)
      const std::string& file = o.meshes[static_cast<std::size_t>(-target - 1.0)];
      hierarchy.levels.push_back(flow::read_msh(file));
      hierarchy.parents.emplace_back();
      const coupler::CouplingMesh& m = hierarchy.levels.back();
      kRw = 1e300;
      kRe = 0.0;
      for (std::size_t i = 0; i < m.n_nodes(); ++i) {
        const double r = std::hypot(m.xy[2 * i], m.xy[2 * i + 1]);
        kRw = std::min(kRw, r);
        kRe = std::max(kRe, r);
      }
    } else if (levels == 0) {
      hierarchy.levels.push_back(!cached.empty() && std::filesystem::exists(cached)
                                     ? flow::read_msh(cached)
                                     : flow::generate_perforation_mesh(s, cached));
      hierarchy.parents.emplace_back();
    } else {
      // The coarse gmsh mesh is 4^L times smaller, so it is regenerated rather than cached.
      s.size_well *= std::ldexp(1.0, levels);
      s.size_outer *= std::ldexp(1.0, levels);
      hierarchy = flow::make_hierarchy(flow::generate_perforation_mesh(s), levels,
                                       {{"well", 0.0, 0.0, kRw}, {"outer", 0.0, 0.0, kRe}});
      const std::filesystem::path refined =
          cached.empty()
              ? cached
              : cached.parent_path() / ("perforation_" + std::to_string(static_cast<long>(target)) +
                                        "_L" + std::to_string(levels) + ".msh");
      if (!refined.empty() && !std::filesystem::exists(refined)) {
        flow::write_msh(hierarchy.finest(), refined);
      }
    }
    const coupler::CouplingMesh& mesh = hierarchy.finest();
    flow::MeshRequirements req{{"outer", "well"}, {"outer", "well"}, 0, "bench mesh"};
    flow::check_mesh(mesh, req);
    const double mesh_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "mesh: %zu nodes (%d refinements) in %.1f s\n", mesh.n_nodes(), levels,
                 mesh_seconds);

    for (const std::string& solver : o.solvers) {
      flow::FlowConfig c = flow::schema_defaults();
      c.viscosity = kMu;
      c.boundary_pressure = {{"outer", kPe}, {"well", kPw}};
      c.permeability.coefficient = 1e-10;
      c.solver.kind = solver;
      c.solver.rtol = o.rtol;
      c.solver.max_iterations = 200000;
      c.solver.factorisation = o.factorisation;
      if (o.rtol_only) {
        c.solver.flux_balance = 0.0;
      }
      if (o.cold) { // any change of k rebuilds; every solve starts from zero
        c.solver.amg_rebuild_tolerance = 0.0;
        c.solver.warm_start = false;
      }
      const auto t_model = std::chrono::steady_clock::now();
      flow::DarcyModel model(solver == "cg_gmg" ? hierarchy : flow::MeshHierarchy{{mesh}, {{}}}, c);
      // The model's set-up (the P1 pattern, cg_gmg's levels: nested, or coarsened from a mesh
      // without them): once per mesh, outside the exchanges timed below.
      std::fprintf(
          stderr, "%s: model set-up %.3f s\n", solver.c_str(),
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t_model).count());
      if (solver == "direct" && static_cast<double>(model.system().n_free()) > o.direct_limit) {
        std::printf("%9zu %9zu %-9s skipped (above --direct-limit)\n", mesh.n_nodes(),
                    model.system().n_free(), solver.c_str());
        continue;
      }
      double l2 = 0.0, qerr = 0.0, balance = 0.0;
      flow::DarcySolveReport first;
      double refresh = 0, setup = 0, solve = 0, total = 0, its = 0, reused = 0;
      double first_cpu = 0, total_cpu = 0;
      int later = 0;
      for (int x = 0; x < o.exchanges; ++x) {
        const std::vector<double> phi = wave(mesh, x);
        // k from phi is part of the refresh (FEniCSx's exchange time includes it too).
        const double c0 = cpu_seconds();
        const auto tk = std::chrono::steady_clock::now();
        model.set_porosity(phi);
        const double k_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - tk).count();
        auto st = model.solve();
        st.refresh_seconds += k_seconds;
        st.total_seconds += k_seconds;
        const double cpu = cpu_seconds() - c0;
        balance = std::max(balance, st.mass_balance);
        if (x == 0) {
          first = st;
          first_cpu = cpu;
          const double k = model.permeability()[0];
          const double q_exact =
              2 * std::numbers::pi * k * (kPe - kPw) / (kMu * std::log(kRe / kRw));
          l2 = l2_relative(mesh, model.pressure());
          qerr = std::abs(model.fluxes()[flow::find_tag(mesh, "well")] - q_exact) / q_exact;
        } else {
          refresh += st.refresh_seconds;
          setup += st.solve.setup_seconds;
          solve += st.solve.solve_seconds;
          total += st.total_seconds;
          total_cpu += cpu;
          its += st.solve.iterations;
          reused += st.solve.setup_reused ? 1 : 0;
          ++later;
        }
      }
      const double n = later > 0 ? later : 1;
      std::printf("%9zu %9zu %-9s %10.3e %10.3e | %9.4f %9.4f %9.4f %9.4f %5d | %9.4f %9.4f %9.4f "
                  "%9.4f %5.0f %9.4f\n",
                  mesh.n_nodes(), model.system().n_free(), solver.c_str(), l2, qerr,
                  first.refresh_seconds, first.solve.setup_seconds, first.solve.solve_seconds,
                  first.total_seconds, first.solve.iterations, refresh / n, setup / n, solve / n,
                  total / n, its / n, total_cpu / n);
      std::fflush(stdout);
      if (csv) {
        csv << target << "," << levels << "," << mesh.n_nodes() << "," << model.system().n_free()
            << "," << mesh_seconds << "," << solver << "," << l2 << "," << qerr << ","
            << first.refresh_seconds << "," << first.solve.setup_seconds << ","
            << first.solve.solve_seconds << "," << first.total_seconds << ","
            << first.solve.iterations << "," << refresh / n << "," << setup / n << "," << solve / n
            << "," << total / n << "," << its / n << "," << reused / n << "," << balance << ","
            << first_cpu << "," << total_cpu / n << "\n";
        csv.flush(); // a long run killed part-way keeps its finished rows
      }
    }
  }
  return 0;
}
