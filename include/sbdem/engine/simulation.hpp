// The engine: particle store, contact lists, walls and the time step that ties them.
//
// step() = kick+drift, prescribed motion and predict in one pass (advance), rebuild when any
// particle (or a moving plane) moved more than half the skin (agreed over all ranks), ghost
// refresh, contact forces, final kick (left pending for the next step's advance pass unless
// something looks at the particles in between: complete_kick). The state guards' figures ride along
// at no extra cost: the advance pass compares each particle with ParticleBounds, the force passes
// keep their largest overlap, and the rebuild check's one all-reduce carries both (StepChecks).
// Plane walls with a normal velocity move: at time t a plane passes through its point at t = 0
// plus (v . n) n t.
// The physics variant (frictional or not) is chosen once per phase through a member
// function pointer to a template instantiation; nothing is decided per contact.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/contact/history.hpp"
#include "sbdem/contact/pair_forces.hpp"
#include "sbdem/domain/domain.hpp"
#include "sbdem/engine/energy.hpp"
#include "sbdem/geometry/walls.hpp"
#include "sbdem/geometry/wedge.hpp"
#include "sbdem/integrate/verlet.hpp"
#include "sbdem/neighbors/pair_list.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

struct EngineConfig {
  ContactParams contact;
  double dt_s = 0.0;
  double skin_m = 0.0;
  Vec3 gravity_m_s2;
  bool friction = true;           // tangential springs and Coulomb sliding on
  bool store_pair_forces = true;  // keep each pair's force in the list (the averaging reads
                                  // it); off: the pass skips that store
  double sector_degrees = 360.0;  // periodic wedge angle (360: no seam)
  DecompositionKind decomposition = DecompositionKind::sectors;
};

// What the observables series records of the engine's state (global: summed exactly over the
// ranks, core/exact_sum.hpp, so the same bits on any number of ranks): the free particles'
// energies and the torques about +z that the free particles exert on the rotating part of the
// cell (the outer cylinder, the bottom beyond r_split and the particles glued to them) and on
// its static part (every other wall and glued or fixed particle), from the forces of the last
// force pass (the walls' stored contact forces at their contact points, the glued particles'
// forces and torques): no cost in the step.
struct Observed {
  double kinetic_translational_J = 0.0, kinetic_rotational_J = 0.0;
  double potential_gravity_J = 0.0, elastic_J = 0.0;  // -m g . x; the contact springs
  double torque_rotating_N_m = 0.0, torque_static_N_m = 0.0;
};

struct ContactStats {  // global
  std::int64_t pair_contacts = 0;
  std::int64_t wall_contacts = 0;
  double max_overlap_m = 0.0;
};

// Wall-clock time spent in each phase of the step on this rank since the last reset, s.
// Communication waits show up in the phase that waits (ghosts, rebuild_check).
struct PhaseTimes {
  double integrate = 0.0;      // kicks, drift, prescribed motion, velocity prediction
  double rebuild_check = 0.0;  // displacement test and its all-reduce over ranks
  double rebuild = 0.0;        // wrap, migration, spatial sort, ghost plan, pair and wall lists
  double ghosts = 0.0;         // per-step ghost refresh
  double pair_contacts = 0.0;  // pair force pass
  double wall_contacts = 0.0;  // wall force passes
  std::int64_t steps = 0;      // steps timed
  double total() const {
    return integrate + rebuild_check + rebuild + ghosts + pair_contacts + wall_contacts;
  }
};

// The region every owned particle must stay in, checked in the integration pass (a compare
// chain per particle, no extra loop): outside, or not finite, shows in StepChecks.
struct ParticleBounds {
  double r2_min_m2 = 0.0, r2_max_m2 = 1e300;  // m^2, squared distance from the z axis
  double z_min_m = -1e150, z_max_m = 1e150;   // m
  bool contains(Vec3 x) const {
    const double r2 = x.x * x.x + x.y * x.y;
    return r2 >= r2_min_m2 && r2 <= r2_max_m2 && x.z >= z_min_m && x.z <= z_max_m;
  }
};

