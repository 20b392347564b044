// Scene files: parsing, defaults, strictness, validation messages, overrides and the scene
// as run. Every error test checks that the message starts with the file name and names the
// key and the reason.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/io/scene_file.hpp"
#include "sbdem/model/derived.hpp"
#include "sbdem/particles/sphere.hpp"
#include "sbdem/scene/schema.hpp"

namespace sbdem {
namespace {

const std::string kFile = "scenes/x.toml";

// Two spheres far from each other above a floor.
const std::string kParticles = R"(
[scene]
kind = "particles"
seed = 42

[material]
density = 2500
stiffness = 250.5
restitution = 0.875
friction = 0.5

[gravity]
g = [0, 0.5, -9.81]

[time]
duration = 0.1

[[particles.list]]
position = [0.0, 0.0, 0.002]
velocity = [0.1, 0, 0]
angular_velocity = [0, 0, 3]
radius = 1.1e-3

[[particles.list]]
position = [0.01, 0.0, 0.002]
radius = 0.875e-3
fixed = true

[[walls]]
kind = "plane"
point = [0, 0, 0]
normal = [0, 0, 2]
velocity = [0.25, 0, 0]
)";

const std::string kSplitBottom = "[scene]\nkind = \"split_bottom\"\n";

Scene parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return parse_scene(text, kFile, overrides);
}

// The message of the InputError that parsing throws, or a test failure.
std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    parse(text, overrides);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for:\n" << text;
  return {};
}

// Parsing fails; the message starts with the file name and contains every fragment.
void expect_error(const std::string& text, std::initializer_list<std::string> fragments,
                  const std::vector<std::string>& overrides = {}) {
  const std::string msg = error_of(text, overrides);
  EXPECT_EQ(msg.rfind(kFile + ": ", 0), 0u) << msg;
  for (const auto& f : fragments)
    EXPECT_NE(msg.find(f), std::string::npos) << "'" << f << "' not in: " << msg;
}

// The scene reads, and deriving its parameters fails with a message like expect_error's.
void expect_derive_error(const std::string& text, std::initializer_list<std::string> fragments) {
  std::string msg;
  try {
    (void)derive_parameters(parse(text));
    ADD_FAILURE() << "no InputError from derive_parameters for:\n" << text;
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_EQ(msg.rfind(kFile + ": ", 0), 0u) << msg;
  for (const auto& f : fragments)
    EXPECT_NE(msg.find(f), std::string::npos) << "'" << f << "' not in: " << msg;
}

std::string split_bottom_with(const std::string& extra) {
  return kSplitBottom + extra;
}

// A particles scene of one sphere plus extra text (sections after [scene]).
std::string one_particle_with(const std::string& extra) {
  return "[scene]\nkind = \"particles\"\n" + extra +
         "\n[[particles.list]]\nposition = [0, 0, 0.01]\nradius = 1e-3\n";
}

void expect_vec(Vec3 a, Vec3 b) {
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
}

void expect_same_scene(const Scene& a, const Scene& b) {
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.material.density_kg_m3, b.material.density_kg_m3);
  EXPECT_EQ(a.material.stiffness_N_m, b.material.stiffness_N_m);
  EXPECT_EQ(a.material.restitution, b.material.restitution);
  EXPECT_EQ(a.material.friction, b.material.friction);
  EXPECT_EQ(a.material.tangential_stiffness_ratio, b.material.tangential_stiffness_ratio);
  EXPECT_EQ(a.material.tangential_damping_ratio, b.material.tangential_damping_ratio);
  expect_vec(a.gravity_m_s2, b.gravity_m_s2);
  EXPECT_EQ(a.time.dt_fraction, b.time.dt_fraction);
  EXPECT_EQ(a.time.duration_s, b.time.duration_s);
  EXPECT_EQ(a.time.rotation_degrees, b.time.rotation_degrees);
  EXPECT_EQ(a.time.steps, b.time.steps);
  EXPECT_EQ(a.time.allow_unstable_dt, b.time.allow_unstable_dt);
  EXPECT_EQ(a.geometry.r_inner_m, b.geometry.r_inner_m);
  EXPECT_EQ(a.geometry.r_split_m, b.geometry.r_split_m);
  EXPECT_EQ(a.geometry.r_outer_m, b.geometry.r_outer_m);
  EXPECT_EQ(a.geometry.sector_degrees, b.geometry.sector_degrees);
  EXPECT_EQ(a.geometry.rotation_hz, b.geometry.rotation_hz);
  EXPECT_EQ(a.geometry.fill_height_m, b.geometry.fill_height_m);
  EXPECT_EQ(a.particles.radius_mean_m, b.particles.radius_mean_m);
  EXPECT_EQ(a.particles.radius_ratio, b.particles.radius_ratio);
  EXPECT_EQ(a.particles.count, b.particles.count);
  ASSERT_EQ(a.particles.list.size(), b.particles.list.size());
  for (std::size_t i = 0; i < a.particles.list.size(); ++i) {
    const auto &p = a.particles.list[i], &q = b.particles.list[i];
    expect_vec(p.position_m, q.position_m);
    expect_vec(p.velocity_m_s, q.velocity_m_s);
    expect_vec(p.angular_velocity_rad_s, q.angular_velocity_rad_s);
    EXPECT_EQ(p.radius_m, q.radius_m);
    EXPECT_EQ(p.fixed, q.fixed);
  }
  ASSERT_EQ(a.walls.size(), b.walls.size());
  for (std::size_t i = 0; i < a.walls.size(); ++i) {
    EXPECT_EQ(a.walls[i].kind, b.walls[i].kind);
    expect_vec(a.walls[i].point_m, b.walls[i].point_m);
    expect_vec(a.walls[i].normal, b.walls[i].normal);
    expect_vec(a.walls[i].velocity_m_s, b.walls[i].velocity_m_s);
    expect_vec(a.walls[i].normal_given, b.walls[i].normal_given);
    EXPECT_EQ(a.walls[i].radius_m, b.walls[i].radius_m);
    EXPECT_EQ(a.walls[i].side, b.walls[i].side);
  }
  EXPECT_EQ(a.particles.file, b.particles.file);
  EXPECT_EQ(a.time.spinup_degrees, b.time.spinup_degrees);
  EXPECT_EQ(a.output.wall_limit_s, b.output.wall_limit_s);
  EXPECT_EQ(a.preparation.allow_unsettled, b.preparation.allow_unsettled);
  EXPECT_EQ(a.neighbors.skin_fraction, b.neighbors.skin_fraction);
  EXPECT_EQ(a.averaging.enabled, b.averaging.enabled);
  EXPECT_EQ(a.averaging.dr_m, b.averaging.dr_m);
  EXPECT_EQ(a.averaging.dz_m, b.averaging.dz_m);
  EXPECT_EQ(a.averaging.start_degrees, b.averaging.start_degrees);
  EXPECT_EQ(a.averaging.interval_s, b.averaging.interval_s);
  EXPECT_EQ(a.output.snapshot_interval_s, b.output.snapshot_interval_s);
  EXPECT_EQ(a.output.checkpoint_interval_s, b.output.checkpoint_interval_s);
  EXPECT_EQ(a.parallel.decomposition, b.parallel.decomposition);
  EXPECT_EQ(a.preparation.settle_ke_fraction, b.preparation.settle_ke_fraction);
  EXPECT_EQ(a.preparation.settle_max_s, b.preparation.settle_max_s);
  EXPECT_EQ(a.preparation.shell_radii, b.preparation.shell_radii);
  EXPECT_EQ(a.preparation.fill_fraction, b.preparation.fill_fraction);
  EXPECT_EQ(a.preparation.packing, b.preparation.packing);
}

