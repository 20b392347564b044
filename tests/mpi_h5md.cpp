// H5MD snapshots at any rank count: every rank builds a store that owns a scattered subset
// of the ids (stored in shuffled order, with a few ghosts after the owned particles, which
// must not be written), the ownership changes between snapshots as after a migration, and
// rank 0 reads the file back serially and compares every value bit for bit in id order
// (a regression check: tolerance zero). Also: a rank owning nothing, N = 0, the /h5md
// metadata (units module, variable-length unit strings, /parameters), the constant elements
// (radius and id stored once, mass time-independent) and the per-snapshot species, the XDMF
// sidecar (checked in C++ and, when /usr/bin/python3 has them, with xml.etree and h5py), the
// views /xdmf/NAME_T the sidecar refers to (virtual datasets, read here with HDF5 directly and
// compared bit for bit with the H5MD rows), appending to a file (one series across a restart)
// and the errors. Output goes to a fresh directory under
// $SBDEM_TEST_TMPDIR (default /tmp) made by rank 0; it is removed when the test passes.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "sbdem/core/text.hpp"
#include "sbdem/io/h5md.hpp"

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
// Constant per particle (the file stores them once); the motion class changes.
double radius_of(std::int64_t id) {
  return 1e-3 * (1.0 + 0.1 * std::sin(static_cast<double>(id)));
}
double mass_of(std::int64_t id) {
  return 8e-6 * (1.0 + 0.3 * std::cos(static_cast<double>(id)));
}
sbdem::Motion motion_of(std::int64_t id, int s) {
  return static_cast<sbdem::Motion>((id + s) % 3);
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
                    radius_of(id), mass_of(id), motion_of(id, s));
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
                    same_bits(snap.radius[i], radius_of(id)) &&
                    same_bits(snap.mass[i], mass_of(id)) &&
                    snap.species[i] == static_cast<std::int8_t>(motion_of(id, s));
    if (!ok) out << " " << id;
  }
  return out.str();
}

