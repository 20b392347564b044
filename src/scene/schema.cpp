// The scene schema (see the header): one table of sections and keys, each key bound to its
// member of Scene (src/scene/binding.hpp) with its unit, its allowed values, its meaning and
// its restart rule; a section's check holds the rules between its keys (src/scene/checks.cpp).
// Over 400 lines: the schema table itself, one entry per key (the whole outside contract); the
// averaging, output and parallel sections are in schema_runs.cpp.
// A key without kinds takes its section's; a key's default is its member's initializer
// unless default_note says it in words.
#include "sbdem/scene/schema.hpp"

#include "schema_parts.hpp"
#include "section_checks.hpp"

namespace sbdem {

namespace schema_parts {

// gravity.g: a magnitude along -z, or the vector; written as the magnitude when it points
// along -z.
Binding gravity_binding() {
  Binding b;
  b.type = K::number_or_vector3;
  b.set = [](Scene& s, std::size_t, const KeyValue& v) {
    const double* g = std::get_if<double>(&v);
    s.gravity_m_s2 = g != nullptr ? Vec3{0.0, 0.0, 0.0 - *g} : std::get<Vec3>(v);
  };
  b.get = [](const Scene& s, std::size_t) -> std::optional<std::string> {
    const Vec3 g = s.gravity_m_s2;
    if (g.x == 0.0 && g.y == 0.0 && g.z <= 0.0) return binding::number_text(0.0 - g.z);
    return binding::vector_text(g);
  };
  return b;
}

// particles.list in [particles]: read as its own section (an array of tables).
Binding list_binding() {
  return Binding{.type = K::tables};
}

SectionSpec scene_section() {
  return {
      .name = "scene",
      .meaning = "What is simulated.",
      .keys = {{.name = "kind",
                .bind = at(&Scene::kind),
                .meaning = "`\"split_bottom\"`: the ring shear cell of [geometry], filled, "
                           "settled, glued and sheared (SPEC 3); `\"particles\"`: the particles "
                           "of particles.list or particles.file between the [[walls]], one phase.",
                .required = true},
               {.name = "seed",
                .bind = at(&Scene::seed),
                .range = {.sign = Sign::non_negative, .hint = "and at most 2^63 - 2"},
                .meaning = "Seed of the fill's radii and jitter, hashed with each particle id "
                           "(every rank count builds the same packing); 0 to 2^63 - 2."}}};
}

SectionSpec material_section() {
  using M = MaterialSpec;
  return {
      .name = "material",
      .meaning =
          "The contact law (SPEC 2, 2b): frictional Hookean spring-dashpot or Hertz-Mindlin, the "
          "same for pairs and walls.",
      .keys = {{.name = "contact_law",
                .bind = at(&Scene::material, &M::contact_law),
                .meaning = "`\"hooke\"`: the linear spring-dashpot of SPEC 2 (stiffness, "
                           "tangential ratios); `\"hertz_mindlin\"`: Hertz normal force and "
                           "no-slip Mindlin tangential stiffness from youngs_modulus and "
                           "poisson_ratio, damping that keeps restitution (SPEC 2b)."},
               {.name = "youngs_modulus",
                .bind = at(&Scene::material, &M::youngs_modulus_Pa),
                .unit = "Pa",
                .range = positive,
                .meaning = "hertz_mindlin: Young's modulus E of the particles (and walls)."},
               {.name = "poisson_ratio",
                .bind = at(&Scene::material, &M::poisson_ratio),
                .range = {.lo = 0.0, .hi = 0.5, .hi_open = true},
                .meaning = "hertz_mindlin: Poisson ratio nu; E* = E / (2 (1 - nu^2)), "
                           "G* = E / (4 (2 - nu)(1 + nu))."},
               {.name = "impact_speed",
                .bind = at(&Scene::material, &M::impact_speed_m_s),
                .unit = "m/s",
                .range = positive,
                .meaning = "hertz_mindlin: impact speed v of a mean pair the contact time "
                           "t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5) is taken at (dt = t_c / "
                           "dt_fraction; a faster impact is shorter)."},
               {.name = "density",
                .bind = at(&Scene::material, &M::density_kg_m3),
                .unit = "kg/m^3",
                .range = positive,
                .meaning = "Particle density.",
                .on_restart = R::same_cell},
               {.name = "stiffness",
                .bind = at(&Scene::material, &M::stiffness_N_m),
                .unit = "N/m",
                .range = positive,
                .meaning = "hooke: normal spring constant k_n."},
               {.name = "restitution",
                .bind = at(&Scene::material, &M::restitution),
                .range = unit_interval,
                .meaning = "Normal restitution e of a pair of mean particles: eta_n = -2 ln(e) "
                           "sqrt(m_r k_n / (pi^2 + ln(e)^2)), m_r = m/2 (at fixed e, eta_n "
                           "scales with sqrt(k_n)). Every pair, the smallest included, must stay "
                           "underdamped."},
               {.name = "friction",
                .bind = at(&Scene::material, &M::friction),
                .range = non_negative,
                .meaning = "Coulomb friction coefficient mu_p (0: no tangential springs)."},
               {.name = "tangential_stiffness_ratio",
                .bind = at(&Scene::material, &M::tangential_stiffness_ratio),
                .range = non_negative,
                .meaning = "k_t / k_n (> 0 when friction > 0).",
                .default_note = "2/7"},
               {.name = "tangential_damping_ratio",
                .bind = at(&Scene::material, &M::tangential_damping_ratio),
                .range = non_negative,
                .meaning = "eta_t / eta_n."},
               {.name = "rolling_friction",
                .bind = at(&Scene::material, &M::rolling_friction),
                .range = {.lo = 0.0, .hi = 1.0, .hi_open = true},
                .meaning = "Rolling friction mu_r of the elastic-plastic rolling torque (SPEC 2b, "
                           "either law): k_r = 2.25 k_n mu_r^2 R*^2, cut at mu_r R* |F_n|. 0: no "
                           "rolling resistance (the law's passes without it)."},
               {.name = "rolling_damping",
                .bind = at(&Scene::material, &M::rolling_damping),
                .range = {.lo = 0.0, .hi = 1.0},
                .meaning = "Rolling damping ratio zeta: eta_r = 2 zeta sqrt(I_r k_r), I_r the "
                           "pair's reduced inertia about the contact point (used when "
                           "rolling_friction > 0)."}},
      .check = check_material};
}

SectionSpec gravity_section() {
  return {.name = "gravity",
          .meaning = "Gravity.",
          .keys = {{.name = "g",
                    .bind = gravity_binding(),
                    .unit = "m/s^2",
                    .range = {.sign = Sign::non_negative,
                              .hint = "(a magnitude along -z; give a 3-vector for another "
                                      "direction)"},
                    .meaning = "A magnitude along -z, or a 3-vector. At 0 nothing packs a "
                               "split_bottom fill (see preparation.settle_ke_fraction)."}}};
}

SectionSpec time_section() {
  using T = TimeSpec;
  return {
      .name = "time",
      .meaning = "Time step and run length.",
      .keys = {{.name = "dt_fraction",
                .bind = at(&Scene::time, &T::dt_fraction),
                .range = positive,
                .meaning = "dt = t_c / dt_fraction, t_c the contact time of a mean pair; dt must "
                           "stay below the stability bound 2 / sqrt(12 k_n / m_min) of the "
                           "smallest particle."},
               {.name = "duration",
                .bind = at(&Scene::time, &T::duration_s),
                .unit = "s",
                .range = positive,
                .meaning = "Simulated time of the run (split_bottom: of the shear phase).",
                .default_note = "not set",
                .on_restart = R::may_change},
               {.name = "rotation_degrees",
                .bind = at(&Scene::time, &T::rotation_degrees),
                .unit = "degrees",
                .range = positive,
                .meaning = "Length of the shear phase as the angle the drive turns (needs "
                           "geometry.rotation_hz > 0).",
                .kinds = U::split_bottom,
                .default_note = "180 (half a revolution) when neither duration nor steps is given",
                .on_restart = R::may_change},
               {.name = "spinup_degrees",
                .bind = at(&Scene::time, &T::spinup_degrees),
                .unit = "degrees",
                .range = non_negative,
                .meaning = "The drive's rate rises linearly from 0 while it turns this angle (0: "
                           "full rate at once); at most rotation_degrees.",
                .kinds = U::split_bottom},
               {.name = "steps",
                .bind = at(&Scene::time, &T::steps),
                .range = positive,
                .meaning = "Run exactly this many steps (split_bottom: shear steps); wins over "
                           "duration and rotation_degrees.",
                .default_note = "not set",
                .on_restart = R::may_change},
               {.name = "allow_unstable_dt",
                .bind = at(&Scene::time, &T::allow_unstable_dt),
                .meaning = "Accept dt above the stability bound (the guards stop a run that "
                           "blows up).",
                .on_restart = R::may_change}},
      .check = check_time};
}

SectionSpec geometry_section() {
  using G = GeometrySpec;
  return {
      .name = "geometry",
      .kinds = U::split_bottom,
      .meaning = "The split-bottom cell (SPEC 3): a periodic wedge of an annulus about the z axis.",
      .keys = {{.name = "r_inner",
                .bind = at(&Scene::geometry, &G::r_inner_m),
                .unit = "m",
                .range = positive,
                .meaning = "Radius of the static inner cylinder.",
                .on_restart = R::same_cell},
               {.name = "r_split",
                .bind = at(&Scene::geometry, &G::r_split_m),
                .unit = "m",
                .range = positive,
                .meaning = "Where the bottom splits: r < r_split is static, r > r_split turns "
                           "with the outer cylinder.",
                .on_restart = R::same_cell},
               {.name = "r_outer",
                .bind = at(&Scene::geometry, &G::r_outer_m),
                .unit = "m",
                .range = positive,
                .meaning = "Radius of the rotating outer cylinder; 0 < r_inner < r_split < "
                           "r_outer.",
                .on_restart = R::same_cell},
               {.name = "sector_degrees",
                .bind = at(&Scene::geometry, &G::sector_degrees),
                .unit = "degrees",
                .range = {.sign = Sign::positive, .lo = 0.0, .hi = 360.0, .lo_open = true},
                .meaning = "Angle of the periodic wedge (360: the full ring, no seam). A wedge "
                           "must be one interaction range (2 a_max + skin) wide at r_inner + "
                           "a_min and hold one fill site (2.1 a_max) on the outer ring.",
                .on_restart = R::same_cell},
               {.name = "rotation_hz",
                .bind = at(&Scene::geometry, &G::rotation_hz),
                .unit = "1/s",
                .range = non_negative,
                .meaning = "Omega / 2 pi of the outer cylinder and the outer bottom (0 needs "
                           "time.duration or time.steps)."},
               {.name = "fill_height",
                .bind = at(&Scene::geometry, &G::fill_height_m),
                .unit = "m",
                .range = positive,
                .meaning = "Height of the bed: with preparation.fill_fraction it sizes the "
                           "particle count (unless particles.count)."}},
      .check = check_geometry};
}

SectionSpec particles_section() {
  using P = ParticlesSpec;
  return {
      .name = "particles",
      .meaning =
          "Sizes of a generated packing (split_bottom) or the explicit particles (particles).",
      .keys = {{.name = "radius_mean",
                .bind = at(&Scene::particles, &P::radius_mean_m),
                .unit = "m",
                .range = positive,
                .meaning = "Mean radius: split_bottom radii are uniform in [a_min, a_max] with "
                           "this mean; it sets the mean pair of the contact law and the default "
                           "bins.",
                .default_note = "0.0011 (split_bottom); the mean of the listed radii (particles)",
                .on_restart = R::same_cell},
               {.name = "radius_ratio",
                .bind = at(&Scene::particles, &P::radius_ratio),
                .range = {.lo = 1.0},
                .meaning = "a_max / a_min.",
                .kinds = U::split_bottom,
                .on_restart = R::same_cell},
               {.name = "count",
                .bind = at(&Scene::particles, &P::count),
                .range = positive,
                .meaning = "Number of particles, instead of sizing by geometry.fill_height; the "
                           "fill lattice must hold them below 10 fill heights.",
                .kinds = U::split_bottom,
                .default_note = "not set (from geometry.fill_height)"},
               {.name = "list",
                .bind = list_binding(),
                .meaning = "The explicit particles: [[particles.list]] tables or an array of "
                           "inline tables (see particles.list).",
                .kinds = U::particles,
                .default_note = "none"},
               {.name = "file",
                .bind = at(&Scene::particles, &P::file),
                .meaning = "A LAMMPS/LIGGGHTS data file (atom_style sphere: `id type diameter "
                           "density x y z`, optional Velocities; plain or gzip) whose atoms are "
                           "the particles, instead of list. Its density must be "
                           "material.density; overlaps between its particles are accepted (a "
                           "settled packing), a particle behind a wall is not. Relative paths "
                           "are taken from the current directory.",
                .kinds = U::particles,
                .default_note = "not set"}},
      .check = check_particles};
}

SectionSpec particles_list_section() {
  using P = ParticleEntry;
  return {.name = "particles.list",
          .tables = true,
          .kinds = U::particles,
          .meaning = "One explicit particle per table; particle ids follow the list order.",
          .keys = {{.name = "position",
                    .bind = listed(&P::position_m),
                    .unit = "m",
                    .meaning = "Centre.",
                    .required = true},
                   {.name = "velocity",
                    .bind = listed(&P::velocity_m_s),
                    .unit = "m/s",
                    .meaning = "Initial velocity; it must not carry the particle a radius in one "
                               "step.",
                    .default_note = "[0, 0, 0]"},
                   {.name = "angular_velocity",
                    .bind = listed(&P::angular_velocity_rad_s),
                    .unit = "rad/s",
                    .meaning = "Initial angular velocity (below 1 rad per step).",
                    .default_note = "[0, 0, 0]"},
                   {.name = "radius",
                    .bind = listed(&P::radius_m),
                    .unit = "m",
                    .range = positive,
                    .meaning = "Radius.",
                    .required = true},
                   {.name = "fixed",
                    .bind = listed(&P::fixed),
                    .meaning = "Held in place (does not "
                               "move)."}},
          .count =
              [](const Scene& s) { return s.particles.file.empty() ? s.particles.list.size() : 0; },
          .resize = [](Scene& s, std::size_t n) { s.particles.list.resize(n); }};
}

SectionSpec walls_section() {
  using W = WallEntry;
  return {.name = "walls",
          .tables = true,
          .kinds = U::particles,
          .meaning =
              "Smooth walls of a particles scene ([[walls]] tables); every particle must start "
              "on the particle side of every wall.",
          .keys = {{.name = "kind",
                    .bind = wall(&W::kind),
                    .meaning = "`\"plane\"`, or `\"cylinder\"` (about the z axis)."},
                   {.name = "point",
                    .bind = wall(Wall::plane, &W::point_m),
                    .unit = "m",
                    .meaning = "Plane: a point of the plane at t = 0.",
                    .required = true},
                   {.name = "normal",
                    .bind = wall(Wall::plane, &W::normal_given),
                    .meaning = "Plane: its normal, pointing into the particles' side (normalised "
                               "when read).",
                    .required = true},
                   {.name = "velocity",
                    .bind = wall(Wall::plane, &W::velocity_m_s),
                    .unit = "m/s",
                    .meaning = "Plane: its prescribed translation velocity. The normal part moves "
                               "the plane (a piston: at time t it passes through point + (velocity "
                               ". n) n t); the tangential part drags the particles along it (a "
                               "belt). The wall's velocity enters the dashpots and friction, its "
                               "work the energy balance.",
                    .default_note = "[0, 0, 0]"},
                   {.name = "radius",
                    .bind = wall(Wall::cylinder, &W::radius_m),
                    .unit = "m",
                    .range = positive,
                    .meaning = "Cylinder: its radius about the z axis.",
                    .required = true},
                   {.name = "side",
                    .bind = wall(Wall::cylinder, &W::side),
                    .meaning = "Cylinder: `\"inside\"` (the particles are at r < radius: an outer "
                               "wall) or `\"outside\"` (r > radius: an inner wall)."}},
          .check = check_wall,
          .count = [](const Scene& s) { return s.walls.size(); },
          .resize = [](Scene& s, std::size_t n) { s.walls.resize(n); },
          .variant = [](const Scene& s, std::size_t i) { return enum_name(s.walls[i].kind); },
          .entry_noun = "wall"};
}

SectionSpec preparation_section() {
  using P = PreparationSpec;
  return {.name = "preparation",
          .kinds = U::split_bottom,
          .meaning =
              "Before shearing (SPEC 3): fill, settle frictionless under gravity, glue the "
              "wall shells, write prepared.h5.",
          .keys = {
              {.name = "settle_ke_fraction",
               .bind = at(&Scene::preparation, &P::settle_ke_fraction),
               .range = positive,
               .meaning = "Settled when the mean kinetic energy per particle is below "
                          "settle_ke_fraction * E, checked every 200 steps once the top of the "
                          "fill could have fallen to the bottom; E = m g d (m, d: mass and "
                          "diameter of a mean particle, g = |gravity.g|). At g = 0 nothing packs "
                          "the fill (it stays the loose lattice) and E = m (d / t_c)^2, a mean "
                          "particle moving a diameter per contact time: settling then only "
                          "waits for the motion to die out."},
              {.name = "settle_max",
               .bind = at(&Scene::preparation, &P::settle_max_s),
               .unit = "s",
               .range = positive,
               .meaning = "Settling ends after this much simulated time at most. A bed that has "
                          "not met the criterion by then ends the run with exit 1 "
                          "(checkpoint.h5 and a run.json saying why are kept), unless "
                          "allow_unsettled."},
              {.name = "allow_unsettled",
               .bind = at(&Scene::preparation, &P::allow_unsettled),
               .meaning = "Glue and shear a bed that did not settle within settle_max (run.json "
                          "then says so: protocol.settle.settled false, protocol.packing_source "
                          "\"not settled\"). It may change on --restart.",
               .on_restart = R::may_change},
              {.name = "shell_radii",
               .bind = at(&Scene::preparation, &P::shell_radii),
               .range = non_negative,
               .meaning = "Thickness of the glued wall shells in mean radii (particles whose "
                          "centre is this close to a wall; bottom particles near the split stay "
                          "free)."},
              {.name = "fill_fraction",
               .bind = at(&Scene::preparation, &P::fill_fraction),
               .range =
                   {.sign = Sign::positive, .lo = 0.0, .hi = 1.0, .lo_open = true, .hi_open = true},
               .meaning = "Packing fraction assumed when sizing the count by "
                          "geometry.fill_height."},
              {.name = "packing",
               .bind = at(&Scene::preparation, &P::packing),
               .meaning = "Start from a packing instead of a fill: a prepared.h5 of an earlier "
                          "run (same cell and particles; shears at once, or re-settles first "
                          "when gravity or stiffness differ), or a LAMMPS/LIGGGHTS data file "
                          "(atom_style sphere, plain or gzip) of particles inside this cell, "
                          "which is then settled, glued and sheared like a fill. Relative paths "
                          "are taken from the current directory.",
               .default_note = "not set (fill the cell)"}}};
}

SectionSpec neighbors_section() {
  return {.name = "neighbors",
          .meaning = "Neighbour lists.",
          .keys = {{.name = "skin_fraction",
                    .bind = at(&Scene::neighbors, &NeighborSpec::skin_fraction),
                    .range = positive,
                    .meaning = "Verlet skin as a fraction of the mean diameter; lists rebuild "
                               "when a particle or a moving plane moved more than half the "
                               "skin."}}};
}

std::vector<SectionSpec> make_schema() {
  std::vector<SectionSpec> schema = {
      scene_section(),       material_section(),  gravity_section(),        time_section(),
      geometry_section(),    particles_section(), particles_list_section(), walls_section(),
      preparation_section(), neighbors_section(), averaging_section(),      output_section(),
      parallel_section()};
  for (SectionSpec& sec : schema)
    for (KeySpec& k : sec.keys)
      if (k.kinds == U::both) k.kinds = sec.kinds;
  return schema;
}

}  // namespace schema_parts

bool kind_uses(KindUse use, SceneKind kind) {
  return use == KindUse::both ||
         (use == KindUse::split_bottom) == (kind == SceneKind::split_bottom);
}

const char* kind_name(SceneKind kind) {
  return enum_name(kind);
}

const std::vector<SectionSpec>& scene_schema() {
  static const std::vector<SectionSpec> schema = schema_parts::make_schema();
  return schema;
}

bool section_present(const SectionSpec& sec, const Scene& s) {
  return !sec.present || sec.present(s);
}

std::size_t section_entries(const SectionSpec& sec, const Scene& s) {
  return sec.count ? sec.count(s) : 1;
}

const SectionSpec* find_section_spec(std::string_view name) {
  for (const auto& s : scene_schema())
    if (s.name == name) return &s;
  return nullptr;
}

}  // namespace sbdem
