// Restarts continue a run bit for bit (LAMMPS' restart template): "run to the end" against
// "run to step n, stop as if killed (with checkpoint.h5 of step n), restart, run to the end"
// give bitwise identical final states: every state field of every particle by id, every pair
// spring by key, every wall spring by id, step, time and drive. Through the real driver
// (run_scene), for a small split-bottom cell interrupted while settling, right after gluing
// (prepared.h5), while shearing and while re-settling a packing, and for a bed of frictional
// spheres in a box of walls (inputs/verify_bed.toml). The first part runs on k ranks and the
// restart on another count: same count, P-1 -> P and P -> P-1 (1 -> 2, 2 -> 3, 3 -> 4 ...).
// A prepared packing started without changes reproduces the run it came from; with another
// g it re-settles and starts from the packing's particles (by id). The cell and the bed again
// with the Hertz-Mindlin law (material.contact_law = "hertz_mindlin"), and with rolling
// resistance (material.rolling_friction = 0.1: the rolling angles by key too); a checkpoint
// without rolling angles is refused by a run with rolling, naming the key.
// Tolerance: none, all comparisons are of bytes.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "sbdem/app/run.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/io/h5md.hpp"
#include "sbdem/io/scene_file.hpp"
#include "sbdem/protocol/compatibility.hpp"

