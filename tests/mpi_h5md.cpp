// H5MD snapshots at any rank count: every rank builds a store that owns a scattered subset
// of the ids (stored in shuffled order, with a few ghosts after the owned particles, which
// must not be written), the ownership changes between snapshots as after a migration, and
// rank 0 reads the file back serially and compares every value bit for bit in id order
// (a regression check: tolerance zero). Also: a rank owning nothing, N = 0, the /h5md
// metadata, the XDMF sidecar (checked in C++ and, when /usr/bin/python3 has them, with
// xml.etree and h5py) and the errors. Output goes to a fresh directory under
// $SBDEM_TEST_TMPDIR (default /tmp) made by rank 0; it is removed when the test passes.
#include <gtest/gtest.h>
#include <mpi.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "sbdem/io/h5md.hpp"
#include "sbdem/io/json.hpp"

namespace {

using sbdem::ParticleSnapshot;
using sbdem::ParticleStore;
using sbdem::Vec3;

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

// A directory unique to this test, made by rank 0, its name broadcast ("" on failure).
std::string make_shared_tmpdir() {
  std::string dir;
  if (world_rank() == 0) {
    const char* base = std::getenv("SBDEM_TEST_TMPDIR");
    std::string tmpl =
        std::string(base != nullptr && *base != '\0' ? base : "/tmp") + "/sbdem_h5md_XXXXXX";
    if (mkdtemp(tmpl.data()) != nullptr) dir = tmpl;
  }
  int len = static_cast<int>(dir.size());
  MPI_Bcast(&len, 1, MPI_INT, 0, MPI_COMM_WORLD);
  dir.resize(static_cast<std::size_t>(len));
  MPI_Bcast(dir.data(), len, MPI_CHAR, 0, MPI_COMM_WORLD);
  return dir;
}

// The owner of particle id in snapshot s: scattered, blocks, scattered again.
int owner_of(std::int64_t id, int s, std::int64_t n_total, int nranks) {
  switch (s % 3) {
    case 0:
      return static_cast<int>((id * 7) % nranks);
    case 1:
      return static_cast<int>(id * nranks / n_total);
    default:
      return static_cast<int>((id * 3 + 1) % nranks);
  }
}

// Field values of particle id in snapshot s, chosen to use many bit patterns (negative
// zero, subnormals, powers of two, transcendental results).
Vec3 position_of(std::int64_t id, int s) {
  const double d = static_cast<double>(id);
  return {0.001 * d + 0.5 * s, std::sin(0.1 * d + s), 1.0 / (3.0 + d + s)};
}
Vec3 velocity_of(std::int64_t id, int s) {
  const double d = static_cast<double>(id);
  return {id % 3 == 0 ? -0.0 : std::sqrt(d + s), 1e-310 * (s + 1), -std::exp(-0.01 * d)};
}
Vec3 angular_velocity_of(std::int64_t id, int s) {
  const double d = static_cast<double>(id);
  return {std::cos(d * s), 0.3 * s - d, std::ldexp(1.0, -static_cast<int>(id % 50))};
}
double radius_of(std::int64_t id, int s) {
  return 1e-3 * (1.0 + 0.1 * std::sin(static_cast<double>(id) + 7.0 * s));
}
std::int64_t step_of(int s) {
  return 100 * s + 5;
}
double time_of(int s) {
  return 0.1 * s + 1e-3 / 3.0;
}

// This rank's store for snapshot s: its owned ids in shuffled order, then two ghosts whose
// values are wrong on purpose (a writer that wrote ghosts would corrupt the file).
ParticleStore make_store(std::int64_t n_total, int s) {
  std::vector<std::int64_t> ids;
  for (std::int64_t id = 0; id < n_total; ++id)
    if (owner_of(id, s, n_total, world_size()) == world_rank()) ids.push_back(id);
  std::mt19937_64 rng(12345u + 977u * static_cast<unsigned>(world_rank()) + 31u * s);
  std::shuffle(ids.begin(), ids.end(), rng);
  ParticleStore store;
  for (const std::int64_t id : ids)
    store.push_back(id, position_of(id, s), velocity_of(id, s), angular_velocity_of(id, s),
                    radius_of(id, s), 1.0, sbdem::Motion::free);
  if (n_total == 0) return store;
  const Vec3 bad{NAN, NAN, NAN};
  store.resize(store.n_owned + 2);
  for (std::size_t k = store.n_owned; k < store.size(); ++k) {
    store.id[k] = static_cast<std::int64_t>(k % static_cast<std::size_t>(n_total));
    store.position[k] = store.velocity[k] = store.angular_velocity[k] = bad;
    store.radius[k] = NAN;
  }
  return store;
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}
bool same_bits(Vec3 a, Vec3 b) {
  return same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z);
}

