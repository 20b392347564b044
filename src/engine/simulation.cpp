// The engine's step and its rebuild pipeline (archive springs, wrap and sort, ghosts,
// pair and wall lists, restore springs by key).
#include "sbdem/engine/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "sbdem/contact/laws.hpp"
#include "sbdem/core/heap.hpp"

namespace sbdem {

namespace {
// Adds the time since the last lap (or construction) to a phase counter.
class PhaseClock {
 public:
  void lap(double& phase_s) {
    const auto now = std::chrono::steady_clock::now();
    phase_s += std::chrono::duration<double>(now - last_).count();
    last_ = now;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};
}  // namespace

Simulation::Simulation(MPI_Comm comm, const EngineConfig& cfg, ParticleStore particles,
                       std::vector<Wall> walls)
    : Simulation(comm, cfg, std::move(particles), std::move(walls), nullptr) {
  rebuild();
  recompute_forces();
  release_free_memory();
}

Simulation::Simulation(MPI_Comm comm, const EngineConfig& cfg, ParticleStore particles,
                       std::vector<Wall> walls, const RestartState& restart)
    : Simulation(comm, cfg, std::move(particles), std::move(walls), &restart) {
  domain_.check_count(ps_, n_total_);
  ContactHistory history = restart.springs;
  history.walls.resize(walls_.size());
  if (history.rolling != has_rolling(cfg_.contact))
    throw std::invalid_argument(
        history.rolling ? "the checkpoint carries rolling angles but the run has no rolling "
                          "resistance (material.rolling_friction = 0)"
                        : "the checkpoint has no rolling angles (written without rolling "
                          "resistance, or by an older sbdem) but material.rolling_friction > 0");
  relist(history);
  release_free_memory();
}

Simulation::Simulation(MPI_Comm comm, const EngineConfig& cfg, ParticleStore particles,
                       std::vector<Wall> walls, const RestartState* restart)
    : cfg_(cfg),
      wedge_(cfg.sector_degrees),
      domain_(comm, wedge_, cfg.decomposition,
              2.0 * global_max_radius(comm, particles) + cfg.skin_m),
      ps_(std::move(particles)),
      walls_(std::move(walls)),
      wall_contacts_(walls_.size()) {
  if (restart != nullptr) drive_ = restart->drive, time_s_ = restart->time_s, step_ = restart->step;
  retain_freed_memory();
  max_radius_m_ = global_max_radius(comm, ps_);
  select_kernel();
  record_wall_rates();
  if (restart != nullptr) apply_drive_to_walls();  // a restart inside a spin-up
  domain_.partition(ps_);
  domain_.discard_foreign(ps_);
  n_total_ = domain_.sum(static_cast<std::int64_t>(ps_.n_owned));
}

ContactHistory Simulation::contact_history(ArchiveOrder order) const {
  ContactHistory h{archive_springs(ps_, pairs_, order), {}, has_rolling(cfg_.contact)};
  for (const auto& wc : wall_contacts_) h.walls.push_back(archive_wall_springs(ps_, wc));
  if (h.rolling) {  // every archive with its rolling column (lists without contacts have none)
    h.pairs.rolling.resize(h.pairs.keys.size());
    for (auto& w : h.walls) w.rolling.resize(w.ids.size());
  }
  return h;
}

double Simulation::global_max_radius(MPI_Comm comm, const ParticleStore& ps) {
  double a_max = 0.0;
  for (std::size_t k = 0; k < ps.n_owned; ++k) a_max = std::max(a_max, ps.radius[k]);
  MPI_Allreduce(MPI_IN_PLACE, &a_max, 1, MPI_DOUBLE, MPI_MAX, comm);
  return a_max;
}

void Simulation::repartition() {
  complete_kick();
  ps_.drop_ghosts();
  domain_.partition(ps_);
  rebuild();
}

// The pass table: [law (with or without rolling)][friction][store_pair_forces], the law's index
// chosen by visit_law.
void Simulation::select_kernel() {
  using Pass = ContactPower (Simulation::*)(double);
  force_pass_ = visit_law(cfg_.contact.law, has_rolling(cfg_.contact), [&](auto law) {
    using L = decltype(law);
    static constexpr Pass kPasses[2][2] = {
        {&Simulation::compute_forces<L, false, false>, &Simulation::compute_forces<L, false, true>},
        {&Simulation::compute_forces<L, true, false>, &Simulation::compute_forces<L, true, true>}};
    return kPasses[cfg_.friction][cfg_.store_pair_forces];
  });
}

void Simulation::store_pair_forces(bool on) {
  if (cfg_.store_pair_forces == on) return;
  cfg_.store_pair_forces = on;
  select_kernel();
}

void Simulation::set_friction(bool on) {
  complete_kick();
  cfg_.friction = on;
  if (!on) {
    std::fill(pairs_.spring.begin(), pairs_.spring.end(), Vec3{});
    std::fill(pairs_.rolling.begin(), pairs_.rolling.end(), Vec3{});
    for (auto& wc : wall_contacts_) {
      std::fill(wc.spring.begin(), wc.spring.end(), Vec3{});
      std::fill(wc.rolling.begin(), wc.rolling.end(), Vec3{});
    }
  }
  select_kernel();
}

void Simulation::set_walls(std::vector<Wall> walls) {
  complete_kick();
  walls_ = std::move(walls);
  wall_contacts_.assign(walls_.size(), WallContacts{});
  record_wall_rates();  // moving planes put where they are now
  rebuild();
}

void Simulation::record_wall_rates() {
  moving_planes_.clear();
  for (std::size_t w = 0; w < walls_.size(); ++w)
    if (const auto* p = std::get_if<PlaneWall>(&walls_[w]))
      if (const double vn = dot(p->velocity_m_s, p->normal); vn != 0.0)
        moving_planes_.push_back({w, p->point_m, vn});
  move_planes(time_s_);
  wall_full_rate_.clear();
  for (const Wall& w : walls_)
    wall_full_rate_.push_back(std::visit(
        [](const auto& wl) {
          if constexpr (requires { wl.omega_rad_s; }) return wl.omega_rad_s;
          return 0.0;
        },
        w));
}

void Simulation::move_planes(double t_s) {
  for (const PlaneMotion& m : moving_planes_) {
    PlaneWall& p = std::get<PlaneWall>(walls_[m.wall]);
    p.point_m = m.origin_m + (m.normal_speed_m_s * t_s) * p.normal;
  }
}

bool Simulation::planes_crossed_half_skin(double t_prev_s, double t_s) const {
  const double half_skin = 0.5 * cfg_.skin_m;
  for (const PlaneMotion& m : moving_planes_) {
    const double speed = std::abs(m.normal_speed_m_s);
    if (std::floor(speed * t_prev_s / half_skin) != std::floor(speed * t_s / half_skin))
      return true;
  }
  return false;
}

void Simulation::apply_drive_to_walls() {
  if (drive_.spinup_s <= 0.0 || drive_.omega_rad_s == 0.0) return;
  const double scale = drive_.rate_rad_s(time_s_) / drive_.omega_rad_s;
  for (std::size_t w = 0; w < walls_.size(); ++w)
    std::visit(
        [&](auto& wl) {
          if constexpr (requires { wl.omega_rad_s; }) wl.omega_rad_s = wall_full_rate_[w] * scale;
        },
        walls_[w]);
}

void Simulation::start_drive(double omega_rad_s, double spinup_s) {
  complete_kick();
  drive_ = Drive{omega_rad_s, time_s_, spinup_s};
  apply_drive_to_walls();
  for (std::size_t k = 0; k < ps_.n_owned; ++k) ps_.anchor[k] = ps_.position[k];
  prescribe_motion(ps_, time_s_, drive_);
  recompute_forces();
}

void Simulation::recompute_forces() {
  complete_kick();
  ps_.refresh_inverses();
  for (std::size_t k = 0; k < ps_.n_owned; ++k) {
    ps_.velocity_pred[k] = ps_.velocity[k];
    ps_.angular_velocity_pred[k] = ps_.angular_velocity[k];
  }
  stage_owned_for_pairs(ps_, pair_scratch_);
  domain_.update_ghosts(ps_, pair_scratch_);
  const ContactPower power = (this->*force_pass_)(0.0);
  pass_max_overlap_m_ = power.max_overlap_m;
  book_energy(power, 0.0);
  initial_accelerations(ps_, cfg_.gravity_m_s2);
}

void Simulation::step() {
  PhaseClock clock;
  const double t_prev = time_s_;
  time_s_ += cfg_.dt_s;
  ++step_;
  if (drive_.spinup_s > 0.0 && time_s_ - drive_.start_time_s <= drive_.spinup_s + cfg_.dt_s)
    apply_drive_to_walls();
  const bool planes = !moving_planes_.empty() && planes_crossed_half_skin(t_prev, time_s_);
  move_planes(time_s_);
  pair_scratch_.kinematics.resize(ps_.size());
  const double limit2 = 0.25 * cfg_.skin_m * cfg_.skin_m;  // half the skin, squared
  bool outside = false;
  const PendingKick kick{0.5 * cfg_.dt_s, cfg_.gravity_m_s2};  // dt is the run's: the last step's
  const bool moved =
      advance(ps_, cfg_.dt_s, time_s_, drive_, limit2, kick_pending_ ? &kick : nullptr,
              [&](std::size_t k, const verlet::Predicted& pred) {
                stage_for_pairs(ps_, k, pred.velocity, pred.angular_velocity, pair_scratch_);
                outside |= !bounds_.contains(ps_.position[k]);
              });
  kick_pending_ = false;
  clock.lap(times_.integrate);
  // One all-reduce: the rebuild decision, and the state guards' figures with it.
  double agreed[3] = {moved || planes ? 1.0 : 0.0, outside ? 1.0 : 0.0, pass_max_overlap_m_};
  domain_.max_in_place(agreed, 3);
  const bool stale = agreed[0] != 0.0;
  checks_ = StepChecks{agreed[1] != 0.0, agreed[2]};
  clock.lap(times_.rebuild_check);
  if (stale) {
    rebuild();
    predict_velocities(ps_, cfg_.dt_s);  // for the particles that came in, same bits for all
    stage_owned_for_pairs(ps_, pair_scratch_);
    clock.lap(times_.rebuild);
  }
  domain_.update_ghosts(ps_, pair_scratch_);
  clock.lap(times_.ghosts);
  const ContactPower power = (this->*force_pass_)(cfg_.dt_s);  // laps its own phases
  pass_max_overlap_m_ = power.max_overlap_m;
  clock = PhaseClock{};
  book_energy(power, cfg_.dt_s);
  kick_pending_ = true;  // the final kick: in the next advance pass, or complete_kick()
  clock.lap(times_.integrate);
  ++times_.steps;
}

// const: the particles' state after a step is the kicked one; the store is changed here only
// to finish computing it (a Simulation is never itself a const object).
void Simulation::complete_kick() const {
  if (!kick_pending_) return;
  final_kick(const_cast<ParticleStore&>(ps_), cfg_.dt_s, cfg_.gravity_m_s2);
  kick_pending_ = false;
}

void Simulation::run_steps(std::int64_t n) {
  for (std::int64_t s = 0; s < n; ++s) step();
}

template <class Law, bool kFriction, bool kStoreForces>
ContactPower Simulation::compute_forces(double spring_dt_s) {
  PhaseClock clock;
  ContactPower power;
  compute_pair_forces<Law, kFriction, kStoreForces>(cfg_.contact, spring_dt_s, ps_, pairs_,
                                                    pair_scratch_, power);
  clock.lap(times_.pair_contacts);
  for (std::size_t w = 0; w < walls_.size(); ++w)
    add_wall_forces<Law, kFriction>(cfg_.contact, spring_dt_s, walls_[w], wall_contacts_[w], ps_,
                                    pair_scratch_, power);
  clock.lap(times_.wall_contacts);
  return power;
}

// Work rate of the rotating glued particles on the rest: minus the power of the forces and
// torques acting on them (static ones do no work).
double Simulation::prescribed_power_W() const {
  double p = 0.0;
  for (std::uint32_t k : moving_prescribed_)
    p -= dot(ps_.force[k], ps_.velocity[k]) + dot(ps_.torque[k], ps_.angular_velocity[k]);
  return p;
}

void Simulation::book_energy(const ContactPower& power, double dt_s) {
  sbdem::book_energy(ledger_, power, power.wall_W + prescribed_power_W(), dt_s);
}

void Simulation::reset_energy_ledger() {
  ledger_ = EnergyLedger{0.0, 0.0, 0.0, ledger_.damping_W, ledger_.sliding_W, ledger_.walls_W};
  energy_start_ = energies();
}

EnergyBalance Simulation::energy_balance() const {
  double sums[3] = {ledger_.dissipated_damping_J, ledger_.dissipated_sliding_J,
                    ledger_.work_walls_J};
  MPI_Allreduce(MPI_IN_PLACE, sums, 3, MPI_DOUBLE, MPI_SUM, domain_.comm());
  EnergyBalance b;
  b.start = energy_start_;
  b.now = energies();
  b.dissipated_damping_J = sums[0];
  b.dissipated_sliding_J = sums[1];
  b.work_walls_J = sums[2];
  return b;
}

void Simulation::rebuild() {
  ContactHistory history = contact_history(ArchiveOrder::grouped);
  ps_.drop_ghosts();
  rotate_wraps(domain_.wrap_owned(ps_), wedge_, history);
  domain_.migrate(ps_, history);
  domain_.check_count(ps_, n_total_);
  for (std::size_t k = 0; k < ps_.n_owned; ++k) ps_.position_at_rebuild[k] = ps_.position[k];
  relist(history);
}

void Simulation::relist(const ContactHistory& history) {
  const NeighborSettings ns{cfg_.skin_m, max_radius_m_};
  ps_.permute(spatial_order(ps_, ns));
  ps_.refresh_inverses();
  domain_.make_ghosts(ps_);
  build_pair_list(ps_, domain_.bin_position(), domain_.image_shift(), ns, wedge_, pairs_);
  const bool rolling = has_rolling(cfg_.contact);
  restore_springs(ps_, history.pairs, pairs_, rolling);
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    build_wall_contacts(walls_[w], ps_, cfg_.skin_m, wall_contacts_[w]);
    restore_wall_springs(ps_, history.walls[w], wall_contacts_[w], rolling);
  }
  rows_current_ = false;
  moving_prescribed_.clear();
  for (std::size_t k = 0; k < ps_.n_owned; ++k)
    if (ps_.motion[k] == static_cast<std::uint8_t>(Motion::rotating))
      moving_prescribed_.push_back(static_cast<std::uint32_t>(k));
  ++rebuilds_;
}

const IncidenceRows& Simulation::incidence_rows() const {
  if (!rows_current_) build_incidence_rows(ps_, pairs_, rows_), rows_current_ = true;
  return rows_;
}

}  // namespace sbdem
