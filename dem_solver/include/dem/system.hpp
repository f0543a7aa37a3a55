#pragma once
/// A DEM run: particles, walls, contact law, integrator. One step is
///   integrate_first_half -> update_neighbors -> compute_forces -> integrate_second_half
/// (velocity Verlet). No global state: several Systems may live in one process.

#include "dem/bond_set.hpp"
#include "dem/boundary_group.hpp"
#include "dem/contact_law.hpp"
#include "dem/energy_ledger.hpp"
#include "dem/neighbor_list.hpp"
#include "dem/particles.hpp"
#include "dem/polygon_contact.hpp"
#include "dem/sink.hpp"
#include "dem/wall.hpp"

#include <chrono>
#include <cstdint>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

namespace dem {

struct Settings {
  double thickness = 1.0; ///< m, out-of-plane thickness t of every disc
  double gravity_x = 0.0; ///< m/s^2
  double gravity_y = 0.0; ///< m/s^2
  double dt = 0.0;        ///< s; 0 = safety * dt_crit
  /// dt = safety * dt_crit when dt is not given: 0.1 resolves a two-disc contact in ~16 steps
  /// (0.2 is stable, but a violent dense packing then gains a few % energy per 1e4 steps).
  double safety = 0.1;
  bool allow_supercritical = false; ///< run with dt > dt_crit anyway (stability tests)
  double skin = 0.0;                ///< m; 0 = 0.1 * smallest radius
  double local_damping = 0.0;       ///< Cundall's alpha in [0, 1)
  double overlap_tolerance = 0.01;  ///< largest initial overlap / smaller radius accepted
  double reference_velocity = 1.0; ///< m/s, Hertz: impact speed that sets the stiffness for dt_crit
  int threads =
      0; ///< OpenMP threads; 0 = 1 below 4096 particles (512 with polygons), else OpenMP's default
  int energy_check_every = 10; ///< steps between energy-growth checks
  /// Largest overlap of two discs, as a fraction of the smaller radius, before the run is
  /// stopped as unstable (checked with non-finite velocities every guard_every steps); 0 = off.
  double overlap_limit = 1.0;
  int guard_every = 100;              ///< steps between the blow-up guard's checks (0 = never)
  double energy_growth_tolerance = 0; ///< relative; 0 = from dt/dt_crit (see check_energy)
  /// Re-sort storage by cell at each neighbour rebuild (locality); false only to test that
  /// the order of storage changes nothing physical.
  bool sort_storage = true;
  /// Charge every dashpot exactly as velocity Verlet applies it (the mean of its last two
  /// forces over the drift between them): each contact then keeps its last dashpot forces,
  /// 16 bytes more per contact read and written every step (~15-25 % slower where the run is
  /// memory-bound). Off: c v^2 dt at the half-step velocity, which overcounts by
  /// c dt (delta v)^2 / 4 per step, second order in dt (2e-5 of the flows on the frictional
  /// settling test). The slider and Cundall damping are charged exactly either way.
  bool exact_dissipation = false;
  /// The disc pair pass: both give the same bits (force_kernel.cpp), so only the speed
  /// differs. Branching: one pass, a branch per list entry (fastest where contacts repeat
  /// their pattern, a lattice). Vectorised: the touching entries picked without a branch, the
  /// law on them several at a time (fastest where contacts open and close at random, a bed).
  /// Auto: both timed side by side now and then in the run, the faster kept.
  enum class PairPass { Auto, Branching, Vectorised };
  PairPass pair_pass = PairPass::Auto;
};

/// The run was stopped because energy grew without a source (dt too large, or forced), a
/// velocity became non-finite, or two discs overlap beyond the overlap limit.
class InstabilityError : public std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// Invalid particles, walls, law or settings; what() names the quantity and the value.
class InputError : public std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// One particle-particle or particle-wall contact, for output.
struct ContactRecord {
  std::int64_t id_i, id_j; ///< id_j = -(wall index + 1) for a wall
  double fn;               ///< N, normal force on i (positive: compressive)
  double ft;               ///< N, tangential force on i along t = (-n_y, n_x)
  double nx, ny;           ///< unit normal from j to i
  double px, py;           ///< m, contact point
  double overlap;          ///< m
};

/// What a System needs to continue from a step (checkpoint.hpp writes and reads it).
struct RunState {
  Particles particles;     ///< storage order, forces of the last evaluation included
  std::vector<Wall> walls; ///< the System's (a resumed System is constructed with them)
  std::vector<NeighborList::HistoryRecord> pair_history, wall_history;
  std::vector<Bond> bonds;
  std::vector<BondBreak> breaks;
  std::vector<BoundaryGroup> groups;
  ReleasedSupport support;
  std::vector<Removal> removals;
  EnergyLedger ledger;
  double time = 0.0, dt = 0.0; ///< s
  std::int64_t step = 0;
  std::uint64_t n_initial = 0;
  double initial_mass = 0.0; ///< kg
};

class System {
public:
  System(Particles particles, std::vector<Wall> walls, Domain domain, ContactLaw law,
         Settings settings);

