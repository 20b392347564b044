// The scene as the engine sees it: every key of the scene file (SPEC section 7), parsed,
// defaulted and validated. Read from TOML by io/scene_file.cpp; its keys are listed once, in
// scene/schema.cpp. A member's initializer is the key's default.
// Choices are enums, each with its spellings in scene files right below it (spellings(E));
// enum_name() and enum_from() convert, once, where a scene is read or written.
// All quantities SI; every member states its unit.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "sbdem/core/error.hpp"
#include "sbdem/core/vec3.hpp"

namespace sbdem {

enum class SceneKind { split_bottom, particles };
constexpr auto spellings(SceneKind) {
  using K = SceneKind;
  return std::to_array<std::pair<K, const char*>>(
      {{K::split_bottom, "split_bottom"}, {K::particles, "particles"}});
}

// The contact law of the scene (contact/laws.hpp registers each law's type).
enum class ContactLawKind { hooke, hertz_mindlin };
constexpr auto spellings(ContactLawKind) {
  using L = ContactLawKind;
  return std::to_array<std::pair<L, const char*>>(
      {{L::hooke, "hooke"}, {L::hertz_mindlin, "hertz_mindlin"}});
}

struct MaterialSpec {
  ContactLawKind contact_law = ContactLawKind::hooke;
  double density_kg_m3 = 2000.0;
  double stiffness_N_m = 100.0;                   // k_n
  double restitution = 0.875;                     // e of a pair of mean particles, in (0, 1]
  double friction = 0.01;                         // mu_p
  double tangential_stiffness_ratio = 2.0 / 7.0;  // k_t / k_n
  double tangential_damping_ratio = 0.25;         // eta_t / eta_n
  double youngs_modulus_Pa = 1e7;                 // E (hertz_mindlin)
  double poisson_ratio = 0.3;                     // nu (hertz_mindlin), in [0, 0.5)
  double impact_speed_m_s = 1.0;                  // hertz_mindlin: the speed t_c is taken at
  double rolling_friction = 0.0;                  // mu_r, in [0, 1); 0: no rolling resistance
  double rolling_damping = 0.3;                   // zeta: eta_r = 2 zeta sqrt(I_r k_r), [0, 1]
};

struct TimeSpec {
  double dt_fraction = 50.0;               // dt = t_c / dt_fraction
  std::optional<double> duration_s;        // simulated time to run
  std::optional<double> rotation_degrees;  // split_bottom: run length as rotation angle
  double spinup_degrees = 0.0;             // split_bottom: the rate rises linearly from 0
                                           // while the drive turns this angle (0: at once)
  std::optional<std::int64_t> steps;       // run exactly this many steps (overrides both)
  bool allow_unstable_dt = false;          // accept dt above the stability bound
};

struct GeometrySpec {  // split_bottom cell (defaults: the published quarter cell)
  double r_inner_m = 0.01467;
  double r_split_m = 0.085;
  double r_outer_m = 0.110;
  double sector_degrees = 90.0;
  double rotation_hz = 0.01;  // Omega / 2 pi, 1/s
  double fill_height_m = 0.040;
};

struct ParticleEntry {  // one explicit particle of kind "particles"
  Vec3 position_m;
  Vec3 velocity_m_s;
  Vec3 angular_velocity_rad_s;
  double radius_m = 0.0;
  bool fixed = false;
};

struct ParticlesSpec {
  double radius_mean_m = 1.1e-3;
  bool radius_mean_given = false;     // the scene sets it (else: kind particles takes
                                      // the mean of the list's radii)
  double radius_ratio = 2.0;          // a_max / a_min
  std::optional<std::int64_t> count;  // generated packings: number of spheres
  std::vector<ParticleEntry> list;    // kind "particles" (or read from file)
  std::string file;                   // kind "particles": LAMMPS/LIGGGHTS data file the
                                      // list is read from (app/packing_import.cpp)
};

struct WallEntry {                      // kind "particles": [[walls]]
  enum class Kind { plane, cylinder };  // cylinder: about the z axis
  enum class Side { inside, outside };  // cylinder: particles at r < radius | r > radius
  Kind kind = Kind::plane;
  Vec3 point_m;              // plane: a point of the plane at t = 0
  Vec3 normal;               // plane: unit after validation, points into the particle side
  Vec3 normal_given;         // plane: the normal as written (the scene as run echoes it)
  Vec3 velocity_m_s;         // plane: translation velocity of the plane, m/s (its normal
                             // part moves the plane, its tangential part drags along it)
  double radius_m = 0.0;     // cylinder: radius about the z axis, m
  Side side = Side::inside;  // cylinder: inside (an outer wall) | outside (an inner wall)
};
constexpr auto spellings(WallEntry::Kind) {
  using K = WallEntry::Kind;
  return std::to_array<std::pair<K, const char*>>({{K::plane, "plane"}, {K::cylinder, "cylinder"}});
}
constexpr auto spellings(WallEntry::Side) {
  using S = WallEntry::Side;
  return std::to_array<std::pair<S, const char*>>({{S::inside, "inside"}, {S::outside, "outside"}});
}

struct NeighborSpec {
  double skin_fraction = 0.2;  // Verlet skin as a fraction of the mean diameter
};

struct AveragingSpec {
  // How particles and contacts are shared among the bins (averaging/toroidal.hpp).
  enum class Binning { volume, branch, centre };
  bool enabled = false;  // true when the scene has an [averaging] section
  double dr_m = 0.0, dz_m = 0.0;
  double start_degrees = 30.0;
  double interval_s = 0.0;  // simulated time between samples
  Binning binning = Binning::volume;
  double min_bulk_fraction = 0.9;  // valid bins: at least this part of the bin is bulk material
  std::optional<double> wall_margin_m;  // m, layered zone at walls and surface (unset: one d)
  double target_rel_error = 0.0;  // 1, end the run once band mu's relative error is this (0: off)
  // Azimuthal sub-sectors of the wedge for the spatial error (averaging/subsectors.hpp);
  // unset: automatic (each at least kSubsectorWidthDiameters wide); 0 or 1: off.
  std::optional<std::int64_t> error_subsectors;
};
constexpr auto spellings(AveragingSpec::Binning) {
  using B = AveragingSpec::Binning;
  return std::to_array<std::pair<B, const char*>>(
      {{B::volume, "volume"}, {B::branch, "branch"}, {B::centre, "centre"}});
}

struct OutputSpec {
  double snapshot_interval_s = 0.0;    // 0: only the final state
  double checkpoint_interval_s = 0.0;  // 0: only at the end
  double wall_limit_s = 0.0;  // stop cleanly (checkpoint) after this much wall time; 0: none
  double observables_interval_s = 0.01;  // simulated s between rows of observables.h5; 0: none
  double progress_interval_s = 2.0;      // wall-clock s between progress lines (0: every check)
  std::string author;                    // author of the outputs (H5MD /h5md/author); "": $USER
};

struct PreparationSpec {             // split_bottom: fill, settle, glue (SPEC section 3)
  double settle_ke_fraction = 1e-4;  // settled when mean KE per particle < this * m g d
  double settle_max_s = 5.0;         // simulated seconds of settling at most
  bool allow_unsettled = false;      // shear a bed that did not meet the criterion (else exit 1)
  double shell_radii = 2.0;          // glued wall shells, thickness in mean radii
  double fill_fraction = 0.6;        // packing fraction assumed when sizing by fill_height
  std::string packing;               // prepared packing (prepared.h5) to start shearing from,
                                     // or a LAMMPS/LIGGGHTS data file to settle from
};

struct ParallelSpec {
  // automatic: sectors where they fit the ranks, else METIS.
  enum class Decomposition { automatic, sectors, metis };
  Decomposition decomposition = Decomposition::automatic;
};
constexpr auto spellings(ParallelSpec::Decomposition) {
  using D = ParallelSpec::Decomposition;
  return std::to_array<std::pair<D, const char*>>(
      {{D::automatic, "auto"}, {D::sectors, "sectors"}, {D::metis, "metis"}});
}

struct Scene {
  std::string source_path;  // file it was read from ("<string>" for in-memory scenes)
  std::string source_text;  // the TOML as run (after --set overrides), echoed into outputs
  std::vector<std::string> overrides;  // the --set overrides as given ("section.key=value")
  SceneKind kind = SceneKind::particles;
  std::uint64_t seed = 1;
  MaterialSpec material;
  Vec3 gravity_m_s2{0.0, 0.0, -9.81};
  TimeSpec time;
  GeometrySpec geometry;
  ParticlesSpec particles;
  std::vector<WallEntry> walls;
  NeighborSpec neighbors;
  AveragingSpec averaging;
  OutputSpec output;
  ParallelSpec parallel;
  PreparationSpec preparation;
  std::vector<std::string> warnings;  // non-fatal notes from validation ("FILE: key: reason")
};

// Signed distance from x to a wall's surface, m (positive on the particle side).
double wall_gap(const WallEntry& wall, Vec3 x);

// An enum value's spelling in scene files, and the value of a spelling (nullopt: none).
template <class E>
constexpr const char* enum_name(E value) {
  for (const auto& [v, name] : spellings(value))
    if (v == value) return name;
  return "?";
}
template <class E>
constexpr std::optional<E> enum_from(std::string_view name) {
  for (const auto& [v, n] : spellings(E{}))
    if (name == n) return v;
  return std::nullopt;
}

}  // namespace sbdem