// What the passes of a step saw, agreed over all ranks in the step's one all-reduce (the
// rebuild check carries it): a particle outside the bounds (or not finite) after this step's
// drift, and the largest overlap of the force pass before it (the previous step's).
struct StepChecks {
  bool outside = false;
  double max_overlap_m = 0.0;  // m
};

// What a checkpoint carries besides the particle state: springs by key, clock, drive.
struct RestartState {
  ContactHistory springs;  // union over ranks is fine (same bits per key); one archive per wall
  double time_s = 0.0;
  std::int64_t step = 0;
  Drive drive;
};

class Simulation {
 public:
  // Every rank passes the same full initial particle set; each keeps what it owns. Global
  // ids must be exactly 0..N-1 (the count check at every rebuild relies on it).
  Simulation(MPI_Comm comm, const EngineConfig& cfg, ParticleStore particles,
             std::vector<Wall> walls);
  // Continue a run bit for bit: same full particle set on every rank (positions at rebuild
  // and accelerations included), springs, clock and drive from a checkpoint. The lists are
  // rebuilt without wrapping or resetting the rebuild positions, so the next rebuild comes
  // at the same step as in the uninterrupted run.
  Simulation(MPI_Comm comm, const EngineConfig& cfg, ParticleStore particles,
             std::vector<Wall> walls, const RestartState& restart);

  // This rank's springs by key (owned particles' contacts), for checkpoints (sorted).
  ContactHistory contact_history(ArchiveOrder order = ArchiveOrder::sorted) const;

  void step();
  void run_steps(std::int64_t n);
  // Switch friction on or off (off drops all springs: a frictionless phase keeps none).
  void set_friction(bool on);
  // Keep each pair's force in the list on the force passes from the next step on (the
  // averaging reads them after a step that samples), or stop: chosen per step by the driver,
  // outside the pass (a store of 24 bytes a pair that other steps skip).
  void store_pair_forces(bool on);
  // Start the prescribed rotation now: rotating particles' anchors are their positions. With
  // spinup_s > 0 the rate rises linearly to omega over that time, the moving walls' with it.
  void start_drive(double omega_rad_s, double spinup_s = 0.0);
  void set_walls(std::vector<Wall> walls);
  // The contact law from the next force pass on (a stiffness ramp); the elastic energy of the
  // contacts changes with it, outside the energy ledger.
  void set_contact_params(const ContactParams& p) { cfg_.contact = p; }
  void set_particle_bounds(const ParticleBounds& b) { bounds_ = b; }
  // Global, updated by every step (see StepChecks).
  const StepChecks& step_checks() const { return checks_; }

  Energies energies() const;
  ContactStats contact_stats() const;
  // Collective (engine/observe.cpp).
  Observed observe() const;
  // Collective: start the energy balance here (clears the ledger, records the energies).
  void reset_energy_ledger();
  // Collective: the balance since the last reset_energy_ledger().
  EnergyBalance energy_balance() const;
  // This rank's ledger and the start energies, for checkpoints; restore_energy_ledger takes
  // what this rank wrote (or, after a change of rank count, rank 0's figures on rank 0 and
  // zeros elsewhere: the ledger is a sum over ranks).
  const EnergyLedger& energy_ledger() const { return ledger_; }
  const Energies& energy_start() const { return energy_start_; }
  void restore_energy_ledger(const EnergyLedger& ledger, const Energies& start) {
    ledger_ = ledger, energy_start_ = start;
  }

  // The particles after the last step (its final kick completed first, see complete_kick).
  const ParticleStore& particles() const {
    complete_kick();
    return ps_;
  }
  ParticleStore& particles() {
    complete_kick();
    return ps_;
  }
  const PairList& pairs() const { return pairs_; }
  // The owned particles' incidence rows of the current list (built on the first call after a
  // rebuild: only the averaging and diagnostics need them).
  const IncidenceRows& incidence_rows() const;
  const std::vector<Wall>& walls() const { return walls_; }
  const std::vector<WallContacts>& wall_contacts() const { return wall_contacts_; }
  const EngineConfig& config() const { return cfg_; }
  const Domain& domain() const { return domain_; }
  const WedgeTransform& wedge() const { return wedge_; }
  double time() const { return time_s_; }
  std::int64_t step_count() const { return step_; }
  std::int64_t rebuild_count() const { return rebuilds_; }
  const PhaseTimes& phase_times() const { return times_; }
  void reset_phase_times() { times_ = PhaseTimes{}; }
  const Drive& drive() const { return drive_; }
  void set_time(double t_s, std::int64_t step) { time_s_ = t_s, step_ = step; }