// A scratch file under the system temporary directory, removed at the end of the test.
class TempFile {
 public:
  explicit TempFile(const std::string& text) {
    path_ =
        std::filesystem::temp_directory_path() / ("sbdem_test_scene_" + std::to_string(::getpid()) +
                                                  "_" + std::to_string(counter_++) + ".toml");
    std::ofstream(path_) << text;
  }
  ~TempFile() { std::filesystem::remove(path_); }
  std::string path() const { return path_.string(); }

 private:
  static inline int counter_ = 0;
  std::filesystem::path path_;
};

std::filesystem::path source_dir() {
  if (const char* dir = std::getenv("SBDEM_SOURCE_DIR")) return dir;
  return std::filesystem::path(__FILE__).parent_path().parent_path();
}

// ---------------------------------------------------------------- good scenes

TEST(SceneParse, ParticlesSceneValuesAndDefaults) {
  const Scene s = parse(kParticles);
  EXPECT_EQ(s.source_path, kFile);
  EXPECT_EQ(s.source_text, kParticles);
  EXPECT_EQ(s.kind, SceneKind::particles);
  EXPECT_EQ(s.seed, 42u);
  EXPECT_EQ(s.material.density_kg_m3, 2500.0);  // integer accepted for a float
  EXPECT_EQ(s.material.stiffness_N_m, 250.5);
  EXPECT_EQ(s.material.restitution, 0.875);
  EXPECT_EQ(s.material.friction, 0.5);
  EXPECT_EQ(s.material.tangential_stiffness_ratio, 2.0 / 7.0);
  EXPECT_EQ(s.material.tangential_damping_ratio, 0.25);
  expect_vec(s.gravity_m_s2, {0.0, 0.5, -9.81});
  EXPECT_EQ(s.time.dt_fraction, 50.0);
  EXPECT_EQ(s.time.duration_s, 0.1);
  EXPECT_FALSE(s.time.rotation_degrees.has_value());
  EXPECT_FALSE(s.time.steps.has_value());
  EXPECT_FALSE(s.time.allow_unstable_dt);
  ASSERT_EQ(s.particles.list.size(), 2u);
  const auto& p0 = s.particles.list[0];
  expect_vec(p0.position_m, {0.0, 0.0, 0.002});
  expect_vec(p0.velocity_m_s, {0.1, 0.0, 0.0});
  expect_vec(p0.angular_velocity_rad_s, {0.0, 0.0, 3.0});
  EXPECT_EQ(p0.radius_m, 1.1e-3);
  EXPECT_FALSE(p0.fixed);
  const auto& p1 = s.particles.list[1];
  expect_vec(p1.velocity_m_s, {0.0, 0.0, 0.0});
  EXPECT_EQ(p1.radius_m, 0.875e-3);
  EXPECT_TRUE(p1.fixed);
  EXPECT_EQ(s.particles.radius_mean_m, (1.1e-3 + 0.875e-3) / 2.0);  // mean of the list
  ASSERT_EQ(s.walls.size(), 1u);
  EXPECT_EQ(s.walls[0].kind, WallEntry::Kind::plane);
  expect_vec(s.walls[0].normal, {0.0, 0.0, 1.0});  // normalised
  expect_vec(s.walls[0].velocity_m_s, {0.25, 0.0, 0.0});
  EXPECT_EQ(s.neighbors.skin_fraction, 0.2);
  EXPECT_FALSE(s.averaging.enabled);
  EXPECT_EQ(s.output.snapshot_interval_s, 0.0);
  EXPECT_EQ(s.parallel.decomposition, ParallelSpec::Decomposition::automatic);
  EXPECT_TRUE(s.warnings.empty());
}

TEST(SceneParse, SplitBottomGetsReferenceDefaults) {
  const Scene s = parse(kSplitBottom);
  EXPECT_EQ(s.kind, SceneKind::split_bottom);
  EXPECT_EQ(s.seed, 1u);
  EXPECT_EQ(s.material.density_kg_m3, 2000.0);
  EXPECT_EQ(s.material.stiffness_N_m, 100.0);
  EXPECT_EQ(s.material.restitution, 0.875);
  EXPECT_EQ(s.material.friction, 0.01);
  expect_vec(s.gravity_m_s2, {0.0, 0.0, -9.81});
  EXPECT_EQ(s.geometry.r_inner_m, 0.01467);
  EXPECT_EQ(s.geometry.r_split_m, 0.085);
  EXPECT_EQ(s.geometry.r_outer_m, 0.110);
  EXPECT_EQ(s.geometry.sector_degrees, 90.0);
  EXPECT_EQ(s.geometry.rotation_hz, 0.01);
  EXPECT_EQ(s.geometry.fill_height_m, 0.040);
  EXPECT_EQ(s.particles.radius_mean_m, 1.1e-3);
  EXPECT_EQ(s.particles.radius_ratio, 2.0);
  EXPECT_FALSE(s.particles.count.has_value());
  EXPECT_TRUE(s.particles.list.empty());
  EXPECT_TRUE(s.walls.empty());
  EXPECT_EQ(s.time.dt_fraction, 50.0);
  EXPECT_FALSE(s.time.duration_s.has_value());
  EXPECT_FALSE(s.averaging.enabled);
  EXPECT_EQ(s.parallel.decomposition, ParallelSpec::Decomposition::automatic);
  EXPECT_EQ(s.preparation.settle_ke_fraction, 1e-4);
  EXPECT_EQ(s.preparation.settle_max_s, 5.0);
  EXPECT_EQ(s.preparation.shell_radii, 2.0);
  EXPECT_EQ(s.preparation.fill_fraction, 0.6);
  EXPECT_EQ(s.preparation.packing, "");
  EXPECT_TRUE(s.warnings.empty());  // 40 / 85 < 0.5
}