  /// Checks the input, picks dt and the force kernel, builds the neighbour list and computes
  /// the initial forces and energy. Throws InputError.
  void setup();
  /// One step; the state is synchronised (x, v at the same time) afterwards.
  void step();
  /// n steps, fusing each second half kick into the next step's first pass (bitwise the same
  /// as n calls of step(), one memory pass cheaper per step). Between its steps the disc state
  /// may live in the kernel's Body records only; particles() is up to date when it returns.
  void run(std::int64_t n_steps);

  double time() const { return time_; } ///< s
  std::int64_t step_index() const { return step_; }
  double dt() const { return dt_; }           ///< s
  double dt_crit() const { return dt_crit_; } ///< s, single-contact critical step
  /// The ledger at the current step (kinetic energy is computed on the call).
  EnergyLedger ledger() const;
  /// Grains the sink cut out of the initial state at setup (the perforation's own volume; not
  /// produced sand, not in the inventory), and their mass in kg.
  std::size_t cut_by_sink() const { return cut_by_sink_; }
  double cut_by_sink_mass() const { return cut_mass_; }

  const Particles& particles() const { return p_; }
  /// Mutable access between steps (e.g. to set velocities); call refresh() afterwards if
  /// positions or radii changed.
  Particles& particles() { return p_; }
  void refresh();
  /// Sets a force per particle (N, storage order now; it follows the particles through
  /// re-sorts), e.g. the fluid's, applied from the current state on until replaced.
  void set_external_forces(std::vector<double> fx, std::vector<double> fy);
  const std::vector<Wall>& walls() const { return walls_; }
  const Domain& domain() const { return domain_; }
  const ContactLaw& law() const { return law_; }
  const Settings& settings() const { return settings_; }
  const NeighborList& neighbors() const { return nl_; }
  /// Bytes held by the main parts of the state (capacities), for the memory report.
  struct Memory {
    std::size_t particles = 0, bodies = 0, neighbor_list = 0, bonds = 0;
  };
  Memory memory() const;
  /// The tangential history of the particle pairs in contact, by id pair.
  std::vector<NeighborList::HistoryRecord> contact_history() const;
  /// Before setup(): the pairs start with this history (a stage carried on in a new System).
  void adopt_contact_history(std::vector<NeighborList::HistoryRecord> h) {
    nl_.adopt_history(std::move(h));
  }
  /// Bonds: set the law before setup(), which bonds every pair with a gap below
  /// law.gap_tolerance (members of boundary groups excluded); or add bonds by id pair with
  /// add_bond() after setup(). An empty set costs nothing per step.
  void set_bond_law(const BondLaw& law, bool bond_contacts = true);
  void add_bond(std::int64_t id_i, std::int64_t id_j);
  const BondSet& bonds() const { return bonds_; }
  /// Boundary groups, added before setup().
  void add_group(BoundaryGroup g) { groups_.push_back(std::move(g)); }
  const std::vector<BoundaryGroup>& groups() const { return groups_; }
  /// Between steps: group k's applied force from now on (N; a load path driven from outside).
  void set_group_force(std::size_t k, double fx, double fy) {
    groups_.at(k).force_x = fx;
    groups_.at(k).force_y = fy;
  }
  /// The state to continue from (after refresh(): list and forces of the synchronised state).
  RunState state() const;
  /// Instead of setup(): continues from `st` (walls, domain, law, settings, bond law, sink and
  /// limit as the run had them; dt is the state's). The list is rebuilt and the forces
  /// evaluated at the state's time, as refresh() did when the state was taken.
  void resume(RunState st);
  /// A support released over time (a hole's wall taken away), set before setup().
  void set_support(ReleasedSupport s) { support_ = std::move(s); }
  const ReleasedSupport& support() const { return support_; }
  /// The sink and the domain limit, set before setup(); removed particles are in removals().
  void set_sink(const Sink& sink, const DomainLimit& limit) {
    sink_ = sink;
    limit_ = limit;
  }
  const std::vector<Removal>& removals() const { return removals_; }
  std::size_t n_initial() const { return n_initial_; }  ///< particles at setup()
  double initial_mass() const { return initial_mass_; } ///< kg, at setup(), summed in id order
  /// Active contacts at the current state (evaluated with the plain reference routine).
  std::vector<ContactRecord> contacts() const;
  /// Overlapping particle pairs at the current state, counted without building records (the
  /// coordination number is 2 x this / N); for disc scenes (polygons: their bounding circles).
  std::size_t disc_contacts() const;
  /// Forces from a plain all-pairs loop with the same law, without touching the state or
  /// history (for testing the fast kernel): fx, fy, torque per particle in storage order.
  void reference_forces(std::vector<double>& fx, std::vector<double>& fy,
                        std::vector<double>& torque) const;
  /// Total solid area of the particles, m^2.
  double solid_area() const;
  int threads() const { return threads_; }
  // Kernel internals (public only so the file-local loops can name them).
  struct Far { // a force contribution to a particle of another block
    std::uint32_t j;
    double fx, fy, t; // N, N, N m
  };
  struct alignas(64) BlockSums {                 // per-block partial sums, combined in block order
    double work = 0.0, local = 0.0, disp2 = 0.0; // integration: J, J, m^2
    double en = 0.0, et = 0.0, dn = 0.0, dtg = 0.0, dr = 0.0; // contacts: J (contact::Tally)
    double kinetic = 0.0;                                     // J, at a checked step's end
  };
  /// What the disc kernels read of a particle, one cache line per particle: a copy of the
  /// Particles fields (which stay the primary storage), written by the kick/drift pass while
  /// it holds them in registers and remade from Particles after each neighbour build. The pair
  /// loop's gather of a neighbour is then one line instead of one per array.
  struct alignas(64) Body {
    double x, y;   // m
    double vx, vy; // m/s
    double w;      // rad/s
    double r;      // m
    double im;     // 1/kg
    double m;      // kg
  };
  /// Seconds spent in each phase (neighbours, forces, integration) since setup.
  double seconds_neighbors = 0.0, seconds_forces = 0.0, seconds_integrate = 0.0;
  /// Steps the disc kernel ran, and of them with the vectorised pair pass (Settings::pair_pass).
  std::int64_t kernel_steps = 0, vectorised_steps = 0;

private:
  void validate_input() const;
  void choose_time_step();
  void choose_kernel();
  // One step: the phases below in this order (advance() calls them; the first three run in
  // the step's one parallel region). continuing: the last call was this run()'s previous step
  // (no user code in between).
  void advance(bool synchronize, bool continuing);
  void integrate_first_half(bool fused, bool lazy); // kick (+ the fused pending one), drift
  void book_first_half(); // the kick's work and Cundall dissipation into the ledger (one thread)
  std::exception_ptr move_boundaries_and_update_neighbors(); // one thread; the error, if any
  void compute_forces(); // the contact kernel: as a team, or one thread of it
  // The second half kick, with the checks due at this step's end (energy, blow-up guard) in
  // the same pass over the blocks, on the threads that hold each block's data.
  void integrate_second_half(bool check, bool guard);
  void update_neighbors(bool force); // rebuild when a particle moved half the skin (or force)
  double kinetic_energy() const;
  // InstabilityError when energy has grown past the tolerance without a source.
  void check_energy(double kinetic) const;
  // What the blow-up guard finds in a range of particles: the first with a non-finite
  // velocity, the first of the worst disc overlaps (as fractions of the smaller radius).
  struct BlowupScan {
    std::size_t bad = ~std::size_t{0};
    double worst = 0.0;
    std::size_t wi = 0, wj = 0;
    void merge(const BlowupScan& later); // `later` covers the particles after this one's
  };
  void scan_velocities(std::size_t lo, std::size_t hi, BlowupScan& s) const;
  void scan_overlaps(std::size_t lo, std::size_t hi, BlowupScan& s) const;
  // InstabilityError for a non-finite velocity or an overlap beyond settings.overlap_limit.
  void report_blowup(const BlowupScan& s) const;
  std::vector<BlowupScan> block_scans_;
  void evaluate_forces();       // the contact kernel, then bonds and groups
  void evaluate_extra_forces(); // bonds and groups (one thread)
  void combine_contact_sums();  // the kernels' per-block (per-chunk) energy figures into the ledger
  double block_disp2() const;   // m^2, largest squared displacement since the last build
  void remove_particles();      // sink and domain limit, then a neighbour rebuild
  void refresh_extra_indices();

