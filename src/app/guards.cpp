// State guards: per-rank scans, one reduction, the first failing rank's diagnostic broadcast.
#include "sbdem/app/guards.hpp"

#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace sbdem {

namespace {

bool finite(Vec3 v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

std::string describe_particle(const Simulation& sim, std::size_t k, const std::string& what) {
  const ParticleStore& ps = sim.particles();
  const Vec3 x = ps.position[k], v = ps.velocity[k];
  std::ostringstream m;
  m.precision(6);
  m << "step " << sim.step_count() << " (t = " << sim.time() << " s): particle " << ps.id[k] << " "
    << what << "; position (" << x.x << ", " << x.y << ", " << x.z << ") m, velocity (" << v.x
    << ", " << v.y << ", " << v.z << ") m/s, radius " << ps.radius[k] << " m; contact partners:";
  const PairList& pl = sim.pairs();
  const IncidenceRows& rows = sim.incidence_rows();
  int shown = 0;
  if (k < rows.begin.size() - 1)
    for (std::uint32_t s = rows.begin[k]; s < rows.begin[k + 1] && shown < 12; ++s, ++shown) {
      const std::size_t p = rows.side[s] / 2;
      const std::uint32_t partner = rows.side[s] % 2 == 0 ? pl.second[p] : pl.first[p];
      m << " " << ps.id[partner];
    }
  if (shown == 0) m << " none";
  return m.str();
}

// The message of the lowest rank that has one, on every rank ("" when none has).
std::string first_message(MPI_Comm comm, const std::string& mine) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  int candidate = mine.empty() ? size : rank, first = size;
  MPI_Allreduce(&candidate, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == size) return {};
  int length = rank == first ? static_cast<int>(mine.size()) : 0;
  MPI_Bcast(&length, 1, MPI_INT, first, comm);
  std::string text(static_cast<std::size_t>(length), ' ');
  if (rank == first) text = mine;
  MPI_Bcast(text.data(), length, MPI_CHAR, first, comm);
  return "rank " + std::to_string(first) + ": " + text;
}

}  // namespace

GuardLimits guard_limits(const Scene& s, const DerivedParameters& d) {
  GuardLimits g;
  if (s.kind != SceneKind::split_bottom) return g;
  const double margin = 4.0 * d.radius_max_m;
  g.bounded = true;
  g.r_min_m = s.geometry.r_inner_m - margin;
  g.r_max_m = s.geometry.r_outer_m + margin;
  g.z_min_m = -margin;
  // The loose initial fill stands about three times the fill height; anything far above is lost.
  g.z_max_m = 10.0 * s.geometry.fill_height_m + 50.0 * d.radius_max_m;
  return g;
}

ParticleBounds particle_bounds(const GuardLimits& g) {
  ParticleBounds b;
  if (!g.bounded) return b;
  b.r2_min_m2 = g.r_min_m > 0.0 ? g.r_min_m * g.r_min_m : 0.0;
  b.r2_max_m2 = g.r_max_m * g.r_max_m;
  b.z_min_m = g.z_min_m;
  b.z_max_m = g.z_max_m;
  return b;
}

StateGuard::StateGuard(const GuardLimits& limits, double mean_diameter_m)
    : limits_(limits), bounds_(particle_bounds(limits)), diameter_m_(mean_diameter_m) {}

std::string StateGuard::first_bad_particle(const Simulation& sim) const {
  const ParticleStore& ps = sim.particles();
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (!finite(ps.position[k]) || !finite(ps.velocity[k]) || !finite(ps.angular_velocity[k]))
      return describe_particle(sim, k, "has a NaN or infinite state (unstable integration?)");
    if (!bounds_.contains(ps.position[k])) return describe_particle(sim, k, "escaped the cell");
  }
  return {};
}

std::vector<std::string> StateGuard::check(const Simulation& sim, bool warn,
                                           double known_overlap_m) {
  const MPI_Comm comm = sim.domain().comm();
  const std::string bad = first_message(comm, first_bad_particle(sim));
  if (!bad.empty()) throw RunFailure(bad);
  const ContactStats cs = sim.contact_stats();
  const double now = std::max(cs.max_overlap_m, known_overlap_m) / diameter_m_;
  max_overlap_fraction_ = std::max(max_overlap_fraction_, now);
  std::vector<std::string> warnings;
  if (now > limits_.overlap_stop_fraction) {
    std::ostringstream m;
    m << "step " << sim.step_count() << ": an overlap of " << now * 100.0
      << " % of the mean diameter exceeds the limit of " << limits_.overlap_stop_fraction * 100.0
      << " %: the contacts are too soft for this load (raise "
      << "material.stiffness or lower gravity.g), the drive starts too abruptly "
         "(time.spinup_degrees) "
      << "or particles are trapped between moving walls";
    throw RunFailure(m.str());
  }
  if (warn && now > limits_.overlap_warn_fraction && !warned_overlap_) {
    warned_overlap_ = true;
    std::ostringstream m;
    m << "step " << sim.step_count() << ": largest overlap " << now * 100.0
      << " % of the mean diameter (above " << limits_.overlap_warn_fraction * 100.0
      << " %; the run stops above " << limits_.overlap_stop_fraction * 100.0 << " %)";
    warnings.push_back(m.str());
  }
  return warnings;
}

}  // namespace sbdem
