#pragma once
// What the two C++ solver dummies share: the participant arguments, the fault options, and
// the annulus mesh (fake_fluid publishes it; fake_dem only reads what it is sent).
#include "coupler/coupling_mesh.hpp"
#include "coupler/participant.hpp"
#include "coupler/transport.hpp"

#include <CLI/CLI.hpp>

#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <thread>

namespace fake {

/// Fault injection: each option names the window at which the fault strikes (-1: never).
struct Faults {
  int crash_at = -1; ///< abort()
  int exit_at = -1;  ///< _Exit(exit_code), no BYE
  int exit_code = 1;
  int hang_at = -1;          ///< raise(SIGSTOP): silent, heartbeats stop too
  int garbage_at = -1;       ///< send a malformed message instead of the window's answer
  double slow_seconds = 0.0; ///< s slept in every window while heartbeats continue

  void add_to(CLI::App& app) {
    app.add_option("--crash-at-window", crash_at, "abort() at window K");
    app.add_option("--exit-at-window", exit_at, "exit with --exit-code at window K");
    app.add_option("--exit-code", exit_code, "status for --exit-at-window");
    app.add_option("--hang-at-window", hang_at, "SIGSTOP itself at window K");
    app.add_option("--garbage-at-window", garbage_at, "send a malformed message at window K");
    app.add_option("--slow-seconds", slow_seconds, "s to sleep in each window");
  }

  /// Applies the process-level faults for window k; returns true when the window's message
  /// must be replaced by garbage.
  bool strike(coupler::Link& link, std::int64_t k, const std::string& who) const {
    if (k == crash_at) {
      std::cerr << who << ": crashing at window " << k << " (--crash-at-window)" << std::endl;
      std::abort();
    }
    if (k == exit_at) {
      std::cerr << who << ": exiting with status " << exit_code << " at window " << k
                << " (--exit-at-window)" << std::endl;
      std::_Exit(exit_code);
    }
    if (k == hang_at) {
      std::cerr << who << ": stopping at window " << k << " (--hang-at-window)" << std::endl;
      std::raise(SIGSTOP);
    }
    if (slow_seconds > 0) {
      std::this_thread::sleep_for(std::chrono::duration<double>(slow_seconds));
    }
    if (k == garbage_at) {
      std::cerr << who << ": sending garbage at window " << k << " (--garbage-at-window)"
                << std::endl;
      link.send_frames({std::string(coupler::kProtocolTag),
                        "this is not a header: window " + std::to_string(k) + "\n"});
      return true;
    }
    return false;
  }
};

inline void add_participant_args(CLI::App& app, coupler::ParticipantArgs& a) {
  app.add_option("--cosim", a.endpoint, "cosim endpoint (ipc://... or tcp://...)")->required();
  app.add_option("--name", a.name, "participant name");
  app.add_option("--case", a.case_file, "case file (the dummies ignore it)");
  app.add_option("--out", a.out_dir, "output folder (the dummies write nothing)");
  app.add_option("--keys", a.keys, "CURVE key folder (NAME.key, cosim.pub)");
}

/// Runs the dialog, mapping failures to exit statuses a test can tell apart:
/// 0 done (BYE), 2 cosim sent ERROR, 3 cosim silent past peer_timeout, 4 protocol or other.
template <typename F> int run_reporting(const std::string& who, F&& body) {
  try {
    body();
    return 0;
  } catch (const coupler::PeerError& e) {
    std::cerr << who << ": " << e.what() << std::endl;
    return 2;
  } catch (const coupler::TimeoutError& e) {
    std::cerr << who << ": " << e.what() << std::endl;
    return 3;
  } catch (const std::exception& e) {
    std::cerr << who << ": " << e.what() << std::endl;
    return 4;
  }
}

/// Annulus r_well <= r <= r_outer around the origin: n_r rings of cells (radii in geometric
/// progression, so the Thiem profile is resolved evenly), n_theta cells around, two CCW
/// triangles per cell. Tags: 0 "outer", 1 "well". fake_fluid.py builds the same mesh bit for
/// bit (same operations in the same order), so a shadow has the same hash.
inline coupler::CouplingMesh annulus(int n_r, int n_theta, double r_well, double r_outer) {
  coupler::CouplingMesh m;
  const double two_pi = 2.0 * std::acos(-1.0);
  for (int i = 0; i <= n_r; ++i) {
    const double r = r_well * std::pow(r_outer / r_well, static_cast<double>(i) / n_r);
    for (int j = 0; j < n_theta; ++j) {
      const double theta = two_pi * j / n_theta;
      m.xy.push_back(r * std::cos(theta));
      m.xy.push_back(r * std::sin(theta));
    }
  }
  auto node = [&](int i, int j) { return i * n_theta + (j % n_theta); };
  for (int i = 0; i < n_r; ++i) {
    for (int j = 0; j < n_theta; ++j) {
      const int a = node(i, j), b = node(i, j + 1), c = node(i + 1, j + 1), d = node(i + 1, j);
      // (r, theta) is a right-handed frame, so a -> d -> c is counter-clockwise.
      m.triangles.insert(m.triangles.end(), {a, d, c, a, c, b});
    }
  }
  for (int j = 0; j < n_theta; ++j) {
    m.boundary_edges.insert(m.boundary_edges.end(), {node(n_r, j), node(n_r, j + 1)});
    m.edge_tags.push_back(0);
  }
  for (int j = 0; j < n_theta; ++j) {
    m.boundary_edges.insert(m.boundary_edges.end(), {node(0, j + 1), node(0, j)});
    m.edge_tags.push_back(1);
  }
  m.tag_names = {"outer", "well"};
  return m;
}

} // namespace fake