  template <class Law, bool Periodic, bool Parallel> friend struct ForceKernel;

  Particles p_;
  std::vector<Wall> walls_;
  Domain domain_;
  ContactLaw law_;
  Settings settings_;
  NeighborList nl_;
  EnergyLedger ledger_;
  double dt_ = 0.0, dt_crit_ = 0.0, skin_ = 0.0, growth_tolerance_ = 0.0;
  double force_dt_ = 0.0; // s, the history increment of the next force evaluation
  double time_ = 0.0;
  std::int64_t step_ = 0;
  int threads_ = 1;
  bool set_up_ = false;
  bool resuming_ = false; // setup() called by resume(): the state is a run's, not an input
  // The state model. The particles' x, y, vx, vy, omega have two copies: Particles p_ (read
  // by every accessor, the bonds, groups, sink and the polygon kernel) and the disc kernels'
  // Body records body_ (one line per particle). Which copy is current:
  //   Particles  body_ is stale or empty (after the second half kick; no disc kernel)
  //   Both       the last neighbour build or kick wrote both
  //   Bodies     a lazy kick wrote body_ only: p_ is behind until sync_particles()
  // Independently, the velocities are v_{n+1/2} while kick_pending_: the step's second half
  // kick is then fused into the next step's first pass.
  enum class Current { Particles, Both, Bodies };
  Current current_ = Current::Particles;
  bool kick_pending_ = false;
  double max_disp2_ = 0.0;
  // Fixed blocks of storage order (their number depends on N only), the unit of the threads'
  // static schedule and of every summation order: see force_kernel.cpp.
  std::vector<std::uint32_t> block_start_;
  std::vector<double> work_; // the blocks' borders: each particle's work, summed (make_blocks)
  std::vector<std::uint32_t> touch_;  // make_blocks: each particle's touching entries
  std::vector<std::size_t> regular_;  // make_blocks: per chunk, particles patterned as the last
  std::vector<std::vector<Far>> far_; // [source block * n_blocks + target block]
  std::vector<BlockSums> block_sums_;
  std::vector<Body> body_; // disc scenes only (kernel_team_), else empty
  // The polygon kernel's contact of each pair and wall entry and its chunks' energy figures
  // (shape/polygon_contact.cpp), kept across steps.
  struct ContactResult {
    double fx, fy, ti, tj; // N, N m: on i, and the torque on j
    bool touching;
  };
  std::vector<ContactResult> pair_results_, wall_results_;
  std::vector<BlockSums> chunk_sums_;
  PolygonPoses poses_; // the polygons' world vertices at this evaluation
  void make_blocks();
  void sync_bodies();           // body_ from p_
  void sync_particles();        // p_'s x, y, vx, vy, omega from body_ (after lazy kicks)
  std::size_t cut_by_sink_ = 0; // grains the sink cut out of the initial state at setup
  double cut_mass_ = 0.0;       // kg, their mass
  void (*kernel_)(System&) = nullptr;
  // The disc kernels' pair pass (Settings::pair_pass): which one the step runs, and under
  // auto the trial that times both over interleaved steps every kTunePeriod steps.
  bool vector_pass_ = true;
  struct PassTrial {
    std::int64_t next = 0;      // step at which the next trial starts
    int left = 0;               // trial steps still to run (0: none under way)
    double seconds[2] = {0, 0}; // kernel time of the branching [0] and vectorised [1] steps
  } trial_;
  void choose_pair_pass();                         // before a step's parallel region
  void time_pair_pass(double kernel_seconds);      // after it
  std::chrono::steady_clock::time_point kick_end_; // for the phase timings
  bool kernel_team_ = false;                       // kernel_ runs as a team (else one thread)
  bool keep_dashpot_ = false; // the list keeps dashpot forces for the exact dissipation
  bool keep_roll_ = false;    // the list keeps rolling torques (the rolling ledger needs them)
  BondSet bonds_;
  bool bond_contacts_ = false;
  std::vector<BoundaryGroup> groups_;
  ReleasedSupport support_;
  Sink sink_;
  DomainLimit limit_;
  std::vector<Removal> removals_;
  std::size_t n_initial_ = 0, extra_builds_ = 0; // extra_builds_: the build the indices match
  double initial_mass_ = 0.0;
};

} // namespace dem