namespace sbdem {
namespace {

namespace fs = std::filesystem;

// Settles 1347 steps (it cannot converge before the fall time: the settle phase ends by its
// maximum), then shears 400 steps.
const char* kCell = R"(
[scene]
kind = "split_bottom"
seed = 7
[geometry]
r_inner = 0.010
r_split = 0.030
r_outer = 0.040
sector_degrees = 90.0
rotation_hz = 0.1
fill_height = 0.012
[preparation]
settle_max = 0.02
allow_unsettled = true
[time]
steps = 400
)";
constexpr std::int64_t kSettleSteps = 1347;  // ceil(0.02 s / dt)

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int world_size() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

// The first k ranks of MPI_COMM_WORLD (MPI_COMM_NULL on the others).
MPI_Comm first_ranks(int k) {
  MPI_Comm c = MPI_COMM_NULL;
  MPI_Comm_split(MPI_COMM_WORLD, world_rank() < k ? 0 : MPI_UNDEFINED, world_rank(), &c);
  return c;
}

std::string bed_text() {
  const char* src = std::getenv("SBDEM_SOURCE_DIR");
  const fs::path path = fs::path(src ? src : ".") / "inputs" / "verify_bed.toml";
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

struct Run {
  std::string out{};                     // output directory
  std::vector<std::string> overrides{};  // --set
  std::string restart{};                 // --restart
  std::int64_t interrupt_at = -1;        // stop as if killed after this step
  int ranks = 0;                         // first ranks of the world taking part (0: all)
};

// Runs on the ranks of r (the others wait); removes r.out first.
void run(const std::string& toml, const Run& r) {
  if (world_rank() == 0) fs::remove_all(r.out);
  MPI_Barrier(MPI_COMM_WORLD);
  MPI_Comm comm = first_ranks(r.ranks > 0 ? r.ranks : world_size());
  if (comm != MPI_COMM_NULL) {
    const Scene s = parse_scene(toml, "restart_test.toml", r.overrides);
    const DerivedParameters d = derive_parameters(s);
    std::optional<Checkpoint> restart, packing;
    if (!r.restart.empty()) {
      restart = read_checkpoint(r.restart);
      EXPECT_EQ(restart_mismatch(s, *restart), "");
    } else if (!s.preparation.packing.empty()) {
      packing = read_checkpoint(s.preparation.packing);
      EXPECT_EQ(packing_mismatch(s, *packing), "");
    }
    RunContext ctx{comm,
                   s,
                   d,
                   r.out,
                   true,
                   restart ? &*restart : nullptr,
                   packing ? &*packing : nullptr,
                   r.interrupt_at};
    bool interrupted = false;
    try {
      run_scene(ctx);
    } catch (const RunInterrupted&) {
      interrupted = true;
    }
    EXPECT_EQ(interrupted, r.interrupt_at >= 0) << r.out;
    MPI_Comm_free(&comm);
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// Every state field by id, every spring, the clock and the drive: bitwise (rank 0 checks).
void expect_same_state(const std::string& a_path, const std::string& b_path) {
  if (world_rank() != 0) return;
  const Checkpoint a = read_checkpoint(a_path), b = read_checkpoint(b_path);
  EXPECT_EQ(a.info.step, b.info.step) << b_path;
  EXPECT_EQ(std::memcmp(&a.info.time_s, &b.info.time_s, sizeof(double)), 0) << b_path;
  EXPECT_EQ(a.info.phase, b.info.phase);
  EXPECT_EQ(a.info.phase_start_step, b.info.phase_start_step);
  EXPECT_EQ(a.info.drive_omega_rad_s, b.info.drive_omega_rad_s);
  EXPECT_EQ(a.info.drive_start_time_s, b.info.drive_start_time_s);
  EXPECT_EQ(a.info.friction, b.info.friction);
  ASSERT_EQ(a.particles.size(), b.particles.size());
#define SBDEM_COMPARE(type, name, doc)                                                            \
  {                                                                                               \
    std::size_t differing = 0;                                                                    \
    for (std::size_t k = 0; k < a.particles.size(); ++k)                                          \
      differing += std::memcmp(&a.particles.name[k], &b.particles.name[k], sizeof(type)) != 0;    \
    EXPECT_EQ(differing, 0u) << #name << ": particles differing, " << b_path << " vs " << a_path; \
  }
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_COMPARE)
#undef SBDEM_COMPARE
  EXPECT_TRUE(a.springs.pairs.keys == b.springs.pairs.keys) << "pair spring keys, " << b_path;
  EXPECT_TRUE(same_bytes(a.springs.pairs.springs, b.springs.pairs.springs))
      << "pair springs, " << b_path;
  EXPECT_EQ(a.springs.rolling, b.springs.rolling) << b_path;
  EXPECT_TRUE(same_bytes(a.springs.pairs.rolling, b.springs.pairs.rolling))
      << "pair rolling angles, " << b_path;
  ASSERT_EQ(a.springs.walls.size(), b.springs.walls.size());
  for (std::size_t w = 0; w < a.springs.walls.size(); ++w) {
    EXPECT_EQ(a.springs.walls[w].ids, b.springs.walls[w].ids) << "wall " << w << ", " << b_path;
    EXPECT_TRUE(same_bytes(a.springs.walls[w].springs, b.springs.walls[w].springs)) << "wall " << w;
    EXPECT_TRUE(same_bytes(a.springs.walls[w].rolling, b.springs.walls[w].rolling))
        << "wall " << w << " rolling angles";
  }
  EXPECT_EQ(a.checksums.state, b.checksums.state) << b_path;
}

std::size_t spring_count(const std::string& path) {
  const Checkpoint c = read_checkpoint(path);
  std::size_t n = c.springs.pairs.keys.size();
  for (const auto& w : c.springs.walls) n += w.ids.size();
  return n;
}

// The reference: the whole cell run, uninterrupted, on all ranks (once per executable).
const std::string& cell_reference() {
  static const std::string dir = [] {
    run(kCell, {.out = "cell_ref"});
    if (world_rank() == 0) {
      EXPECT_GT(spring_count("cell_ref/checkpoint.h5"), 50u) << "too few springs to test";
    }
    return std::string("cell_ref");
  }();
  return dir;
}

// Interrupted on `first` ranks at step `at`, then restarted on `then` ranks.
void expect_cell_continues(const std::string& name, std::int64_t at, int first, int then) {
  const std::string ref = cell_reference() + "/checkpoint.h5";
  run(kCell, {.out = name + "_a", .interrupt_at = at, .ranks = first});
  if (world_rank() == 0) {
    const Checkpoint c = read_checkpoint(name + "_a/checkpoint.h5");
    EXPECT_EQ(c.info.step, at) << "the interrupted run's checkpoint";
  }
  run(kCell, {.out = name + "_b", .restart = name + "_a/checkpoint.h5", .ranks = then});
  expect_same_state(ref, name + "_b/checkpoint.h5");
}

int fewer() {
  return std::max(1, world_size() - 1);
}

TEST(Restart, CellWhileShearingSameRanks) {
  expect_cell_continues("shear_same", kSettleSteps + 150, world_size(), world_size());
}

TEST(Restart, CellWhileSettlingOnMoreRanks) {  // 1 -> 2, 2 -> 3, 3 -> 4 (1 -> 1 alone)
  expect_cell_continues("settle_more", 777, fewer(), world_size());
}

TEST(Restart, CellWhileShearingOnFewerRanks) {  // 2 -> 1, 3 -> 2, 4 -> 3
  expect_cell_continues("shear_fewer", kSettleSteps + 311, world_size(), fewer());
}

TEST(Restart, CellFromThePreparedPacking) {
  const std::string ref = cell_reference();
  if (world_rank() == 0) {
    const Checkpoint p = read_checkpoint(ref + "/prepared.h5");
    EXPECT_EQ(p.info.phase, "prepared");
    EXPECT_EQ(p.info.step, kSettleSteps);
    EXPECT_FALSE(p.info.friction);
  }
  // --restart prepared.h5 continues into the shear phase ...
  run(kCell, {.out = "from_prepared_restart", .restart = ref + "/prepared.h5", .ranks = fewer()});
  expect_same_state(ref + "/checkpoint.h5", "from_prepared_restart/checkpoint.h5");
  // ... and so does a new run that names it as its packing, the physics being the same.
  run(kCell, {.out = "from_prepared_packing",
              .overrides = {"preparation.packing=\"" + ref + "/prepared.h5\""}});
  expect_same_state(ref + "/checkpoint.h5", "from_prepared_packing/checkpoint.h5");
}

TEST(Restart, PackingWithOtherGravityResettlesFromThePackingAndRestarts) {
  const std::string ref = cell_reference();
  const std::vector<std::string> set = {"preparation.packing=\"" + ref + "/prepared.h5\"",
                                        "gravity.g=6.0"};
  run(kCell, {.out = "resettle_ref", .overrides = set});
  if (world_rank() == 0) {
    // The first snapshot is the packing itself, particle by particle.
    const Checkpoint p = read_checkpoint(ref + "/prepared.h5");
    const ParticleSnapshot s = read_snapshot("resettle_ref/particles.h5", 0);
    EXPECT_EQ(s.step, p.info.step);
    ASSERT_EQ(s.id.size(), p.particles.size());
    EXPECT_TRUE(same_bytes(s.position, p.particles.position));
    EXPECT_TRUE(same_bytes(s.velocity, p.particles.velocity));
    EXPECT_TRUE(same_bytes(s.radius, p.particles.radius));
    // It re-settled (glued particles kept) and then sheared, and wrote its own packing.
    const Checkpoint own = read_checkpoint("resettle_ref/prepared.h5");
    EXPECT_EQ(own.particles.motion, p.particles.motion);
    EXPECT_NE(find_array(own.protocol, "resettle"), nullptr);
    const Checkpoint end = read_checkpoint("resettle_ref/checkpoint.h5");
    EXPECT_EQ(end.info.phase, "shear");
    EXPECT_EQ(end.info.step, end.info.phase_start_step + 400);
    EXPECT_GT(end.info.phase_start_step, p.info.step);
  }
  // Interrupted while re-settling, continued on another rank count.
  run(kCell, {.out = "resettle_a",
              .overrides = set,
              .interrupt_at = kSettleSteps + 555,
              .ranks = fewer()});
  run(kCell, {.out = "resettle_b", .overrides = set, .restart = "resettle_a/checkpoint.h5"});
  expect_same_state("resettle_ref/checkpoint.h5", "resettle_b/checkpoint.h5");
}

TEST(Restart, CellWithHertzMindlinWhileShearingOnFewerRanks) {
  const std::vector<std::string> set = {"material.contact_law=\"hertz_mindlin\"",
                                        "material.youngs_modulus=1e6", "material.impact_speed=0.3"};
  run(kCell, {.out = "hm_ref", .overrides = set});
  if (world_rank() == 0) {
    EXPECT_GT(spring_count("hm_ref/checkpoint.h5"), 50u) << "too few springs to test";
  }
  const Checkpoint ref = read_checkpoint("hm_ref/checkpoint.h5");
  const std::int64_t at = ref.info.step - 150;  // while shearing
  run(kCell, {.out = "hm_a", .overrides = set, .interrupt_at = at});
  run(kCell, {.out = "hm_b", .overrides = set, .restart = "hm_a/checkpoint.h5", .ranks = fewer()});
  expect_same_state("hm_ref/checkpoint.h5", "hm_b/checkpoint.h5");
}

TEST(Restart, CellWithRollingWhileShearingOnFewerRanks) {
  const std::vector<std::string> set = {"material.rolling_friction=0.1"};
  run(kCell, {.out = "roll_ref", .overrides = set});
  if (world_rank() == 0) {
    const Checkpoint c = read_checkpoint("roll_ref/checkpoint.h5");
    EXPECT_TRUE(c.springs.rolling);
    EXPECT_EQ(c.springs.pairs.rolling.size(), c.springs.pairs.keys.size());
    std::size_t turned = 0;
    for (const Vec3& t : c.springs.pairs.rolling) turned += !(t == Vec3{});
    EXPECT_GT(turned, 50u) << "too few rolling angles to test";
  }
  const Checkpoint ref = read_checkpoint("roll_ref/checkpoint.h5");
  const std::int64_t at = ref.info.step - 150;  // while shearing
  run(kCell, {.out = "roll_a", .overrides = set, .interrupt_at = at});
  run(kCell,
      {.out = "roll_b", .overrides = set, .restart = "roll_a/checkpoint.h5", .ranks = fewer()});
  expect_same_state("roll_ref/checkpoint.h5", "roll_b/checkpoint.h5");
}

// A checkpoint of a run without rolling resistance (as every older one) has no rolling angles:
// it reads (rolling off), and a restart with rolling on is refused, naming the key.
TEST(Restart, CheckpointWithoutRollingIsRefusedByARunWithRolling) {
  const std::string ref = cell_reference() + "/checkpoint.h5";
  if (world_rank() != 0) return;
  const Checkpoint c = read_checkpoint(ref);
  EXPECT_FALSE(c.springs.rolling);
  EXPECT_TRUE(c.springs.pairs.rolling.empty());
  const Scene s = parse_scene(kCell, "restart_test.toml", {"material.rolling_friction=0.1"});
  const std::string why = restart_mismatch(s, c);
  std::printf("refused: %s\n", why.c_str());
  EXPECT_NE(why.find("rolling_friction"), std::string::npos) << why;
}

void expect_bed_continues(const std::vector<std::string>& law) {
  const std::string bed = bed_text();
  ASSERT_FALSE(bed.empty()) << "inputs/verify_bed.toml not found (SBDEM_SOURCE_DIR)";
  std::vector<std::string> set = {"time.steps=7000", "output.snapshot_interval=0.0",
                                  "parallel.decomposition=\"metis\""};  // sectors: 1 rank
  set.insert(set.end(), law.begin(), law.end());
  run(bed, {.out = "bed_ref", .overrides = set});
  if (world_rank() == 0) {
    EXPECT_GT(spring_count("bed_ref/checkpoint.h5"), 10u) << "too few springs to test";
  }
  run(bed, {.out = "bed_a", .overrides = set, .interrupt_at = 4321, .ranks = fewer()});
  run(bed, {.out = "bed_b", .overrides = set, .restart = "bed_a/checkpoint.h5"});
  expect_same_state("bed_ref/checkpoint.h5", "bed_b/checkpoint.h5");
  run(bed, {.out = "bed_c", .overrides = set, .interrupt_at = 5000});
  run(bed, {.out = "bed_d", .overrides = set, .restart = "bed_c/checkpoint.h5", .ranks = fewer()});
  expect_same_state("bed_ref/checkpoint.h5", "bed_d/checkpoint.h5");
}

TEST(Restart, FrictionalBedInABoxOfWalls) {
  expect_bed_continues({});
}
TEST(Restart, FrictionalRollingBedInABoxOfWalls) {
  expect_bed_continues({"material.rolling_friction=0.1"});
}
TEST(Restart, FrictionalHertzMindlinBedInABoxOfWalls) {
  expect_bed_continues({"material.contact_law=\"hertz_mindlin\"", "material.youngs_modulus=1e6",
                        "material.impact_speed=0.3"});
}

}  // namespace
}  // namespace sbdem