// Rows whose values differ in any bit from the expected ones of snapshot s ("" if none).
std::string mismatches(const ParticleSnapshot& snap, int s) {
  std::ostringstream out;
  for (std::size_t i = 0; i < snap.id.size(); ++i) {
    const auto id = static_cast<std::int64_t>(i);
    const bool ok = snap.id[i] == id && same_bits(snap.position[i], position_of(id, s)) &&
                    same_bits(snap.velocity[i], velocity_of(id, s)) &&
                    same_bits(snap.angular_velocity[i], angular_velocity_of(id, s)) &&
                    same_bits(snap.radius[i], radius_of(id, s));
    if (!ok) out << " " << id;
  }
  return out.str();
}

void write_snapshots(const std::string& path, std::int64_t n_total, int n_snap) {
  sbdem::ParticleSnapshotWriter writer(path, MPI_COMM_WORLD, n_total, "sbdem tests");
  for (int s = 0; s < n_snap; ++s) writer.write(make_store(n_total, s), step_of(s), time_of(s));
  EXPECT_EQ(writer.snapshots_written(), n_snap);
  writer.close();
}

// Rank 0: the whole file against the expected values.
void check_round_trip(const std::string& path, std::int64_t n_total, int n_snap) {
  ASSERT_EQ(sbdem::count_snapshots(path), n_snap);
  ASSERT_EQ(sbdem::count_particles(path), n_total);
  for (int s = 0; s < n_snap; ++s) {
    const ParticleSnapshot snap = sbdem::read_snapshot(path, s);
    EXPECT_EQ(snap.step, step_of(s));
    EXPECT_TRUE(same_bits(snap.time_s, time_of(s)));
    ASSERT_EQ(snap.id.size(), static_cast<std::size_t>(n_total));
    EXPECT_EQ(mismatches(snap, s), "") << "snapshot " << s << ", rows that differ";
  }
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// Runs a shell command; its exit status (-1 if it did not run).
int run(const std::string& command) {
  const int status = std::system(command.c_str());
  return status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class H5md : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = make_shared_tmpdir();
    ASSERT_FALSE(dir_.empty()) << "could not create a temporary directory";
    path_ = dir_ + "/particles.h5";
  }
  void TearDown() override {
    MPI_Barrier(MPI_COMM_WORLD);
    if (world_rank() != 0 || dir_.empty()) return;
    if (HasFailure())
      std::cerr << "keeping the output of the failed test in " << dir_ << "\n";
    else
      std::filesystem::remove_all(dir_);
  }
  bool root() const { return world_rank() == 0; }
  std::string dir_, path_;
};

TEST_F(H5md, ScatteredOwnershipRoundTripsBitForBit) {
  write_snapshots(path_, 1000, 3);
  if (root()) check_round_trip(path_, 1000, 3);
}

