#pragma once
/// The DEM participant's exchange at a window boundary (coupler/PROTOCOL.md, docs/COUPLING.md
/// "Coupling schemes"): the state of the particles there, mapped onto the mesh and sent as
/// POROSITY(k); PRESSURE(k) back and the fluid force of each particle from the same map.
///
/// `coupling.scheme = "staggered"` runs an exchange between two windows, the DEM waiting.
/// `"pipelined"` runs it on a second thread (ExchangeThread) while the DEM steps the next window
/// with the force of the exchange before: the map, the four process hops and the fluid solve
/// leave the DEM's critical path, and the force a window applies is one window older.

#include "coupler/coupling_mesh.hpp"
#include "coupler/message.hpp"
#include "dem/coupling/porosity_map.hpp"

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace coupler {
class Participant;
}

namespace dem::coupling {

/// What POROSITY(k) says about the DEM, taken from the System at the boundary: a copy, so the
/// map may run while the System steps on.
struct BoundaryState {
  std::int64_t window = 0;
  double time = 0.0;                    ///< s
  Shapes shapes;                        ///< positions and shapes at the boundary
  std::vector<std::int64_t> ids;        ///< particle ids, in the order of `shapes`
  std::map<std::string, double> totals; ///< the DEM's own totals.* figures (inventory, energy)
  std::map<std::string, double> stats;  ///< stats.* of the window that ended here (s)
  std::map<std::string, double> scales; ///< scale.* fields: the DEM's time scales (s)
  std::int64_t steps = 0;               ///< DEM steps of the window that ended here (0: none)
  bool final = false;                   ///< the run's last state: no PRESSURE answers it
};

/// The fluid force from one boundary state's map and the pressure that answered it.
struct WindowForce {
  std::int64_t window = 0;
  std::vector<std::int64_t> ids; ///< the order of fx, fy (the state's)
  std::vector<double> fx, fy;    ///< N
};

/// One exchange per call, in window order; keeps what links the exchanges (the centre-triangle
/// hints of the map, the last force's total and its outside count, the seconds to report).
class WindowExchange {
public:
  WindowExchange(coupler::Participant& coupling, const coupler::CouplingMesh& mesh,
                 CouplingSettings cfg, double thickness);
  /// Maps the state and sends POROSITY(state.window); unless it is the final state, waits for
  /// PRESSURE(state.window) and returns the force on each of the state's particles. A BYE from
  /// cosim in its place (answered) ends the run: std::runtime_error.
  std::optional<WindowForce> exchange(BoundaryState state);
  /// The checkpoint folder the last PRESSURE asked for ("" when it asked for none).
  const std::string& checkpoint() const { return checkpoint_; }
  /// What a checkpoint keeps of the exchanges (the last force's total, reported in the next
  /// POROSITY), and its restore.
  std::map<std::string, double> saved() const;
  void restore(const std::map<std::string, double>& saved);

private:
  std::string checkpoint_;
  coupler::Participant& coupling_;
  const coupler::CouplingMesh& mesh_;
  CouplingSettings cfg_;
  double thickness_; // m
  MeshLocator locator_;
  std::vector<double> areas_;             // m^2
  std::vector<std::int32_t> last_centre_; // by particle id: its centre triangle in the last map
  double total_[2] = {0.0, 0.0};          // N, the last force's sum (reported in the next POROSITY)
  double total_abs_ = 0.0;                // N, the last force's sum of |F_i|
  std::int64_t n_outside_ = 0;            // particles that got no fluid force from it
  // Reported with the next POROSITY: the force's compute, the PRESSURE decode, when it came.
  double force_seconds_ = 0.0, decode_seconds_ = 0.0; // s
};

/// Runs WindowExchange::exchange on its own thread, for the pipelined scheme. post() queues a
/// state, take() waits for the next force; an error of the thread (cosim's BYE, a protocol
/// error) is rethrown by the next post(), take() or finish().
///
/// take() first polls for up to `spin_seconds` (yielding the core at each look) and only then
/// sleeps: a thread woken by the exchange thread is queued on the waker's core, where that
/// thread goes on into the next map, and on a machine whose cores share no cache the
/// scheduler may leave it there for milliseconds with the other core idle (perf sched on the
/// 2-core bench machine: 1.7 ms). A poller stays on its own core and needs no wake-up.
class ExchangeThread {
public:
  explicit ExchangeThread(WindowExchange& exchange);
  /// Stops after the exchange under way (its PRESSURE still comes) and joins.
  ~ExchangeThread();
  ExchangeThread(const ExchangeThread&) = delete;
  ExchangeThread& operator=(const ExchangeThread&) = delete;

  void post(BoundaryState state);
  /// The next force; polls for at most `spin_seconds` (0: sleeps at once; so does a process
  /// allowed a single core, where polling would hold up the exchange thread) before sleeping.
  WindowForce take(double spin_seconds = 0.0);
  /// After the final state's post: waits until it is sent.
  void finish();

private:
  void loop();
  void rethrow_locked();
  WindowExchange& exchange_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<BoundaryState> states_;
  std::deque<WindowForce> forces_;
  std::exception_ptr error_;
  bool stop_ = false, done_ = false;
  std::atomic<std::uint64_t> events_{0}; ///< forces, errors and the end, for take()'s polling
  bool may_poll_ = true;                 ///< more than one core to run on
  std::thread thread_;                   // last: starts once the rest is built
};

} // namespace dem::coupling