  // Forces of the current state without advancing springs (after a state change).
  void recompute_forces();
  // Collective: rebuild the ownership map from the current particles, then rebuild.
  void repartition();
  std::int64_t total_particles() const { return n_total_; }

 private:
  // The set-up both starts share (restart: nullptr for a fresh start): the members, the
  // kernel, the walls' rates (on a restart the drive's, applied before the partition: the
  // order the bits depend on), the partition of the particles and N. The public constructors
  // then build the lists (fresh) or restore them with the springs (restart).
  Simulation(MPI_Comm comm, const EngineConfig& cfg, ParticleStore particles,
             std::vector<Wall> walls, const RestartState* restart);
  template <class Law, bool kFriction, bool kStoreForces>
  ContactPower compute_forces(double spring_dt_s);
  // Adds a force pass's energy figures to the ledger (dt_s = 0: only records the rates).
  void book_energy(const ContactPower& power, double dt_s);
  double prescribed_power_W() const;
  // This rank's energy sums (double: energies(); ExactSum: observe()), in one fixed order.
  template <class Sum>
  void add_energies(Sum& kinetic_t, Sum& kinetic_r, Sum& gravity, Sum& elastic) const;
  template <class Sum>
  void add_torques(Sum& rotating, Sum& fixed) const;
  // step() leaves its final kick (velocity Verlet's step 5) pending: the next step's advance
  // pass does it first (one pass over the particles instead of two, the same operations).
  // Whatever shows or changes the particles between steps completes it first: particles(),
  // energies() and the members that rebuild, recompute forces or change the drive.
  void complete_kick() const;
  void rebuild();
  void relist(const ContactHistory& history);
  void select_kernel();
  // Moving walls at the drive's current rate (during a spin-up; their full rates otherwise).
  void apply_drive_to_walls();
  void record_wall_rates();
  // Planes with a normal velocity at their place at time t; whether one crossed a multiple
  // of half the skin since t_prev (then the wall lists are rebuilt: a function of the time
  // only, so a restarted run rebuilds at the same steps).
  void move_planes(double t_s);
  bool planes_crossed_half_skin(double t_prev_s, double t_s) const;
  static double global_max_radius(MPI_Comm comm, const ParticleStore& ps);

  EngineConfig cfg_;
  WedgeTransform wedge_;
  Domain domain_;
  ParticleStore ps_;
  PairList pairs_;
  mutable IncidenceRows rows_;  // of pairs_, when rows_current_
  mutable bool rows_current_ = false;
  PairScratch pair_scratch_;
  std::vector<Wall> walls_;
  std::vector<WallContacts> wall_contacts_;
  Drive drive_;
  double max_radius_m_ = 0.0;
  std::int64_t n_total_ = 0;
  double time_s_ = 0.0;
  std::int64_t step_ = 0;
  std::int64_t rebuilds_ = 0;
  PhaseTimes times_;
  EnergyLedger ledger_;
  Energies energy_start_;
  std::vector<std::uint32_t> moving_prescribed_;  // owned rotating particles (local index)
  std::vector<double> wall_full_rate_;            // rad/s, each wall's rate as given
  struct PlaneMotion {                            // a plane that moves along its normal
    std::size_t wall;
    Vec3 origin_m;            // its point at t = 0
    double normal_speed_m_s;  // velocity . normal
  };
  std::vector<PlaneMotion> moving_planes_;
  mutable bool kick_pending_ = false;  // see complete_kick
  ParticleBounds bounds_;
  StepChecks checks_;
  double pass_max_overlap_m_ = 0.0;  // m, this rank's, of the last force pass
  ContactPower (Simulation::*force_pass_)(double) = nullptr;
};

}  // namespace sbdem