void write_snapshots(const std::string& path, std::int64_t n_total, int n_snap) {
  sbdem::SnapshotFileOptions opt{"sbdem tests", {{"scene", "[scene]\nkind = \"particles\"\n"}}, -1};
  sbdem::ParticleSnapshotWriter writer(path, MPI_COMM_WORLD, n_total, opt);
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

// Rank 0: the view /xdmf/NAME_T read serially with HDF5 (dims and raw values as
// mem_type); an empty dims vector if the dataset cannot be opened or is not virtual.
struct View {
  std::vector<hsize_t> dims;
  std::vector<unsigned char> bytes;  // H5Tget_size(mem_type) bytes per value
};
View read_view(const std::string& path, const std::string& name, hid_t mem_type) {
  View v;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) return v;
  const hid_t dset = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  if (dset >= 0) {
    const hid_t dcpl = H5Dget_create_plist(dset);
    const hid_t space = H5Dget_space(dset);
    const int ndims = H5Sget_simple_extent_ndims(space);
    if (H5Pget_layout(dcpl) == H5D_VIRTUAL && ndims > 0) {
      v.dims.resize(static_cast<std::size_t>(ndims));
      H5Sget_simple_extent_dims(space, v.dims.data(), nullptr);
      v.bytes.resize(H5Tget_size(mem_type) *
                     static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
      if (!v.bytes.empty() &&
          H5Dread(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.bytes.data()) < 0)
        v.dims.clear();
    }
    H5Sclose(space);
    H5Pclose(dcpl);
    H5Dclose(dset);
  }
  H5Fclose(file);
  return v;
}

template <class T>
bool same_bytes(const View& v, const std::vector<T>& ref) {
  return v.bytes.size() == ref.size() * sizeof(T) &&
         (ref.empty() || std::memcmp(v.bytes.data(), ref.data(), v.bytes.size()) == 0);
}

// Rank 0: the views of snapshot s (the four time-dependent elements) and the constant ones
// (/xdmf/radius_0, /xdmf/id_0) have the shapes (N, 3) / (N) and the bits of the H5MD rows of
// snapshot s (as read_snapshot reads them from /particles/all/NAME/value).
void check_views(const std::string& path, std::int64_t n_total, int s) {
  const ParticleSnapshot snap = sbdem::read_snapshot(path, s);
  const auto n = static_cast<hsize_t>(n_total);
  const std::string t = "_" + std::to_string(s);
  const View pos = read_view(path, "/xdmf/position" + t, H5T_NATIVE_DOUBLE);
  const View vel = read_view(path, "/xdmf/velocity" + t, H5T_NATIVE_DOUBLE);
  const View ang = read_view(path, "/xdmf/angular_velocity" + t, H5T_NATIVE_DOUBLE);
  const View spe = read_view(path, "/xdmf/species" + t, H5T_NATIVE_INT8);
  const View rad = read_view(path, "/xdmf/radius_0", H5T_NATIVE_DOUBLE);
  const View ids = read_view(path, "/xdmf/id_0", H5T_NATIVE_INT64);
  const std::vector<hsize_t> vec{n, 3}, scalar{n};
  EXPECT_EQ(pos.dims, vec) << "/xdmf/position" << t;
  EXPECT_EQ(vel.dims, vec) << "/xdmf/velocity" << t;
  EXPECT_EQ(ang.dims, vec) << "/xdmf/angular_velocity" << t;
  EXPECT_EQ(spe.dims, scalar) << "/xdmf/species" << t;
  EXPECT_EQ(rad.dims, scalar) << "/xdmf/radius_0";
  EXPECT_EQ(ids.dims, scalar) << "/xdmf/id_0";
  EXPECT_TRUE(same_bytes(pos, snap.position)) << "/xdmf/position" << t;
  EXPECT_TRUE(same_bytes(vel, snap.velocity)) << "/xdmf/velocity" << t;
  EXPECT_TRUE(same_bytes(ang, snap.angular_velocity)) << "/xdmf/angular_velocity" << t;
  EXPECT_TRUE(same_bytes(spe, snap.species)) << "/xdmf/species" << t;
  EXPECT_TRUE(same_bytes(rad, snap.radius)) << "/xdmf/radius_0";
  EXPECT_TRUE(same_bytes(ids, snap.id)) << "/xdmf/id_0";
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
  if (!root()) return;
  check_round_trip(path_, n_total, 3);
  check_views(path_, n_total, 2);
}

TEST_F(H5md, NoParticlesAtAll) {
  write_snapshots(path_, 0, 2);
  if (!root()) return;
  check_round_trip(path_, 0, 2);
  check_views(path_, 0, 0);  // views of shape (0, 3) and (0)
  check_views(path_, 0, 1);
}

// The views of the first and the last snapshot (and those between) are virtual datasets
// with the bits of the H5MD rows; there is no view of a snapshot not written.
TEST_F(H5md, ViewsHoldTheH5mdRowsBitForBit) {
  const int n_snap = 4;
  write_snapshots(path_, 1000, n_snap);
  if (!root()) return;
  check_round_trip(path_, 1000, n_snap);
  for (int s = 0; s < n_snap; ++s) check_views(path_, 1000, s);
  EXPECT_TRUE(
      read_view(path_, "/xdmf/position_" + std::to_string(n_snap), H5T_NATIVE_DOUBLE).dims.empty());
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
  EXPECT_EQ(count_of(text, "<Attribute "), 18u);  // 6 per snapshot
  // Plain HDF DataItems naming the views (no HyperSlab: ParaView's Xdmf3 readers skip those).
  EXPECT_EQ(count_of(text, "HyperSlab"), 0u);
  EXPECT_EQ(count_of(text, "<DataItem "), 24u);  // 7 elements and the topology, 3 snapshots
  EXPECT_EQ(count_of(text, "Format=\"HDF\">particles.h5:/xdmf/"), 21u);
  EXPECT_EQ(count_of(text, "Format=\"HDF\">particles.h5:/particles/all/mass<"), 3u);
  const std::string f8 = "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">";
  const std::string i8 = "\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">";
  const std::string c1 = "\" NumberType=\"Char\" Precision=\"1\" Format=\"HDF\">";
  const std::string v = "particles.h5:/xdmf/";
  for (const std::string t : {"0", "2"}) {
    const std::string end = "_" + t + "<";
    EXPECT_EQ(count_of(text, "Dimensions=\"50 3" + f8 + v + "position" + end), 1u) << t;
    EXPECT_EQ(count_of(text, "Dimensions=\"50 3" + f8 + v + "velocity" + end), 1u) << t;
    EXPECT_EQ(count_of(text, "Dimensions=\"50 3" + f8 + v + "angular_velocity" + end), 1u) << t;
    EXPECT_EQ(count_of(text, "Dimensions=\"50" + c1 + v + "species" + end), 1u) << t;
  }
  // The constant elements' one view in every snapshot; the id twice (the attribute and the
  // connectivity of the Polyvertex topology).
  EXPECT_EQ(count_of(text, "Dimensions=\"50" + f8 + v + "radius_0<"), 3u);
  EXPECT_EQ(count_of(text, "Dimensions=\"50" + i8 + v + "id_0<"), 6u);
  EXPECT_EQ(count_of(text, v + "radius_1<"), 0u);
  EXPECT_NE(text.find("<Time Value=\"" + sbdem::shortest(time_of(2)) + "\"/>"), std::string::npos);
}

// The XML parses and its DataItems name the views of snapshots 0, 1, 2; h5py sees the H5MD
// shapes, and the views as virtual datasets equal to the H5MD rows.
const char* kPythonCheck = R"PY(
import sys, xml.etree.ElementTree as ET
d, n, t = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
root = ET.parse(d + "/particles.xdmf").getroot()
grids = root.find("Domain").find("Grid").findall("Grid")
assert len(grids) == t, len(grids)
for k, g in enumerate(grids):
    item = g.find("Geometry").find("DataItem")
    assert item.text == "particles.h5:/xdmf/position_%d" % k, item.text
    assert item.get("Dimensions") == "%d 3" % n and item.get("Format") == "HDF", item.attrib
    topo = g.find("Topology")
    assert topo.get("TopologyType") == "Polyvertex" and topo.get("NumberOfElements") == str(n)
    assert topo.find("DataItem").text == "particles.h5:/xdmf/id_0", topo.find("DataItem")
    names = [a.get("Name") for a in g.findall("Attribute")]
    assert names == ["velocity", "angular_velocity", "species", "radius", "id", "mass"], names
    for a in g.findall("Attribute"):
        item = a.find("DataItem")
        name = a.get("Name")
        want = {"mass": "particles.h5:/particles/all/mass", "radius": "particles.h5:/xdmf/radius_0",
                "id": "particles.h5:/xdmf/id_0"}.get(name, "particles.h5:/xdmf/%s_%d" % (name, k))
        assert item.text == want, item.text
        assert list(item) == [], item  # a plain item, no HyperSlab children
try:
    import h5py, numpy
except ImportError:
    sys.exit(0)
with h5py.File(d + "/particles.h5", "r") as f:
    a = f["particles/all"]
    for name in ("position", "velocity", "angular_velocity"):
        assert a[name + "/value"].shape == (t, n, 3) and a[name + "/value"].dtype == "f8"
    assert a["species/value"].shape == (t, n) and a["species/value"].dtype == "i1"
    assert a["radius/value"].shape == (1, n) and a["radius/value"].dtype == "f8"
    assert a["id/value"].shape == (1, n) and a["id/value"].dtype == "i8"
    assert list(a["radius/step"][...]) == [5] and list(a["id/time"][...]) == list(a["radius/time"][...])
    assert a["mass"].shape == (n,) and a["mass"].dtype == "f8" and a["mass"].attrs["unit"] == "kg"
    assert (a["id/value"][...] == numpy.arange(n)[None, :]).all()
    assert list(a["velocity/step"][...]) == [100 * s + 5 for s in range(t)]
    assert list(a["species/step"][...]) == [100 * s + 5 for s in range(t)]
    assert list(f["h5md"].attrs["version"]) == [1, 1]
    assert list(f["h5md/modules/units"].attrs["version"]) == [1, 0]
    assert f["h5md/modules/units"].attrs["system"] == b"SI"
    units = {"position": "m", "velocity": "m s-1", "angular_velocity": "rad s-1", "radius": "m"}
    for e, u in units.items():
        got = a[e + "/value"].attrs["unit"]
        assert isinstance(got, str) and got == u, (e, got)  # variable length: h5py gives str
    assert a["position/time"].attrs["unit"] == "s" and "unit" not in a["species/value"].attrs
    assert f["parameters/scene"][()].decode().startswith("[scene]")
    assert a["position/value"].maxshape[0] is None
    assert sorted(f["xdmf"]) == sorted(["radius_0", "id_0"] + ["%s_%d" % (e, k) for k in range(t) for e in
        ("position", "velocity", "angular_velocity", "species")])
    for k in (0, t - 1):
        for e in ("position", "velocity", "angular_velocity", "species"):
            v = f["xdmf/%s_%d" % (e, k)]
            assert v.is_virtual and v.dtype == a[e + "/value"].dtype, e
            assert v[...].tobytes() == a[e + "/value"][k].tobytes(), (e, k)
    for e in ("radius", "id"):
        assert f["xdmf/%s_0" % e][...].tobytes() == a[e + "/value"][0].tobytes(), e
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

// One series across a restart: a writer appending from step_of(2) keeps snapshots 0 and 1
// of a file of 4 (dropping the two a stopped run wrote after its checkpoint, and their
// views), and the snapshots it writes, on another ownership, follow them bit for bit.
TEST_F(H5md, AppendContinuesTheSeries) {
  write_snapshots(path_, 300, 4);
  std::string problem;
  if (root()) problem = sbdem::snapshot_append_problem(path_, 300);
  EXPECT_EQ(problem, "");
  {
    sbdem::SnapshotFileOptions opt;
    opt.append_from_step = step_of(2);
    sbdem::ParticleSnapshotWriter w(path_, MPI_COMM_WORLD, 300, opt);
    EXPECT_EQ(w.snapshots_written(), 2);
    for (int s = 2; s < 5; ++s)
      w.write(make_store(300, s + 1) /* other owners */, step_of(s), time_of(s));
    EXPECT_EQ(w.snapshots_written(), 5);
  }
  if (!root()) return;
  ASSERT_EQ(sbdem::count_snapshots(path_), 5);
  for (int s = 0; s < 2; ++s) EXPECT_EQ(mismatches(sbdem::read_snapshot(path_, s), s), "") << s;
  for (int s = 2; s < 5; ++s) {
    const ParticleSnapshot snap = sbdem::read_snapshot(path_, s);
    EXPECT_EQ(snap.step, step_of(s));
    EXPECT_EQ(mismatches(snap, s + 1), "") << s;
  }
  for (int s = 0; s < 5; ++s) check_views(path_, 300, s);
  const std::string text = read_text(dir_ + "/particles.xdmf");
  EXPECT_EQ(count_of(text, "GridType=\"Uniform\""), 5u);
  EXPECT_EQ(sbdem::read_h5md_info(path_).author, "sbdem tests");  // the file's metadata kept
}

TEST_F(H5md, AppendProblemsAreNamed) {
  write_snapshots(path_, 20, 1);
  if (!root()) return;
  EXPECT_EQ(sbdem::snapshot_append_problem(path_, 20), "");
  EXPECT_NE(sbdem::snapshot_append_problem(path_, 21).find("20 particles"), std::string::npos);
  EXPECT_NE(sbdem::snapshot_append_problem(dir_ + "/none.h5", 20), "");
  std::ofstream(dir_ + "/junk.h5") << "not hdf5";
  EXPECT_NE(sbdem::snapshot_append_problem(dir_ + "/junk.h5", 20), "");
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
