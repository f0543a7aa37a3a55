#include "dem/coupling/window_exchange.hpp"

#include "coupler/participant.hpp"

#include <sched.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

namespace dem::coupling {

namespace {

using coupler::Clock;
using coupler::seconds_since;

} // namespace

WindowExchange::WindowExchange(coupler::Participant& coupling, const coupler::CouplingMesh& mesh,
                               CouplingSettings cfg, double thickness)
    : coupling_(coupling), mesh_(mesh), cfg_(cfg), thickness_(thickness), locator_(mesh),
      areas_(mesh.triangle_areas()) {}

std::optional<WindowForce> WindowExchange::exchange(BoundaryState state) {
  const auto t0 = Clock::now();
  Shapes& shapes = state.shapes;
  // Grains move little in a window: the last map's centre triangles start the search.
  const auto& ids = state.ids;
  shapes.hint.resize(ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const auto id = static_cast<std::size_t>(ids[i]); // a negative id wraps: no hint
    shapes.hint[i] = id < last_centre_.size() ? last_centre_[id] : -1;
  }
  CouplingSettings cfg = cfg_;
  cfg.test_drop_solid = cfg_.test_drop_solid && state.window >= cfg_.test_drop_solid_window;
  const PorosityMap map = map_porosity(shapes, locator_, areas_, cfg);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0 || ids[i] > (std::int64_t{1} << 26)) { // not a dense id: no hint kept
      continue;
    }
    const auto id = static_cast<std::size_t>(ids[i]);
    if (id >= last_centre_.size()) {
      last_centre_.resize(id + 1, -1);
    }
    last_centre_[id] = map.centre_tri[i];
  }
  // The force of the last exchange is reported with this map, as cosim's action_reaction
  // check pairs it with the last POROSITY and PRESSURE.
  const double map_seconds = seconds_since(t0) + force_seconds_;
  const auto t_book = Clock::now();
  coupler::PorosityData pd;
  pd.porosity = map.porosity;
  pd.totals = std::move(state.totals);
  // The exact particle area inside the mesh whatever the map, less the clamped solid (counted
  // apart): cosim compares it with sum_e (1 - phi_e) A_e, so a cheap map's error shows.
  pd.totals["solid_area"] = map.totals_solid_area();
  pd.totals["particle_area_in_mesh"] = map.particle_area_in_mesh;
  pd.totals["mapped_area"] = map.mapped_area;
  pd.totals["clamped_area"] = map.clamped_area;
  pd.totals["n_clamped"] = static_cast<double>(map.n_clamped);
  pd.totals["n_outside_mesh"] = static_cast<double>(n_outside_);
  pd.totals["fluid_force_x"] = total_[0];
  pd.totals["fluid_force_y"] = total_[1];
  pd.totals["fluid_force_abs"] = total_abs_;
  pd.totals["thickness"] = thickness_;
  pd.steps = state.steps;
  pd.final = state.final;
  coupler::Message pm =
      coupler::make_porosity_message(pd, state.window, state.time, coupling_.name());
  for (const auto& [key, value] : state.stats) {
    pm.set(key, value);
  }
  for (const auto& [key, value] : state.scales) {
    pm.set("scale." + key, value);
  }
  pm.set("stats.map_seconds", map_seconds);
  pm.set("stats.force_seconds", force_seconds_);
  pm.set("stats.decode_seconds", decode_seconds_);
  const auto book = state.stats.find("stats.bookkeeping_seconds");
  pm.set("stats.bookkeeping_seconds",
         (book != state.stats.end() ? book->second : 0.0) + seconds_since(t_book));
  force_seconds_ = decode_seconds_ = 0.0;
  coupling_.send_porosity(std::move(pm)); // stamps stats.pressure_at and stats.sent_at
  if (state.final) {
    return std::nullopt;
  }

  const std::optional<coupler::Message> answer = coupling_.receive_pressure();
  if (!answer) {
    throw std::runtime_error("cosim ended the run (BYE) before PRESSURE(" +
                             std::to_string(state.window) + ")");
  }
  const coupler::Message& in = *answer;
  checkpoint_ = in.has("checkpoint") ? in.get("checkpoint") : std::string();
  const auto t_decode = Clock::now();
  const coupler::PressureData pressure =
      coupler::read_pressure_message(in, mesh_.n_nodes(), mesh_.n_tags());
  decode_seconds_ = seconds_since(t_decode);
  const auto t_force = Clock::now();
  WindowForce f;
  f.window = state.window;
  const auto grad = pressure_gradients(mesh_, pressure.pressure);
  const std::array<double, 2> total =
      fluid_forces(shapes, map, grad, thickness_, cfg_.fluid_force, cfg_.seepage_porosity_limit,
                   f.fx, f.fy, &n_outside_, cfg_.threads);
  total_[0] = total[0];
  total_[1] = total[1];
  total_abs_ = 0.0; // the magnitude total: a radial flow's forces sum to ~0 as a vector
  for (std::size_t i = 0; i < f.fx.size(); ++i) {
    total_abs_ += std::hypot(f.fx[i], f.fy[i]);
  }
  f.ids = std::move(state.ids);
  force_seconds_ = seconds_since(t_force);
  return f;
}