TEST(SceneParse, SplitBottomAllKeys) {
  const Scene s = parse(split_bottom_with(R"(
seed = 7
[material]
tangential_stiffness_ratio = 0.5
tangential_damping_ratio = 0
[gravity]
g = 5
[time]
dt_fraction = 80
rotation_degrees = 180
steps = 1000
allow_unstable_dt = true
[geometry]
r_inner = 0.01
r_split = 0.05
r_outer = 0.07
sector_degrees = 360
rotation_hz = 0
fill_height = 0.02
[particles]
radius_mean = 1.5e-3
radius_ratio = 1
count = 5000
[neighbors]
skin_fraction = 0.3
[averaging]
dr = 0.004
dz = 0.005
start_degrees = 0
interval = 0.5
[output]
snapshot_interval = 1
checkpoint_interval = 10.5
[parallel]
decomposition = "metis"
[preparation]
settle_ke_fraction = 1e-5
settle_max = 2
shell_radii = 3
fill_fraction = 0.58
packing = "prepared.h5"
)"));
  EXPECT_EQ(s.seed, 7u);
  EXPECT_EQ(s.material.tangential_stiffness_ratio, 0.5);
  EXPECT_EQ(s.material.tangential_damping_ratio, 0.0);
  expect_vec(s.gravity_m_s2, {0.0, 0.0, -5.0});
  EXPECT_EQ(s.time.dt_fraction, 80.0);
  EXPECT_EQ(s.time.rotation_degrees, 180.0);
  EXPECT_EQ(s.time.steps, 1000);
  EXPECT_TRUE(s.time.allow_unstable_dt);
  EXPECT_EQ(s.geometry.r_inner_m, 0.01);
  EXPECT_EQ(s.geometry.r_split_m, 0.05);
  EXPECT_EQ(s.geometry.r_outer_m, 0.07);
  EXPECT_EQ(s.geometry.sector_degrees, 360.0);
  EXPECT_EQ(s.geometry.rotation_hz, 0.0);
  EXPECT_EQ(s.geometry.fill_height_m, 0.02);
  EXPECT_EQ(s.particles.radius_mean_m, 1.5e-3);
  EXPECT_EQ(s.particles.radius_ratio, 1.0);
  EXPECT_EQ(s.particles.count, 5000);
  EXPECT_EQ(s.neighbors.skin_fraction, 0.3);
  EXPECT_TRUE(s.averaging.enabled);
  EXPECT_EQ(s.averaging.dr_m, 0.004);
  EXPECT_EQ(s.averaging.dz_m, 0.005);
  EXPECT_EQ(s.averaging.start_degrees, 0.0);
  EXPECT_EQ(s.averaging.interval_s, 0.5);
  EXPECT_EQ(s.output.snapshot_interval_s, 1.0);
  EXPECT_EQ(s.output.checkpoint_interval_s, 10.5);
  EXPECT_EQ(s.parallel.decomposition, ParallelSpec::Decomposition::metis);
  EXPECT_EQ(s.preparation.settle_ke_fraction, 1e-5);
  EXPECT_EQ(s.preparation.settle_max_s, 2.0);
  EXPECT_EQ(s.preparation.shell_radii, 3.0);
  EXPECT_EQ(s.preparation.fill_fraction, 0.58);
  EXPECT_EQ(s.preparation.packing, "prepared.h5");
}

TEST(SceneParse, EmptyAveragingSectionEnablesItWithBinsOfTwoDiameters) {
  const Scene s = parse(split_bottom_with("[averaging]\n"));
  EXPECT_TRUE(s.averaging.enabled);
  EXPECT_EQ(s.averaging.dr_m, 4.0 * 1.1e-3);
  EXPECT_EQ(s.averaging.dz_m, 4.0 * 1.1e-3);
  EXPECT_EQ(s.averaging.start_degrees, 30.0);
}

TEST(SceneParse, NumbersAreExact) {
  const Scene s = parse(split_bottom_with(
      "[material]\nrestitution = 0.875\nfriction = 0.1\n[gravity]\ng = 9.80665\n"));
  EXPECT_EQ(s.material.restitution, 0.875);
  EXPECT_EQ(s.material.friction, 0.1);
  EXPECT_EQ(s.gravity_m_s2.z, -9.80665);
}

TEST(SceneParse, ZeroGravityAndRestitutionOne) {
  const Scene s = parse(one_particle_with("[gravity]\ng = 0\n[material]\nrestitution = 1\n"));
  EXPECT_EQ(s.gravity_m_s2.z, 0.0);
  EXPECT_FALSE(std::signbit(s.gravity_m_s2.z));
  EXPECT_EQ(s.material.restitution, 1.0);
}

TEST(SceneParse, FrictionlessAllowsZeroTangentialStiffness) {
  const Scene s =
      parse(one_particle_with("[material]\nfriction = 0\ntangential_stiffness_ratio = 0\n"));
  EXPECT_EQ(s.material.tangential_stiffness_ratio, 0.0);
}

TEST(SceneParse, ExplicitRadiusMeanWinsOverTheListMean) {
  const Scene s = parse(one_particle_with("[particles]\nradius_mean = 2e-3\n"));
  EXPECT_EQ(s.particles.radius_mean_m, 2e-3);
}

TEST(SceneParse, ParticleListAsInlineTables) {
  const Scene s = parse(
      "[scene]\nkind = \"particles\"\n[particles]\nlist = [\n  {position = [0, 0, 0], radius = "
      "1e-3},\n"
      "  {position = [0.002, 0, 0], radius = 1e-3},\n]\n");
  ASSERT_EQ(s.particles.list.size(), 2u);
  EXPECT_EQ(s.particles.list[1].position_m.x, 0.002);  // touching exactly is not overlapping
}

// ---------------------------------------------------------------- strictness

TEST(SceneStrict, ErrorFormat) {
  EXPECT_EQ(error_of(split_bottom_with("[material]\nstiffness = -3\n")),
            "scenes/x.toml: material.stiffness: must be positive (got -3)");
}

TEST(SceneStrict, MissingKind) {
  expect_error("[material]\ndensity = 2000\n", {"scene.kind", "missing"});
  expect_error("[scene]\nseed = 3\n", {"scene.kind", "missing"});
  expect_error("", {"scene.kind", "missing"});
}

TEST(SceneStrict, BadKind) {
  expect_error("[scene]\nkind = \"ring\"\n",
               {"scene.kind", "\"split_bottom\" or \"particles\"", "ring"});
}

TEST(SceneStrict, UnknownKeySuggestsTheClosest) {
  expect_error(split_bottom_with("[material]\nstifness = 5\n"),
               {"material.stifness", "unknown key", "did you mean material.stiffness?"});
  expect_error(split_bottom_with("[material]\ncolour = 5\n"), {"material.colour", "unknown key"});
}

TEST(SceneStrict, KeyInTheWrongSectionSuggestsItsSection) {
  expect_error(split_bottom_with("[material]\ng = 5\n"),
               {"material.g", "unknown key", "did you mean gravity.g?"});
}

TEST(SceneStrict, UnknownSection) {
  expect_error(split_bottom_with("[materials]\ndensity = 5\n"),
               {"materials", "unknown section", "did you mean material?"});
  expect_error(split_bottom_with("[solver]\nx = 1\n"), {"solver", "unknown section"});
}

TEST(SceneStrict, UnknownTopLevelKey) {
  expect_error("kind = \"particles\"\n", {"kind", "unknown top-level key", "scene.kind"});
}

TEST(SceneStrict, UnknownKeyInListEntryAndWall) {
  expect_error(one_particle_with("") + "radiuss = 1\n",
               {"particles.list[0].radiuss", "unknown key", "particles.list[0].radius"});
  expect_error(one_particle_with("[[walls]]\npoint = [0,0,0]\nnormal = [0,0,1]\nnormall = 1\n"),
               {"walls[0].normall", "unknown key", "walls[0].normal"});
}

TEST(SceneStrict, WrongTypes) {
  expect_error(split_bottom_with("[material]\ndensity = \"heavy\"\n"),
               {"material.density", "expected a number", "found string \"heavy\""});
  expect_error(split_bottom_with("[material]\nfriction = true\n"),
               {"material.friction", "expected a number", "found boolean true"});
  expect_error(split_bottom_with("seed = 1.5\n"),
               {"scene.seed", "expected an integer", "found float 1.5"});
  expect_error(split_bottom_with("[particles]\ncount = 1e4\n"),
               {"particles.count", "expected an integer", "found float 10000"});
  expect_error("[scene]\nkind = 3\n", {"scene.kind", "expected a string", "found integer 3"});
  expect_error(split_bottom_with("[time]\nallow_unstable_dt = 1\n"),
               {"time.allow_unstable_dt", "expected a boolean", "found integer 1"});
  expect_error(split_bottom_with("[parallel]\ndecomposition = [1]\n"),
               {"parallel.decomposition", "expected a string", "found array of 1 elements"});
  expect_error(split_bottom_with("[gravity]\ng = \"down\"\n"),
               {"gravity.g", "expected a number", "or an array of 3 numbers", "found string"});
}

TEST(SceneStrict, SectionOfWrongType) {
  expect_error(split_bottom_with("material = 5\n[time]\n"), {"scene.material", "unknown key"});
  expect_error("material = 5\n" + kSplitBottom,
               {"material", "expected a table", "found integer 5"});
  expect_error(one_particle_with("[walls]\nkind = \"plane\"\n"),
               {"walls", "expected an array of tables", "found table"});
  expect_error("[scene]\nkind = \"particles\"\n[particles]\nlist = 3\n",
               {"particles.list", "expected an array of tables", "found integer 3"});
}

TEST(SceneStrict, VectorsHaveExactlyThreeNumbers) {
  expect_error(split_bottom_with("[gravity]\ng = [0, -9.81]\n"),
               {"gravity.g", "expected an array of 3 numbers", "found array of 2 elements"});
  expect_error(split_bottom_with("[gravity]\ng = [0, 0, 0, -9.81]\n"),
               {"gravity.g", "expected an array of 3 numbers", "found array of 4 elements"});
  expect_error(split_bottom_with("[gravity]\ng = [0, \"a\", -9.81]\n"),
               {"gravity.g", "expected an array of 3 numbers", "element 1 is string \"a\""});
  expect_error("[scene]\nkind = \"particles\"\n[[particles.list]]\nposition = 1\nradius = 1e-3\n",
               {"particles.list[0].position", "expected an array of 3 numbers", "found integer 1"});
}

TEST(SceneStrict, NonFiniteNumbers) {
  expect_error(split_bottom_with("[material]\ndensity = inf\n"),
               {"material.density", "must be finite", "inf"});
  expect_error(split_bottom_with("[gravity]\ng = [0, 0, nan]\n"), {"gravity.g", "must be finite"});
}

// ---------------------------------------------------------------- validation

TEST(SceneValidate, PositiveMaterialAndTime) {
  expect_error(split_bottom_with("[material]\ndensity = 0\n"),
               {"material.density", "must be positive (got 0)"});
  expect_error(split_bottom_with("[material]\nstiffness = -3\n"),
               {"material.stiffness", "must be positive (got -3)"});
  expect_error(split_bottom_with("[time]\ndt_fraction = -50\n"),
               {"time.dt_fraction", "must be positive (got -50)"});
  expect_error(split_bottom_with("[time]\nduration = 0\n"),
               {"time.duration", "must be positive (got 0)"});
  expect_error(split_bottom_with("[time]\nrotation_degrees = -1\n"),
               {"time.rotation_degrees", "must be positive (got -1)"});
  expect_error(split_bottom_with("[time]\nsteps = 0\n"),
               {"time.steps", "must be positive (got 0)"});
}

TEST(SceneValidate, RadiusValues) {
  expect_error(split_bottom_with("[particles]\nradius_mean = 0\n"),
               {"particles.radius_mean", "must be positive (got 0)"});
  expect_error(
      "[scene]\nkind = \"particles\"\n[[particles.list]]\nposition = [0,0,0]\nradius = -1e-3\n",
      {"particles.list[0].radius", "must be positive (got -0.001)"});
  expect_error("[scene]\nkind = \"particles\"\n[[particles.list]]\nposition = [0,0,0]\n",
               {"particles.list[0].radius", "missing"});
  expect_error("[scene]\nkind = \"particles\"\n[[particles.list]]\nradius = 1\n",
               {"particles.list[0].position", "missing"});
}

TEST(SceneValidate, Restitution) {
  expect_error(split_bottom_with("[material]\nrestitution = 0\n"),
               {"material.restitution", "must be in (0, 1] (got 0)"});
  expect_error(split_bottom_with("[material]\nrestitution = -0.5\n"),
               {"material.restitution", "must be in (0, 1] (got -0.5)"});
  expect_error(split_bottom_with("[material]\nrestitution = 1.01\n"),
               {"material.restitution", "must be in (0, 1] (got 1.01)"});
}

TEST(SceneValidate, FrictionAndRatios) {
  expect_error(split_bottom_with("[material]\nfriction = -0.1\n"),
               {"material.friction", "must be >= 0 (got -0.1)"});
  expect_error(split_bottom_with("[material]\ntangential_stiffness_ratio = -1\n"),
               {"material.tangential_stiffness_ratio", "must be >= 0 (got -1)"});
  expect_error(split_bottom_with("[material]\ntangential_damping_ratio = -0.25\n"),
               {"material.tangential_damping_ratio", "must be >= 0 (got -0.25)"});
  expect_error(
      split_bottom_with("[material]\ntangential_stiffness_ratio = 0\n"),
      {"material.tangential_stiffness_ratio", "must be positive when material.friction > 0"});
}

TEST(SceneValidate, OtherRanges) {
  expect_error(split_bottom_with("seed = -1\n"), {"scene.seed", "must be >= 0 (got -1)"});
  expect_error(split_bottom_with("[gravity]\ng = -9.81\n"),
               {"gravity.g", "must be >= 0 (got -9.81)"});
  expect_error(split_bottom_with("[neighbors]\nskin_fraction = 0\n"),
               {"neighbors.skin_fraction", "must be positive"});
  expect_error(split_bottom_with("[averaging]\ndr = -1\n"), {"averaging.dr", "must be positive"});
  expect_error(split_bottom_with("[averaging]\ninterval = -1\n"),
               {"averaging.interval", "must be >= 0"});
  expect_error(split_bottom_with("[output]\nsnapshot_interval = -1\n"),
               {"output.snapshot_interval", "must be >= 0"});
  expect_error(split_bottom_with("[parallel]\ndecomposition = \"slabs\"\n"),
               {"parallel.decomposition", "\"sectors\" or \"metis\"", "slabs"});
}

TEST(SceneValidate, Preparation) {
  expect_error(split_bottom_with("[preparation]\nsettle_ke_fraction = 0\n"),
               {"preparation.settle_ke_fraction", "must be positive (got 0)"});
  expect_error(split_bottom_with("[preparation]\nsettle_max = -1\n"),
               {"preparation.settle_max", "must be positive (got -1)"});
  expect_error(split_bottom_with("[preparation]\nshell_radii = -2\n"),
               {"preparation.shell_radii", "must be >= 0 (got -2)"});
  expect_error(split_bottom_with("[preparation]\nfill_fraction = 1\n"),
               {"preparation.fill_fraction", "must be in (0, 1) (got 1)"});
  expect_error(split_bottom_with("[preparation]\npacking = 1\n"),
               {"preparation.packing", "expected a string", "found integer 1"});
  expect_error(one_particle_with("[preparation]\nshell_radii = 2\n"),
               {"preparation", "only used by kind \"split_bottom\""});
}

TEST(SceneValidate, ParticlesNeedAtLeastOneParticle) {
  expect_error("[scene]\nkind = \"particles\"\n", {"particles.list", "at least one particle"});
  expect_error("[scene]\nkind = \"particles\"\n[particles]\nlist = []\n",
               {"particles.list", "at least one particle"});
}

TEST(SceneValidate, OverlappingParticlesNameBothIndicesAndTheOverlap) {
  std::string text = "[scene]\nkind = \"particles\"\n";
  for (int i = 0; i < 5; ++i)
    text +=
        "[[particles.list]]\nposition = [" + std::to_string(0.01 * i) + ", 0, 0]\nradius = 1e-3\n";
  text += "[[particles.list]]\nposition = [0.0215, 0, 0]\nradius = 1e-3\n";  // hits entry 2
  expect_error(text, {"particles.list[5]", "overlaps particles.list[2] by 0.0005", "m"});
}

TEST(SceneValidate, ManyParticlesOnALatticeAreAccepted) {
  std::string text = "[scene]\nkind = \"particles\"\n[particles]\nlist = [\n";
  const int n = 20;  // 8,000 spheres on a grid of cells, not 32 million pairs
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        text += "{position = [" + std::to_string(0.002 * i) + ", " + std::to_string(0.002 * j) +
                ", " + std::to_string(0.002 * k) + "], radius = 0.999e-3},\n";
  text += "]\n";
  EXPECT_EQ(parse(text).particles.list.size(), std::size_t(n * n * n));
  const std::string last = "{position = [0.038, 0.038, 0.0385], radius = 0.999e-3},\n]\n";
  text.replace(text.size() - 2, 2, last);
  expect_error(text, {"particles.list[8000]", "overlaps particles.list[7999] by 0.0014"});
}

TEST(SceneValidate, MixedRadiiOverlapAcrossCells) {
  expect_error(
      "[scene]\nkind = \"particles\"\n[particles]\nlist = [\n"
      "{position = [0.0099, 0.0099, 0.0099], radius = 0.1e-3},\n"
      "{position = [0, 0, 0], radius = 5e-3},\n"  // cells of 10 mm from the origin
      "{position = [0.0101, 0.0101, 0.0101], radius = 3e-3},\n]\n",  // diagonal neighbour cell
      {"particles.list[2]", "overlaps particles.list[0]"});
}

TEST(SceneValidate, ParticleAgainstWalls) {
  const std::string wall =
      "[[walls]]\nkind = \"plane\"\npoint = [0, 0, 0.0095]\nnormal = [0, 0, 1]\n";
  expect_error(one_particle_with(wall),
               {"particles.list[0]", "overlaps walls[0] by", "distance 0.0005"});
  const std::string behind =
      "[[walls]]\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\n"
      "[[walls]]\npoint = [0, 0, 0.02]\nnormal = [0, 0, 1]\n";
  expect_error(one_particle_with(behind), {"particles.list[0]", "lies behind walls[1]"});
  EXPECT_NO_THROW(
      parse(one_particle_with("[[walls]]\npoint = [0, 0, 0.009]\nnormal = [0, 0, 1]\n")));
}

TEST(SceneValidate, WallNormalAndKind) {
  expect_error(one_particle_with("[[walls]]\npoint = [0, 0, 0]\nnormal = [0, 0, 0]\n"),
               {"walls[0].normal", "must be non-zero"});
  expect_error(
      one_particle_with("[[walls]]\nkind = \"sphere\"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\n"),
      {"walls[0].kind", "unknown wall kind", "sphere", "\"cylinder\""});
  // A cylinder wall takes radius and side; the plane's keys are refused on it.
  expect_error(
      one_particle_with("[[walls]]\nkind = \"cylinder\"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\n"),
      {"walls[0].point", "not a key of a cylinder wall"});
  expect_error(one_particle_with("[[walls]]\nkind = \"cylinder\"\n"),
               {"walls[0].radius", "missing"});
  expect_error(one_particle_with("[[walls]]\nkind = \"cylinder\"\nradius = 0.1\nside = \"up\"\n"),
               {"walls[0].side", "\"inside\"", "up"});
  // The sphere sits on the axis: inside a cylinder of radius 5 mm, behind one it must be outside
  // of.
  expect_error(
      one_particle_with("[[walls]]\nkind = \"cylinder\"\nradius = 0.005\nside = \"outside\"\n"),
      {"particles.list[0]", "lies behind walls[0]"});
  const Scene c = parse(one_particle_with("[[walls]]\nkind = \"cylinder\"\nradius = 0.005\n"));
  EXPECT_EQ(c.walls[0].radius_m, 0.005);
  EXPECT_EQ(c.walls[0].side, WallEntry::Side::inside);
  expect_error(one_particle_with("[[walls]]\npoint = [0, 0, 0]\n"), {"walls[0].normal", "missing"});
  const Scene s = parse(one_particle_with("[[walls]]\npoint = [0, 0, 0]\nnormal = [3, 0, 4]\n"));
  EXPECT_NEAR(s.walls[0].normal.x, 0.6, 1e-15);
  EXPECT_NEAR(s.walls[0].normal.z, 0.8, 1e-15);
  EXPECT_NEAR(norm(s.walls[0].normal), 1.0, 1e-15);
}

TEST(SceneValidate, SplitBottomGeometry) {
  expect_error(split_bottom_with("[geometry]\nr_inner = 0\n"),
               {"geometry.r_inner", "must be positive (got 0)"});
  expect_error(
      split_bottom_with("[geometry]\nr_inner = 0.09\n"),
      {"geometry.r_inner, geometry.r_split", "r_inner < r_split < r_outer", "r_inner = 0.09"});
  expect_error(split_bottom_with("[geometry]\nr_split = 0.11\n"),
               {"geometry.r_split, geometry.r_outer", "r_split = 0.11", "r_outer = 0.11"});
  expect_error(split_bottom_with("[geometry]\nsector_degrees = 0\n"),
               {"geometry.sector_degrees", "must be positive (got 0)"});
  expect_error(split_bottom_with("[geometry]\nsector_degrees = 400\n"),
               {"geometry.sector_degrees", "must be in (0, 360] (got 400)"});
  expect_error(split_bottom_with("[geometry]\nrotation_hz = -0.01\n"),
               {"geometry.rotation_hz", "must be >= 0 (got -0.01)"});
  expect_error(split_bottom_with("[geometry]\nfill_height = 0\n"),
               {"geometry.fill_height", "must be positive (got 0)"});
  expect_error(split_bottom_with("[particles]\nradius_ratio = 0.5\n"),
               {"particles.radius_ratio", "must be >= 1", "0.5"});
  expect_error(split_bottom_with("[particles]\ncount = 0\n"),
               {"particles.count", "must be positive (got 0)"});
}

TEST(SceneValidate, DeepFillIsAWarningNotAnError) {
  const Scene s = parse(split_bottom_with("[geometry]\nfill_height = 0.0425\n"));
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_EQ(s.warnings[0].rfind(kFile + ": geometry.fill_height: ", 0), 0u) << s.warnings[0];
  EXPECT_NE(s.warnings[0].find("0.5"), std::string::npos);
}

TEST(SceneValidate, KindSpecificSectionsAreRejectedInTheOtherKind) {
  expect_error(one_particle_with("[geometry]\nr_inner = -1\n"),  // not "must be positive"
               {"geometry", "only used by kind \"split_bottom\""});
  expect_error(one_particle_with("[time]\nrotation_degrees = 30\n"),
               {"time.rotation_degrees", "only used by kind \"split_bottom\""});
  expect_error(one_particle_with("[particles]\ncount = 10\n"),
               {"particles.count", "only used by kind \"split_bottom\""});
  expect_error(split_bottom_with("[[walls]]\npoint = [0,0,0]\nnormal = [0,0,1]\n"),
               {"walls", "only used by kind \"particles\""});
  expect_error(split_bottom_with("[[particles.list]]\nposition = [0,0,0]\nradius = 1e-3\n"),
               {"particles.list", "only used by kind \"particles\""});
}

TEST(SceneValidate, DegenerateMeanPairHasNoContactTime) {
  // So small a sphere that its mass underflows: no real contact time for the mean pair. The
  // scene reads; its derived parameters refuse it (model/derived.cpp, before any run).
  expect_derive_error(split_bottom_with("[particles]\nradius_mean = 1e-120\n"),
                      {"material.restitution", "material.stiffness", "no real contact time"});
  expect_derive_error(
      "[scene]\nkind = \"particles\"\n[[particles.list]]\nposition = [0,0,0]\nradius = 1e-120\n",
      {"material.restitution", "material.stiffness", "no real contact time"});
}

TEST(SceneValidate, ReferenceMeanPairMatchesSpec) {
  // SPEC 2: e = 0.875 at k_n = 100, a = 1.1 mm, rho = 2000 gives eta_n = 2e-3 kg/s.
  const Scene s = parse(kSplitBottom);
  const double m_r = 0.5 * sphere_mass(s.particles.radius_mean_m, s.material.density_kg_m3);
  EXPECT_NEAR(damping_from_restitution(s.material.stiffness_N_m, s.material.restitution, m_r), 2e-3,
              1e-5);
}

// ---------------------------------------------------------------- overrides

TEST(SceneOverride, ReplaceAndAdd) {
  const Scene s = parse(
      kParticles, {"material.stiffness=500", "time.steps = 12", "neighbors.skin_fraction=0.25"});
  EXPECT_EQ(s.material.stiffness_N_m, 500.0);
  EXPECT_EQ(s.time.steps, 12);
  EXPECT_EQ(s.neighbors.skin_fraction, 0.25);
  EXPECT_EQ(s.material.density_kg_m3, 2500.0);  // untouched
  const Scene g = parse(kSplitBottom, {"gravity.g=5"});
  expect_vec(g.gravity_m_s2, {0.0, 0.0, -5.0});
}

TEST(SceneOverride, VectorAndStrings) {
  const Scene v = parse(kSplitBottom, {"gravity.g=[0,0,-1]"});
  expect_vec(v.gravity_m_s2, {0.0, 0.0, -1.0});
  const auto metis = ParallelSpec::Decomposition::metis;
  EXPECT_EQ(parse(kSplitBottom, {"parallel.decomposition=\"metis\""}).parallel.decomposition,
            metis);
  EXPECT_EQ(parse(kSplitBottom, {"parallel.decomposition=metis"}).parallel.decomposition, metis);
  EXPECT_TRUE(parse(kSplitBottom, {"time.allow_unstable_dt=true"}).time.allow_unstable_dt);
}

TEST(SceneOverride, SetsTheKindOfAFileWithoutOne) {
  const Scene s = parse("[material]\nstiffness = 1000\n", {"scene.kind=\"split_bottom\""});
  EXPECT_EQ(s.kind, SceneKind::split_bottom);
  EXPECT_EQ(s.material.stiffness_N_m, 1000.0);
}

TEST(SceneOverride, AddingAveragingEnablesIt) {
  const Scene s = parse(kSplitBottom, {"averaging.interval=0.5"});
  EXPECT_TRUE(s.averaging.enabled);
  EXPECT_EQ(s.averaging.interval_s, 0.5);
}

TEST(SceneOverride, UnknownKeyIsRejectedNamingTheOverride) {
  expect_error(kSplitBottom,
               {"--set material.stifness=5", "unknown key material.stifness",
                "did you mean material.stiffness?"},
               {"material.stifness=5"});
  expect_error(kSplitBottom, {"--set colour.red=1", "unknown key colour.red"}, {"colour.red=1"});
  expect_error(kParticles, {"--set particles.list=[]", "unknown key"}, {"particles.list=[]"});
  expect_error(kParticles, {"--set walls.normal=[0,0,1]", "unknown key"}, {"walls.normal=[0,0,1]"});
  expect_error(kSplitBottom, {"--set gravity=5", "expected section.key=value"}, {"gravity=5"});
  expect_error(kSplitBottom, {"--set gravity.g", "expected section.key=value"}, {"gravity.g"});
}

TEST(SceneOverride, ValuesAreValidatedLikeTheFile) {
  expect_error(kSplitBottom, {"material.stiffness", "must be positive (got -3)"},
               {"material.stiffness=-3"});
  expect_error(kSplitBottom, {"material.density", "expected a number", "found string \"heavy\""},
               {"material.density=heavy"});
  expect_error(kSplitBottom, {"gravity.g", "found array of 2 elements"}, {"gravity.g=[0,1]"});
}

TEST(SceneOverride, LaterOverridesWin) {
  EXPECT_EQ(parse(kSplitBottom, {"gravity.g=5", "gravity.g=7"}).gravity_m_s2.z, -7.0);
}

// ---------------------------------------------------------------- the scene as run

TEST(SceneSource, WithoutOverridesItIsTheFileText) {
  EXPECT_EQ(parse(kSplitBottom).source_text, kSplitBottom);
}

TEST(SceneSource, WithOverridesItReparsesToTheSameScene) {
  const std::vector<std::string> overrides = {"material.stiffness=500", "gravity.g=[0,0.1,-1]",
                                              "time.duration=0.3", "output.snapshot_interval=1e-5"};
  const Scene s = parse(kParticles, overrides);
  EXPECT_NE(s.source_text.find("--set material.stiffness=500"), std::string::npos) << s.source_text;
  const Scene again = parse(s.source_text);
  expect_same_scene(s, again);
  EXPECT_EQ(again.material.stiffness_N_m, 500.0);
  EXPECT_EQ(again.gravity_m_s2.y, 0.1);
  EXPECT_EQ(again.output.snapshot_interval_s, 1e-5);
}

TEST(SceneSource, SplitBottomWithAllSectionsReparses) {
  const std::string text = split_bottom_with(
      "[time]\nrotation_degrees = 180\nallow_unstable_dt = true\n[geometry]\nr_inner = "
      "0.0123456789\n"
      "[particles]\ncount = 100\n[averaging]\n[parallel]\ndecomposition = \"metis\"\n"
      "[preparation]\npacking = \"out/prepared.h5\"\nsettle_max = 2.5\n");
  const Scene s = parse(text, {"geometry.rotation_hz=0.1", "material.friction=0"});
  expect_same_scene(s, parse(s.source_text));
  EXPECT_TRUE(parse(s.source_text).averaging.enabled);
}

TEST(SceneSource, ExampleScenesReparseWithOverrides) {
  for (const char* name : {"verify_collision.toml", "verify_bed.toml"}) {
    const std::string path = (source_dir() / "inputs" / name).string();
    const Scene s = read_scene_file(path, {"material.stiffness=200"});
    expect_same_scene(s, parse_scene(s.source_text, path));
  }
}

// The fully resolved scene as run (scene_as_run_toml): every key of the kind with its value,
// reading back to the same Scene.
std::vector<std::string> example_paths() {
  std::vector<std::string> out;
  for (const char* name :
       {"demo.toml", "paper_quarter.toml", "verify_collision.toml", "verify_bed.toml"})
    out.push_back((source_dir() / "inputs" / name).string());
  out.push_back((source_dir() / "tests" / "stability" / "cell.toml").string());
  return out;
}

TEST(SceneAsRun, ReadsBackToTheSameSceneWithEveryKey) {
  const std::vector<std::vector<std::string>> overrides = {
      {},
      {"material.stiffness=200", "output.snapshot_interval=0.25",
       "gravity.g=[0,0,-3]"}};  // a vector (sideways g: refused in a wedge)
  for (const std::string& path : example_paths())
    for (const auto& o : overrides) {
      const Scene s = read_scene_file(path, o);
      const std::string text = scene_as_run_toml(s);
      const Scene again = parse_scene(text, path + " (as run)");
      expect_same_scene(s, again);
      const std::string again_text = scene_as_run_toml(again);  // (its header names the source)
      EXPECT_EQ(again_text.substr(again_text.find("\n[scene]")),
                text.substr(text.find("\n[scene]")))
          << "not a fixed point: " << path;
      for (const SectionSpec& sec : scene_schema()) {
        if (sec.tables || !kind_uses(sec.kinds, s.kind) ||
            (sec.name == "averaging" && !s.averaging.enabled))
          continue;
        for (const KeySpec& k : sec.keys) {
          if (k.type == KeyType::tables || !kind_uses(k.kinds, s.kind)) continue;
          std::string set = "\n", unset = "\n# ";
          set += k.name, unset += k.name;
          EXPECT_TRUE(text.find(set + " = ") != std::string::npos ||
                      text.find(unset + ": not set") != std::string::npos)
              << sec.name << "." << k.name << " missing from the scene as run of " << path;
        }
      }
      for (const std::string& ov : o) EXPECT_NE(text.find("--set " + ov), std::string::npos);
    }
}

TEST(SceneAsRun, NewKeysRoundTrip) {
  const Scene s = parse(one_particle_with(
      "[[walls]]\nkind = \"cylinder\"\nradius = 0.05\n[[walls]]\npoint = [0, 0, -1e-3]\n"
      "normal = [0, 0, 3]\nvelocity = [0, 0, 0.01]\n"));
  const Scene again = parse(scene_as_run_toml(s));
  expect_same_scene(s, again);
  expect_vec(again.walls[1].normal_given, {0.0, 0.0, 3.0});
  const Scene b =
      parse(split_bottom_with("[preparation]\nallow_unsettled = true\npacking = \"x.data\"\n"));
  EXPECT_TRUE(b.preparation.allow_unsettled);
  expect_same_scene(b, parse(scene_as_run_toml(b)));
}

TEST(SceneSchema, DocumentsEveryKeyTheReaderKnows) {
  const std::string md = scene_keys_markdown();
  for (const SectionSpec& sec : scene_schema()) {
    EXPECT_NE(md.find("## [" + std::string(sec.tables ? "[" : "") + std::string(sec.name)),
              std::string::npos);
    for (const KeySpec& k : sec.keys) {
      EXPECT_NE(md.find("| `" + std::string(k.name) + "` |"), std::string::npos) << k.name;
      EXPECT_FALSE(k.meaning.empty()) << sec.name << "." << k.name;
    }
  }
  // A key the schema does not list is refused, one it lists is accepted (with --set).
  expect_error(kSplitBottom, {"unknown key preparation.allow_unsettle"},
               {"preparation.allow_unsettle=true"});
  EXPECT_TRUE(
      parse(kSplitBottom, {"preparation.allow_unsettled=true"}).preparation.allow_unsettled);
}

// The one table is the reader, the writer and --set at once: every key is bound, and every
// key's value in a default scene, given back with --set, reads to the same value.
TEST(SceneSchema, EveryKeyIsBoundAndItsValueReadsBackThroughSet) {
  int checked = 0;
  for (const SectionSpec& sec : scene_schema()) {
    for (const KeySpec& k : sec.keys) {
      if (k.type == KeyType::tables) continue;
      EXPECT_TRUE(k.bind.set && k.bind.get) << sec.name << "." << k.name << " is not bound";
      EXPECT_EQ(k.type == KeyType::choice, !k.bind.choices.empty()) << k.name;
      if (sec.tables || !k.default_note.empty()) continue;  // entries; defaults in words
      const bool particles = k.kinds == KindUse::particles;
      const std::string text = particles ? one_particle_with("") : kSplitBottom;
      const Scene s = parse(text);
      const std::optional<std::string> v = k.value(s, 0);
      if (!v) continue;  // not set by default
      const std::string key = std::string(sec.name) + "." + std::string(k.name);
      const Scene again = parse(text, {key + "=" + *v});
      EXPECT_EQ(k.value(again, 0), v) << key;
      ++checked;
    }
  }
  EXPECT_GE(checked, 30);
}

TEST(SceneSchema, ChoicesAreTheEnumsSpellings) {
  using B = AveragingSpec::Binning;
  for (const B b : {B::volume, B::branch, B::centre}) {
    EXPECT_EQ(enum_from<B>(enum_name(b)), b);
    EXPECT_EQ(
        parse(kSplitBottom, {std::string("averaging.binning=") + enum_name(b)}).averaging.binning,
        b);
  }
  EXPECT_STREQ(enum_name(ParallelSpec::Decomposition::automatic), "auto");
  EXPECT_FALSE(enum_from<WallEntry::Side>("up").has_value());
  expect_error(kSplitBottom,
               {"averaging.binning", "unknown binning \"bins\"",
                "\"volume\", \"branch\" or "
                "\"centre\""},
               {"averaging.binning=bins"});
  const Scene c = parse(
      "[scene]\nkind = \"particles\"\n[[particles.list]]\nposition = [0.01, 0, 0]\nradius = "
      "1e-3\n[[walls]]\nkind = \"cylinder\"\nradius = 0.05\nside = \"inside\"\n"
      "[[walls]]\nkind = \"cylinder\"\nradius = 0.005\nside = \"outside\"\n");
  EXPECT_EQ(c.walls[0].kind, WallEntry::Kind::cylinder);
  EXPECT_EQ(c.walls[1].side, WallEntry::Side::outside);
}

TEST(SceneSchema, KeysOfAnotherWallKindAreRefusedNamingBoth) {
  expect_error(one_particle_with("[[walls]]\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\nside = "
                                 "\"inside\"\n"),
               {"walls[0].side", "not a key of a plane wall",
                "plane walls: point, normal, velocity; cylinder walls: radius, side"});
}

TEST(SceneSchema, TheDocsSayTheAllowedValues) {
  const std::string md = scene_keys_markdown();
  EXPECT_NE(md.find("| default | meaning | allowed |"), std::string::npos);
  EXPECT_NE(md.find("| Particle density. | > 0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| (0, 1] |"), std::string::npos);
  EXPECT_NE(md.find("| (0, 360] |"), std::string::npos);
  EXPECT_NE(md.find("| \"auto\", \"sectors\", \"metis\" |"), std::string::npos);
  EXPECT_NE(md.find("| `side` | string | particles |  | \"inside\" |"), std::string::npos);
  EXPECT_NE(md.find("| `point` | 3 numbers | particles | m | required |"), std::string::npos);
}

TEST(SceneStrict, SweepFileIsNamedAsOne) {
  expect_error("[sweep]\nname = \"x\"\nbase = \"cell.toml\"\n[[point]]\nname = \"a\"\n",
               {"this is a sweep file", "tools/sweep scenes/x.toml --run"});
}

TEST(SceneStrict, IntegersBeyond64BitsAreRefusedNotClamped) {
  expect_error(split_bottom_with("seed = 18446744073709551615\n"), {"scene.seed", "out of range"});
  expect_error(split_bottom_with("seed = 9223372036854775807\n"), {"scene.seed", "out of range"});
  expect_error(split_bottom_with("[time]\nsteps = 99999999999999999999\n"),
               {"time.steps", "out of range"});
  EXPECT_EQ(parse(split_bottom_with("seed = 9223372036854775806\n")).seed, 9223372036854775806u);
}

TEST(SceneValidate, ParticlesFromAFileOrAList) {
  expect_error(one_particle_with("[particles]\nfile = \"packing.data\"\n"),
               {"particles.file, particles.list", "not both"});
  const Scene s = parse("[scene]\nkind = \"particles\"\n[particles]\nfile = \"packing.data\"\n");
  EXPECT_EQ(s.particles.file, "packing.data");  // read by the app layer (packing_import)
  expect_error(split_bottom_with("[particles]\nfile = \"p.data\"\n"),
               {"particles.file", "only used by kind \"particles\""});
}

// ---------------------------------------------------------------- files

TEST(SceneFile, ReadsAFile) {
  const TempFile f(kParticles);
  const Scene s = read_scene_file(f.path());
  EXPECT_EQ(s.source_path, f.path());
  EXPECT_EQ(s.source_text, kParticles);
  EXPECT_EQ(s.particles.list.size(), 2u);
}

TEST(SceneFile, ErrorsNameTheFile) {
  const TempFile f(split_bottom_with("[material]\nstiffness = -3\n"));
  try {
    read_scene_file(f.path());
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), f.path() + ": material.stiffness: must be positive (got -3)");
  }
}

