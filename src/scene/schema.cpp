// The scene schema (see the header): one table of sections and keys, each key with a value
// Over 400 lines: the schema table itself, one entry per key (the whole outside contract).
// getter. The markdown page walks the table with a default Scene of each kind for the
// defaults; the scene as run walks it with the scene itself. Numbers are written in
// shortest round-trip form, so the scene as run reads back to the same bits.
#include "sbdem/scene/schema.hpp"

#include <cstdint>
#include <sstream>
#include <toml.hpp>

#include "sbdem/core/text.hpp"

namespace sbdem {

namespace {

using Text = std::optional<std::string>;
using Getter = std::function<Text(const Scene&, std::size_t)>;

std::string vec_text(Vec3 v) {
  return "[" + toml_float(v.x) + ", " + toml_float(v.y) + ", " + toml_float(v.z) + "]";
}
std::string string_text(const std::string& s) {
  return toml::format(toml::value(s));
}
std::string bool_text(bool b) {
  return b ? "true" : "false";
}

// Getters of plain sections from a function of the scene.
template <class F>
Getter number(F f) {
  return [f](const Scene& s, std::size_t) -> Text { return toml_float(f(s)); };
}
template <class F>
Getter optional_number(F f) {
  return [f](const Scene& s, std::size_t) -> Text {
    const std::optional<double> v = f(s);
    return v ? Text(toml_float(*v)) : std::nullopt;
  };
}
template <class F>
Getter integer(F f) {
  return [f](const Scene& s, std::size_t) -> Text {
    const std::optional<std::int64_t> v = f(s);
    return v ? Text(std::to_string(*v)) : std::nullopt;
  };
}
template <class F>
Getter boolean(F f) {
  return [f](const Scene& s, std::size_t) -> Text { return bool_text(f(s)); };
}
template <class F>
Getter string(F f) {
  return [f](const Scene& s, std::size_t) -> Text {
    const std::string v = f(s);
    return v.empty() ? std::nullopt : Text(string_text(v));
  };
}
Getter none() {
  return [](const Scene&, std::size_t) -> Text { return std::nullopt; };
}

// Getters of array-of-table entries; kind selects the wall kinds a wall key applies to.
template <class F>
Getter wall(const char* kind, F f) {
  return [kind, f](const Scene& s, std::size_t i) -> Text {
    if (kind != nullptr && std::string_view(enum_name(s.walls[i].kind)) != kind)
      return std::nullopt;
    return f(s.walls[i]);
  };
}
template <class F>
Getter listed(F f) {
  return [f](const Scene& s, std::size_t i) -> Text { return f(s.particles.list[i]); };
}

// gravity.g: the magnitude when it points along -z, else the vector.
Text gravity_text(const Scene& s, std::size_t) {
  const Vec3 g = s.gravity_m_s2;
  if (g.x == 0.0 && g.y == 0.0 && g.z <= 0.0) return toml_float(0.0 - g.z);
  return vec_text(g);
}

Text kind_text(const Scene& s, std::size_t) {
  return string_text(kind_name(s.kind));
}

using K = KeyType;
using U = KindUse;
using R = OnRestart;

std::vector<SectionSpec> make_schema();

}  // namespace

bool kind_uses(KindUse use, SceneKind kind) {
  return use == KindUse::both ||
         (use == KindUse::split_bottom) == (kind == SceneKind::split_bottom);
}

const char* kind_name(SceneKind kind) {
  return kind == SceneKind::split_bottom ? "split_bottom" : "particles";
}

const std::vector<SectionSpec>& scene_schema() {
  static const std::vector<SectionSpec> schema = make_schema();
  return schema;
}

bool section_present(const SectionSpec& sec, const Scene& s) {
  return !sec.present || sec.present(s);
}

std::size_t section_entries(const SectionSpec& sec, const Scene& s) {
  if (!sec.tables) return 1;
  if (sec.name == "walls") return s.walls.size();
  return s.particles.file.empty() ? s.particles.list.size() : 0;  // a file's particles: unlisted
}

const SectionSpec* find_section_spec(std::string_view name) {
  for (const auto& s : scene_schema())
    if (s.name == name) return &s;
  return nullptr;
}

namespace {

SectionSpec scene_section() {
  return {"scene",
          false,
          U::both,
          "What is simulated.",
          {{"kind", K::string, U::both, "",
            "`\"split_bottom\"`: the ring shear cell of [geometry], filled, settled, glued and "
            "sheared (SPEC 3); `\"particles\"`: the particles of particles.list or particles.file "
            "between the [[walls]], one phase.",
            "required", kind_text},
           {"seed", K::integer, U::both, "",
            "Seed of the fill's radii and jitter, hashed with each particle id (every rank count "
            "builds the same packing); 0 to 2^63 - 2.",
            "", integer([](const Scene& s) { return std::optional<std::int64_t>(s.seed); })}}};
}

SectionSpec material_section() {
  return {
      "material",
      false,
      U::both,
      "The contact law (SPEC 2), frictional Hookean spring-dashpot, the same for pairs and "
      "walls.",
      {{"density", K::number, U::both, "kg/m^3", "Particle density (> 0).", "",
        number([](const Scene& s) { return s.material.density_kg_m3; }), R::same_cell},
       {"stiffness", K::number, U::both, "N/m", "Normal spring constant k_n (> 0).", "",
        number([](const Scene& s) { return s.material.stiffness_N_m; })},
       {"restitution", K::number, U::both, "",
        "Normal restitution e of a pair of mean particles, in (0, 1]: eta_n = -2 ln(e) "
        "sqrt(m_r k_n / (pi^2 + ln(e)^2)), m_r = m/2 (at fixed e, eta_n scales with "
        "sqrt(k_n)). Every pair, the smallest included, must stay underdamped.",
        "", number([](const Scene& s) { return s.material.restitution; })},
       {"friction", K::number, U::both, "",
        "Coulomb friction coefficient mu_p (>= 0; 0: no tangential springs).", "",
        number([](const Scene& s) { return s.material.friction; })},
       {"tangential_stiffness_ratio", K::number, U::both, "", "k_t / k_n (> 0 when friction > 0).",
        "2/7", number([](const Scene& s) { return s.material.tangential_stiffness_ratio; })},
       {"tangential_damping_ratio", K::number, U::both, "", "eta_t / eta_n (>= 0).", "",
        number([](const Scene& s) { return s.material.tangential_damping_ratio; })}}};
}

SectionSpec gravity_section() {
  return {"gravity",
          false,
          U::both,
          "Gravity.",
          {{"g", K::number_or_vector3, U::both, "m/s^2",
            "A magnitude (>= 0) along -z, or a 3-vector. At 0 nothing packs a split_bottom fill "
            "(see preparation.settle_ke_fraction).",
            "", gravity_text}}};
}

SectionSpec time_section() {
  return {"time",
          false,
          U::both,
          "Time step and run length.",
          {{"dt_fraction", K::number, U::both, "",
            "dt = t_c / dt_fraction, t_c the contact time of a mean pair; dt must stay below "
            "the stability bound 2 / sqrt(12 k_n / m_min) of the smallest particle.",
            "", number([](const Scene& s) { return s.time.dt_fraction; })},
           {"duration", K::number, U::both, "s",
            "Simulated time of the run (split_bottom: of the shear phase).", "not set",
            optional_number([](const Scene& s) { return s.time.duration_s; }), R::may_change},
           {"rotation_degrees", K::number, U::split_bottom, "degrees",
            "Length of the shear phase as the angle the drive turns (needs geometry.rotation_hz "
            "> 0).",
            "180 (half a revolution) when neither duration nor steps is given",
            optional_number([](const Scene& s) { return s.time.rotation_degrees; }), R::may_change},
           {"spinup_degrees", K::number, U::split_bottom, "degrees",
            "The drive's rate rises linearly from 0 while it turns this angle (0: full rate at "
            "once); at most rotation_degrees.",
            "", number([](const Scene& s) { return s.time.spinup_degrees; })},
           {"steps", K::integer, U::both, "",
            "Run exactly this many steps (split_bottom: shear steps); wins over duration and "
            "rotation_degrees.",
            "not set", integer([](const Scene& s) { return s.time.steps; }), R::may_change},
           {"allow_unstable_dt", K::boolean, U::both, "",
            "Accept dt above the stability bound (the guards stop a run that blows up).", "",
            boolean([](const Scene& s) { return s.time.allow_unstable_dt; }), R::may_change}}};
}

SectionSpec geometry_section() {
  return {"geometry",
          false,
          U::split_bottom,
          "The split-bottom cell (SPEC 3): a periodic wedge of an annulus about the z axis.",
          {{"r_inner", K::number, U::split_bottom, "m", "Radius of the static inner cylinder.", "",
            number([](const Scene& s) { return s.geometry.r_inner_m; }), R::same_cell},
           {"r_split", K::number, U::split_bottom, "m",
            "Where the bottom splits: r < r_split is static, r > r_split turns with the outer "
            "cylinder.",
            "", number([](const Scene& s) { return s.geometry.r_split_m; }), R::same_cell},
           {"r_outer", K::number, U::split_bottom, "m",
            "Radius of the rotating outer cylinder; 0 < r_inner < r_split < r_outer.", "",
            number([](const Scene& s) { return s.geometry.r_outer_m; }), R::same_cell},
           {"sector_degrees", K::number, U::split_bottom, "degrees",
            "Angle of the periodic wedge, in (0, 360] (360: the full ring, no seam). A wedge "
            "must be one interaction range (2 a_max + skin) wide at r_inner + a_min and hold one "
            "fill site (2.1 a_max) on the outer ring.",
            "", number([](const Scene& s) { return s.geometry.sector_degrees; }), R::same_cell},
           {"rotation_hz", K::number, U::split_bottom, "1/s",
            "Omega / 2 pi of the outer cylinder and the outer bottom (>= 0; 0 needs "
            "time.duration or time.steps).",
            "", number([](const Scene& s) { return s.geometry.rotation_hz; })},
           {"fill_height", K::number, U::split_bottom, "m",
            "Height of the bed: with preparation.fill_fraction it sizes the particle count "
            "(unless particles.count).",
            "", number([](const Scene& s) { return s.geometry.fill_height_m; })}}};
}

SectionSpec particles_section() {
  return {"particles",
          false,
          U::both,
          "Sizes of a generated packing (split_bottom) or the explicit particles (particles).",
          {{"radius_mean", K::number, U::both, "m",
            "Mean radius: split_bottom radii are uniform in [a_min, a_max] with this mean; it "
            "sets the mean pair of the contact law and the default bins.",
            "0.0011 (split_bottom); the mean of the listed radii (particles)",
            number([](const Scene& s) { return s.particles.radius_mean_m; }), R::same_cell},
           {"radius_ratio", K::number, U::split_bottom, "", "a_max / a_min (>= 1).", "",
            number([](const Scene& s) { return s.particles.radius_ratio; }), R::same_cell},
           {"count", K::integer, U::split_bottom, "",
            "Number of particles, instead of sizing by geometry.fill_height; the fill lattice "
            "must hold them below 10 fill heights.",
            "not set (from geometry.fill_height)",
            integer([](const Scene& s) { return s.particles.count; })},
           {"list", K::tables, U::particles, "",
            "The explicit particles: [[particles.list]] tables or an array of inline tables "
            "(see particles.list).",
            "none", none()},
           {"file", K::string, U::particles, "",
            "A LAMMPS/LIGGGHTS data file (atom_style sphere: `id type diameter density x y z`, "
            "optional Velocities; plain or gzip) whose atoms are the particles, instead of "
            "list. Its density must be material.density; overlaps between its particles are "
            "accepted (a settled packing), a particle behind a wall is not. Relative paths are "
            "taken from the current directory.",
            "not set", string([](const Scene& s) { return s.particles.file; })}}};
}

SectionSpec particles_list_section() {
  return {
      "particles.list",
      true,
      U::particles,
      "One explicit particle per table; particle ids follow the list order.",
      {{"position", K::vector3, U::particles, "m", "Centre.", "required",
        listed([](const ParticleEntry& p) -> Text { return vec_text(p.position_m); })},
       {"velocity", K::vector3, U::particles, "m/s",
        "Initial velocity; it must not carry the particle a radius in one step.", "[0, 0, 0]",
        listed([](const ParticleEntry& p) -> Text { return vec_text(p.velocity_m_s); })},
       {"angular_velocity", K::vector3, U::particles, "rad/s",
        "Initial angular velocity (below 1 rad per step).", "[0, 0, 0]",
        listed([](const ParticleEntry& p) -> Text { return vec_text(p.angular_velocity_rad_s); })},
       {"radius", K::number, U::particles, "m", "Radius (> 0).", "required",
        listed([](const ParticleEntry& p) -> Text { return toml_float(p.radius_m); })},
       {"fixed", K::boolean, U::particles, "", "Held in place (does not move).", "false",
        listed([](const ParticleEntry& p) -> Text { return bool_text(p.fixed); })}}};
}

SectionSpec walls_section() {
  return {
      "walls",
      true,
      U::particles,
      "Smooth walls of a particles scene ([[walls]] tables); every particle must start on "
      "the particle side of every wall.",
      {{"kind", K::string, U::particles, "", "`\"plane\"`, or `\"cylinder\"` (about the z axis).",
        "\"plane\"",
        wall(nullptr, [](const WallEntry& w) -> Text { return string_text(enum_name(w.kind)); })},
       {"point", K::vector3, U::particles, "m", "Plane: a point of the plane at t = 0.", "required",
        wall("plane", [](const WallEntry& w) -> Text { return vec_text(w.point_m); })},
       {"normal", K::vector3, U::particles, "",
        "Plane: its normal, pointing into the particles' side (normalised when read).", "required",
        wall("plane", [](const WallEntry& w) -> Text { return vec_text(w.normal_given); })},
       {"velocity", K::vector3, U::particles, "m/s",
        "Plane: its prescribed translation velocity. The normal part moves the plane (a "
        "piston: at time t it passes through point + (velocity . n) n t); the tangential "
        "part drags the particles along it (a belt). The wall's velocity enters the "
        "dashpots and friction, its work the energy balance.",
        "[0, 0, 0]",
        wall("plane", [](const WallEntry& w) -> Text { return vec_text(w.velocity_m_s); })},
       {"radius", K::number, U::particles, "m", "Cylinder: its radius about the z axis.",
        "required",
        wall("cylinder", [](const WallEntry& w) -> Text { return toml_float(w.radius_m); })},
       {"side", K::string, U::particles, "",
        "Cylinder: `\"inside\"` (the particles are at r < radius: an outer wall) or "
        "`\"outside\"` (r > radius: an inner wall).",
        "\"inside\"", wall("cylinder", [](const WallEntry& w) -> Text {
          return string_text(enum_name(w.side));
        })}}};
}

SectionSpec preparation_section() {
  return {
      "preparation",
      false,
      U::split_bottom,
      "Before shearing (SPEC 3): fill, settle frictionless under gravity, glue the wall "
      "shells, write prepared.h5.",
      {{"settle_ke_fraction", K::number, U::split_bottom, "",
        "Settled when the mean kinetic energy per particle is below settle_ke_fraction * E, "
        "checked every 200 steps once the top of the fill could have fallen to the bottom; "
        "E = m g d (m, d: mass and diameter of a mean particle, g = |gravity.g|). At g = 0 "
        "nothing packs the fill (it stays the loose lattice) and E = m (d / t_c)^2, a mean "
        "particle moving a diameter per contact time: settling then only waits for the "
        "motion to die out.",
        "", number([](const Scene& s) { return s.preparation.settle_ke_fraction; })},
       {"settle_max", K::number, U::split_bottom, "s",
        "Settling ends after this much simulated time at most. A bed that has not met the "
        "criterion by then ends the run with exit 1 (checkpoint.h5 and a run.json saying "
        "why are kept), unless allow_unsettled.",
        "", number([](const Scene& s) { return s.preparation.settle_max_s; })},
       {"allow_unsettled", K::boolean, U::split_bottom, "",
        "Glue and shear a bed that did not settle within settle_max (run.json then says "
        "so: protocol.settle.settled false, protocol.packing_source \"not settled\"). It "
        "may change on --restart.",
        "", boolean([](const Scene& s) { return s.preparation.allow_unsettled; }), R::may_change},
       {"shell_radii", K::number, U::split_bottom, "",
        "Thickness of the glued wall shells in mean radii (particles whose centre is this "
        "close to a wall; bottom particles near the split stay free).",
        "", number([](const Scene& s) { return s.preparation.shell_radii; })},
       {"fill_fraction", K::number, U::split_bottom, "",
        "Packing fraction assumed when sizing the count by geometry.fill_height, in (0, 1).", "",
        number([](const Scene& s) { return s.preparation.fill_fraction; })},
       {"packing", K::string, U::split_bottom, "",
        "Start from a packing instead of a fill: a prepared.h5 of an earlier run (same cell "
        "and particles; shears at once, or re-settles first when gravity or stiffness "
        "differ), or a LAMMPS/LIGGGHTS data file (atom_style sphere, plain or gzip) of "
        "particles inside this cell, which is then settled, glued and sheared like a fill. "
        "Relative paths are taken from the current directory.",
        "not set (fill the cell)", string([](const Scene& s) { return s.preparation.packing; })}}};
}

SectionSpec neighbors_section() {
  return {"neighbors",
          false,
          U::both,
          "Neighbour lists.",
          {{"skin_fraction", K::number, U::both, "",
            "Verlet skin as a fraction of the mean diameter; lists rebuild when a particle or a "
            "moving plane moved more than half the skin.",
            "", number([](const Scene& s) { return s.neighbors.skin_fraction; })}}};
}

SectionSpec averaging_section() {
  return {"averaging",
          false,
          U::both,
          "Toroidal (r, z) averages into fields.h5 (SPEC 4): on when the section is present, "
          "even empty.",
          {{"dr", K::number, U::both, "m",
            "Radial bin size, rounded to tile the radial extent exactly (check, info and "
            "run.json say the size used). Cannot change on --restart.",
            "4 radius_mean (two mean diameters)",
            number([](const Scene& s) { return s.averaging.dr_m; }), R::grid},
           {"dz", K::number, U::both, "m",
            "Vertical bin size, rounded to tile the bed height at the start of the main phase. "
            "Cannot change on --restart.",
            "4 radius_mean", number([](const Scene& s) { return s.averaging.dz_m; }), R::grid},
           {"start_degrees", K::number, U::both, "degrees",
            "split_bottom: samples start once the drive has turned this far (the steady state). "
            "It must lie before the end of the run (exit 2 for a run measured in rotation, a "
            "warning for one cut by time.steps or time.duration, which a restart may extend). "
            "particles: not used.",
            "", number([](const Scene& s) { return s.averaging.start_degrees; }), R::may_change},
           {"interval", K::number, U::both, "s", "Simulated time between samples (0: every step).",
            "", number([](const Scene& s) { return s.averaging.interval_s; }), R::may_change},
           {"binning", K::string, U::both, "",
            "How particles and contacts are shared among the bins: \"volume\" (each particle, "
            "with its mass, momentum, fabric and stress moment, by the part of its sphere in "
            "each bin), \"branch\" (the same, but each contact's -l F along its branch vector) "
            "or \"centre\" (particles by centre, contacts by contact point). Cannot change on "
            "--restart.",
            "", string([](const Scene& s) { return std::string(enum_name(s.averaging.binning)); }),
            R::grid},
           {"min_bulk_fraction", K::number, U::both, "1",
            "A bin is valid when at least this part of it is bulk material: open to free "
            "particles (beyond the glued shells), below the free surface, and at least "
            "wall_margin from both. In (0, 1].",
            "", number([](const Scene& s) { return s.averaging.min_bulk_fraction; }), R::free},
           {"wall_margin", K::number, U::both, "m",
            "The layered zone next to the glued walls and the free surface that is not bulk "
            "(bulk_fraction in fields.h5). A restart keeps the checkpoint's value.",
            "not set (one mean diameter)",
            optional_number([](const Scene& s) { return s.averaging.wall_margin_m; }), R::free}},
          [](const Scene& s) { return s.averaging.enabled; }};
}

SectionSpec output_section() {
  return {
      "output",
      false,
      U::both,
      "What is written while running.",
      {{"snapshot_interval", K::number, U::both, "s",
        "Simulated time between snapshots in particles.h5 (0: the first and final states "
        "only); 0 or at least dt.",
        "", number([](const Scene& s) { return s.output.snapshot_interval_s; }), R::may_change},
       {"checkpoint_interval", K::number, U::both, "s",
        "Simulated time between checkpoints (0: at the start of every phase and at the "
        "end only); 0 or at least dt.",
        "", number([](const Scene& s) { return s.output.checkpoint_interval_s; }), R::may_change},
       {"wall_limit", K::number, U::both, "s",
        "Stop cleanly (checkpoint, run.json, exit 3: resumable) after this much wall-clock "
        "time (0: no limit).",
        "", number([](const Scene& s) { return s.output.wall_limit_s; }), R::may_change},
       {"author", K::string, U::both, "",
        "Author of the outputs (particles.h5 /h5md/author, run.json).", "$USER",
        string([](const Scene& s) { return s.output.author; }), R::free}}};
}

SectionSpec parallel_section() {
  return {
      "parallel",
      false,
      U::both,
      "Parallel decomposition.",
      {{"decomposition", K::string, U::both, "",
        "How the ranks share the particles: `\"auto\"` (the default: sectors where they fit "
        "the ranks, METIS otherwise; the choice is printed and in run.json), `\"sectors\"` "
        "(azimuthal sectors, each one interaction range wide at the inner radius) or "
        "`\"metis\"` (METIS parts of a cell graph).",
        "", string([](const Scene& s) { return std::string(enum_name(s.parallel.decomposition)); }),
        R::may_change}}};
}

std::vector<SectionSpec> make_schema() {
  return {scene_section(),       material_section(),  gravity_section(),        time_section(),
          geometry_section(),    particles_section(), particles_list_section(), walls_section(),
          preparation_section(), neighbors_section(), averaging_section(),      output_section(),
          parallel_section()};
}

// ---------------------------------------------------------------- the markdown page

const char* type_text(KeyType t) {
  switch (t) {
    case K::boolean:
      return "boolean";
    case K::integer:
      return "integer";
    case K::number:
      return "number";
    case K::string:
      return "string";
    case K::vector3:
      return "3 numbers";
    case K::number_or_vector3:
      return "number or 3 numbers";
    case K::tables:
      return "array of tables";
  }
  return "";
}

const char* kinds_text(KindUse k) {
  return k == U::both ? "both" : (k == U::split_bottom ? "split_bottom" : "particles");
}

// A default Scene of the kind that uses the key (split_bottom for keys of both kinds), with
// one default wall and one default particle entry so entry getters have something to read.
Scene default_scene(KindUse use) {
  Scene s;
  s.kind = use == U::particles ? SceneKind::particles : SceneKind::split_bottom;
  s.walls.resize(1);
  s.walls[0].kind =
      WallEntry::Kind::cylinder;  // the plane keys are required, the cylinder side is not
  s.particles.list.resize(1);
  return s;
}

std::string default_text(const SectionSpec& sec, const KeySpec& k) {
  if (!k.default_note.empty()) return std::string(k.default_note);
  const Scene s = default_scene(sec.kinds == U::both ? k.kinds : sec.kinds);
  const Text v = k.value(s, 0);
  return v ? *v : "not set";
}

std::string cell(std::string_view text) {
  std::string out(text);
  for (char& ch : out)
    if (ch == '|') ch = '/';
  return out;
}

void markdown_section(std::ostringstream& md, const SectionSpec& sec) {
  md << "\n## " << (sec.tables ? "[[" : "[") << sec.name << (sec.tables ? "]]" : "]") << "\n\n"
     << sec.meaning << " Used by: " << kinds_text(sec.kinds) << ".\n\n"
     << "| key | type | kinds | unit | default | meaning |\n"
     << "| --- | --- | --- | --- | --- | --- |\n";
  for (const KeySpec& k : sec.keys)
    md << "| `" << k.name << "` | " << type_text(k.type) << " | " << kinds_text(k.kinds) << " | "
       << k.unit << " | " << cell(default_text(sec, k)) << " | " << cell(k.meaning) << " |\n";
}

}  // namespace

std::string scene_keys_markdown() {
  std::ostringstream md;
  md << "# Scene keys\n\n"
     << "Generated by `sbdem keys` from the schema in `src/scene/schema.cpp` (do not edit "
        "by hand; `tests/scripts/scene_keys.sh` checks that this page is current).\n\n"
     << "A scene file is TOML. Units are SI. A section or key not listed here is an error "
        "(the message suggests the closest name), and so is a key of the other scene kind. "
        "`sbdem run|check|info SCENE --set section.key=value` overrides any key below except "
        "the arrays of tables. `sbdem check SCENE` validates a scene, `sbdem info SCENE` "
        "prints what it derives (time step, time scales, particle count, cost); the scene as "
        "run, every key with its value, is kept in checkpoint.h5 and prepared.h5 "
        "(/run/scene).\n";
  for (const SectionSpec& sec : scene_schema()) markdown_section(md, sec);
  return md.str();
}

// ---------------------------------------------------------------- the scene as run

namespace {

void toml_keys(std::ostringstream& os, const SectionSpec& sec, const Scene& s, std::size_t entry) {
  for (const KeySpec& k : sec.keys) {
    if (k.type == K::tables || !kind_uses(k.kinds, s.kind)) continue;
    const Text v = k.value(s, entry);
    if (v)
      os << k.name << " = " << *v << '\n';
    else if (!sec.tables)
      os << "# " << k.name << ": "
         << (k.default_note.rfind("not set", 0) == 0
                 ? std::string(k.default_note)
                 : "not set" + (k.default_note.empty() ? std::string()
                                                       : " (" + std::string(k.default_note) + ")"))
         << '\n';
  }
}

void toml_section(std::ostringstream& os, const SectionSpec& sec, const Scene& s) {
  if (!section_present(sec, s)) {
    os << "\n# [" << sec.name << "] not given: no fields are averaged\n";
    return;
  }
  if (!sec.tables) {
    os << "\n[" << sec.name << "]\n";
    toml_keys(os, sec, s, 0);
    return;
  }
  for (std::size_t i = 0; i < section_entries(sec, s); ++i) {
    os << "\n[[" << sec.name << "]]\n";
    toml_keys(os, sec, s, i);
  }
}

}  // namespace

std::string scene_as_run_toml(const Scene& s) {
  std::ostringstream os;
  os << "# The scene as run (sbdem " << SBDEM_VERSION << "): every key with its value, "
     << "defaults expanded.\n# Read from " << s.source_path
     << (s.overrides.empty() ? " without overrides" : " with:") << '\n';
  for (std::string o : s.overrides) {
    for (char& ch : o)
      if (ch == '\n') ch = ' ';
    os << "#   --set " << o << '\n';
  }
  for (const SectionSpec& sec : scene_schema())
    if (kind_uses(sec.kinds, s.kind)) toml_section(os, sec, s);
  return os.str();
}

}  // namespace sbdem