std::map<std::string, double> WindowExchange::saved() const {
  return {{"fluid_force_x", total_[0]},
          {"fluid_force_y", total_[1]},
          {"fluid_force_abs", total_abs_},
          {"n_outside_mesh", static_cast<double>(n_outside_)}};
}

void WindowExchange::restore(const std::map<std::string, double>& saved) {
  total_[0] = saved.at("fluid_force_x");
  total_[1] = saved.at("fluid_force_y");
  const auto abs = saved.find("fluid_force_abs"); // absent in older checkpoints
  total_abs_ = abs != saved.end() ? abs->second : 0.0;
  n_outside_ = static_cast<std::int64_t>(saved.at("n_outside_mesh"));
}

ExchangeThread::ExchangeThread(WindowExchange& exchange)
    : exchange_(exchange), may_poll_([] {
        cpu_set_t set;
        return sched_getaffinity(0, sizeof set, &set) != 0 || CPU_COUNT(&set) > 1;
      }()),
      thread_([this] { loop(); }) {}

ExchangeThread::~ExchangeThread() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) {
    thread_.join();
  }
}

void ExchangeThread::loop() {
  try {
    for (;;) {
      BoundaryState s;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || !states_.empty(); });
        if (stop_) {
          return;
        }
        s = std::move(states_.front());
        states_.pop_front();
      }
      std::optional<WindowForce> f = exchange_.exchange(std::move(s));
      std::lock_guard lock(mutex_);
      ++events_;
      if (!f) {
        done_ = true;
        wake_.notify_all();
        return;
      }
      forces_.push_back(std::move(*f));
      wake_.notify_all();
    }
  } catch (...) {
    std::lock_guard lock(mutex_);
    error_ = std::current_exception();
    ++events_;
    wake_.notify_all();
  }
}

void ExchangeThread::rethrow_locked() {
  if (error_) {
    std::rethrow_exception(error_);
  }
}

void ExchangeThread::post(BoundaryState state) {
  {
    std::lock_guard lock(mutex_);
    rethrow_locked();
    states_.push_back(std::move(state));
  }
  wake_.notify_all();
}

WindowForce ExchangeThread::take(double spin_seconds) {
  std::unique_lock lock(mutex_);
  const auto ready = [&] { return !forces_.empty() || error_ || done_; };
  if (!ready() && may_poll_ && spin_seconds > 0.0) {
    const std::uint64_t seen = events_.load();
    lock.unlock();
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(spin_seconds));
    while (events_.load(std::memory_order_acquire) == seen && Clock::now() < deadline) {
      std::this_thread::yield(); // whatever else is queued on this core runs first
    }
    lock.lock();
  }
  wake_.wait(lock, ready);
  if (forces_.empty()) {
    rethrow_locked();
    throw std::logic_error("exchange thread: the final state came before the force asked for");
  }
  WindowForce f = std::move(forces_.front());
  forces_.pop_front();
  return f;
}

void ExchangeThread::finish() {
  {
    std::unique_lock lock(mutex_);
    wake_.wait(lock, [&] { return done_ || error_; });
    rethrow_locked();
  }
}

} // namespace dem::coupling