TEST(SceneFile, MissingFile) {
  const std::string path = "/nonexistent-sbdem-dir/scene.toml";
  try {
    read_scene_file(path);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(path + ": ", 0), 0u) << msg;
    EXPECT_NE(msg.find("No such file or directory"), std::string::npos) << msg;
  }
}

TEST(SceneFile, DirectoryIsNotAFile) {
  const std::string dir = std::filesystem::temp_directory_path().string();
  try {
    read_scene_file(dir);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("Is a directory"), std::string::npos) << e.what();
  }
}

TEST(SceneFile, SyntaxErrorCarriesTomlMessageWithTheLine) {
  const std::string msg = error_of("[scene]\nkind = \"split_bottom\"\nseed = abc\n");
  EXPECT_EQ(msg.rfind(kFile + ": TOML syntax error", 0), 0u) << msg;
  EXPECT_NE(msg.find("line 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("[error]"), std::string::npos) << msg;  // toml11's own report
  EXPECT_NE(msg.find("seed = abc"), std::string::npos) << msg;
}

TEST(SceneFile, DuplicateKeyIsASyntaxError) {
  const std::string msg = error_of("[scene]\nkind = \"split_bottom\"\nkind = \"particles\"\n");
  EXPECT_EQ(msg.rfind(kFile + ": TOML syntax error", 0), 0u) << msg;
  EXPECT_NE(msg.find("kind"), std::string::npos) << msg;
}

// ---------------------------------------------------------------- example scenes

TEST(SceneExamples, VerifyCollision) {
  const Scene s = read_scene_file((source_dir() / "inputs" / "verify_collision.toml").string());
  ASSERT_EQ(s.particles.list.size(), 2u);
  EXPECT_TRUE(s.walls.empty());
  EXPECT_EQ(s.gravity_m_s2.z, 0.0);
  const auto &a = s.particles.list[0], &b = s.particles.list[1];
  EXPECT_EQ(a.radius_m, 1.1e-3);
  EXPECT_EQ(b.radius_m, 1.1e-3);
  EXPECT_EQ(a.velocity_m_s.x, 0.1);
  EXPECT_EQ(b.velocity_m_s.x, -0.1);
  const double gap = b.position_m.x - a.position_m.x - 2.2e-3;
  EXPECT_NEAR(gap, 0.2e-3, 1e-12);
  const double m_r = 0.5 * sphere_mass(1.1e-3, 2000.0);
  const double t_c = contact_time(100.0, damping_from_restitution(100.0, 0.875, m_r), m_r);
  const double t_touch = gap / 0.2;
  ASSERT_TRUE(s.time.duration_s.has_value());
  EXPECT_GT(*s.time.duration_s, t_touch + 1.2 * t_c);  // collides and separates
  EXPECT_NEAR(*s.time.duration_s / t_c, 3.0, 0.2);
}

TEST(SceneExamples, VerifyBed) {
  const Scene s = read_scene_file((source_dir() / "inputs" / "verify_bed.toml").string());
  EXPECT_EQ(s.particles.list.size(), 30u);
  EXPECT_EQ(s.walls.size(), 5u);
  EXPECT_EQ(s.gravity_m_s2.z, -9.81);
  EXPECT_EQ(s.time.duration_s, 0.5);
  EXPECT_EQ(s.particles.radius_mean_m, 1e-3);
}

}  // namespace
}  // namespace sbdem