TEST_F(H5md, RanksOwningNothingTakePart) {
  const std::int64_t n_total = 2;
  const int idle = static_cast<int>(make_store(n_total, 0).n_owned == 0);
  int idle_ranks = 0;
  MPI_Allreduce(&idle, &idle_ranks, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(idle_ranks, world_size() > 2 ? world_size() - 2 : 0);  // ids 0, 1 on ranks 0, 7%n
  write_snapshots(path_, n_total, 3);
  if (root()) check_round_trip(path_, n_total, 3);
}

TEST_F(H5md, NoParticlesAtAll) {
  write_snapshots(path_, 0, 2);
  if (root()) check_round_trip(path_, 0, 2);
}

TEST_F(H5md, MetadataAndBox) {
  write_snapshots(path_, 10, 1);
  if (!root()) return;
  const sbdem::H5mdInfo info = sbdem::read_h5md_info(path_);
  EXPECT_EQ(info.version[0], 1);
  EXPECT_EQ(info.version[1], 1);
  EXPECT_EQ(info.author, "sbdem tests");
  EXPECT_EQ(info.creator, "sbdem");
#ifdef SBDEM_VERSION
  EXPECT_EQ(info.creator_version, SBDEM_VERSION);
#else
  EXPECT_FALSE(info.creator_version.empty());
#endif
  EXPECT_EQ(info.box_dimension, 3);
  EXPECT_EQ(info.box_boundary, (std::vector<std::string>{"none", "none", "none"}));
}

TEST_F(H5md, XdmfSidecarDescribesEverySnapshot) {
  write_snapshots(path_, 50, 3);
  if (!root()) return;
  const std::string xdmf = dir_ + "/particles.xdmf";
  ASSERT_EQ(sbdem::xdmf_path_for(path_), xdmf);
  EXPECT_FALSE(std::filesystem::exists(xdmf + ".tmp"));
  const std::string text = read_text(xdmf);
  EXPECT_EQ(count_of(text, "CollectionType=\"Temporal\""), 1u);
  EXPECT_EQ(count_of(text, "GridType=\"Uniform\""), 3u);
  EXPECT_EQ(count_of(text, "particles.h5:/particles/all/position/value"), 3u);
  EXPECT_EQ(count_of(text, "<Attribute "), 12u);
  EXPECT_NE(text.find("<Time Value=\"" + sbdem::json_number(time_of(2)) + "\"/>"),
            std::string::npos);
}

// The XML parses and its hyperslabs name snapshots 0, 1, 2; h5py sees the H5MD shapes.
const char* kPythonCheck = R"PY(
import sys, xml.etree.ElementTree as ET
d, n, t = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
root = ET.parse(d + "/particles.xdmf").getroot()
grids = root.find("Domain").find("Grid").findall("Grid")
assert len(grids) == t, len(grids)
for k, g in enumerate(grids):
    slab = g.find("Geometry").find("DataItem")
    start = slab.findall("DataItem")[0].text.split()
    assert int(start[0]) == k and slab.get("Dimensions") == "1 %d 3" % n, (start, slab.attrib)
    names = [a.get("Name") for a in g.findall("Attribute")]
    assert names == ["velocity", "angular_velocity", "radius", "id"], names
try:
    import h5py, numpy
except ImportError:
    sys.exit(0)
with h5py.File(d + "/particles.h5", "r") as f:
    a = f["particles/all"]
    for name in ("position", "velocity", "angular_velocity"):
        assert a[name + "/value"].shape == (t, n, 3) and a[name + "/value"].dtype == "f8"
    assert a["radius/value"].shape == (t, n) and a["radius/value"].dtype == "f8"
    assert a["id/value"].shape == (t, n) and a["id/value"].dtype == "i8"
    assert (a["id/value"][...] == numpy.arange(n)[None, :]).all()
    assert list(a["velocity/step"][...]) == [100 * s + 5 for s in range(t)]
    assert list(f["h5md"].attrs["version"]) == [1, 1]
    assert a["position/value"].maxshape[0] is None
)PY";

TEST_F(H5md, XdmfParsesAndH5pyReadsTheShapes) {
  write_snapshots(path_, 50, 3);
  if (!root()) return;
  if (run("/usr/bin/python3 -c 'import xml.etree.ElementTree' 2>/dev/null") != 0)
    GTEST_SKIP() << "/usr/bin/python3 is not available";
  const std::string script = dir_ + "/check.py";
  std::ofstream(script) << kPythonCheck;
  EXPECT_EQ(run("/usr/bin/python3 " + script + " " + dir_ + " 50 3"), 0);
}

TEST_F(H5md, MissingDirectoryIsAnErrorNamingThePath) {
  const std::string bad = dir_ + "/no/such/dir/particles.h5";
  try {
    sbdem::ParticleSnapshotWriter writer(bad, MPI_COMM_WORLD, 10);
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
}

// Every rank throws, and nothing is appended, when an id is missing or owned twice.
TEST_F(H5md, WrongOwnershipThrowsOnEveryRank) {
  const std::int64_t n_total = 12;
  sbdem::ParticleSnapshotWriter writer(path_, MPI_COMM_WORLD, n_total);
  ParticleStore store = make_store(n_total, 1);  // blocks: the last rank owns id 11
  if (world_rank() == world_size() - 1) store.id[0] = store.id[0] == 0 ? 1 : 0;  // twice
  EXPECT_THROW(writer.write(store, 0, 0.0), std::runtime_error);
  store = make_store(n_total, 1);
  store.n_owned -= static_cast<std::size_t>(world_rank() == 0);  // one id missing
  EXPECT_THROW(writer.write(store, 0, 0.0), std::runtime_error);
  EXPECT_EQ(writer.snapshots_written(), 0);
  writer.write(make_store(n_total, 1), 7, 0.5);
  EXPECT_EQ(writer.snapshots_written(), 1);
}

}  // namespace
