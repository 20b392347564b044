// checkpoint.h5 on one rank: a bit-exact round trip of every particle state field (random
// bit patterns, NaN payloads and signed zeros included), the springs (repeated keys merged),
// the run header and the named arrays; and the reader's refusals: missing, truncated,
// corrupted (checksum) and foreign files each give a std::runtime_error naming the file.
// Tolerance: none, everything is compared byte for byte.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "sbdem/io/checkpoint.hpp"
#include "sbdem/io/h5md.hpp"

namespace sbdem {
namespace {

namespace fs = std::filesystem;

template <class T>
void fill_random(std::vector<T>& v, std::mt19937_64& rng) {
  for (T& x : v) {
    unsigned char bytes[sizeof(T)];
    for (unsigned char& b : bytes) b = static_cast<unsigned char>(rng());
    std::memcpy(&x, bytes, sizeof(T));
  }
}

// n particles with random bits in every state field, ids 0..n-1 in shuffled order.
ParticleStore random_store(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  ParticleStore ps;
  ps.resize(n);
  ps.n_owned = n;
#define FILL_FIELD(type, name, doc) fill_random(ps.name, rng);
  SBDEM_PARTICLE_STATE_FIELDS(FILL_FIELD)
#undef FILL_FIELD
  std::vector<std::size_t> perm(n);
  for (std::size_t k = 0; k < n; ++k) perm[k] = k;
  std::shuffle(perm.begin(), perm.end(), rng);
  for (std::size_t k = 0; k < n; ++k) ps.id[k] = static_cast<std::int64_t>(perm[k]);
  ps.position[0] = {-0.0, std::numeric_limits<double>::quiet_NaN(), 5e-324};  // odd bits
  return ps;
}

// The entry of ps with id gid.
std::size_t index_of(const ParticleStore& ps, std::int64_t gid) {
  for (std::size_t k = 0; k < ps.size(); ++k)
    if (ps.id[k] == gid) return k;
  return ps.size();
}

template <class T>
bool same_bytes(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

ContactHistory some_springs(std::int64_t n) {
  ContactHistory s;
  for (std::int64_t lo = 0; lo + 2 < n; lo += 3) {
    s.pairs.keys.push_back({lo, lo + 2, static_cast<std::int8_t>(lo % 3 - 1)});
    s.pairs.springs.push_back({1e-6 * static_cast<double>(lo), -2e-7, std::ldexp(1.0, -1074)});
  }
  // A repeated key (as two ranks would both hold it) with the same bits.
  s.pairs.keys.insert(s.pairs.keys.begin() + 1, s.pairs.keys[1]);
  s.pairs.springs.insert(s.pairs.springs.begin() + 1, s.pairs.springs[1]);
  s.walls.resize(3);
  s.walls[0].ids = {1, 4, 9};
  s.walls[0].springs = {{1, 2, 3}, {-0.0, 0, 1e-300}, {4, 5, 6}};
  s.walls[2].ids = {n - 1};
  s.walls[2].springs = {{7, 8, 9}};
  return s;
}

CheckpointInfo some_info() {
  CheckpointInfo i;
  i.phase = "shear";
  i.step = 123456789012LL;
  i.time_s = 0.1 + 0.2;
  i.phase_start_step = 4041;
  i.drive_omega_rad_s = 0.62831853071795862;
  i.drive_start_time_s = 0.060005906364492267;
  i.friction = true;
  i.scene_file = "/some/scene.toml";
  i.scene_text = "[scene]\nkind = \"split_bottom\"\n# " + std::string(100000, 'x') + "\n";
  return i;
}

const NamedArrays kProtocol = {{"settle_fall_s", {0.0123}}, {"energy_initial", {1, 2, 3, 4}}};
const NamedArrays kExtra = {{"zeta", {3.0, -0.0}}, {"alpha", {}}, {"mid", {1e308, 2, 3}}};

std::string write_sample(const std::string& name, std::size_t n = 57) {
  const ParticleStore ps = random_store(n, 11);
  write_checkpoint(name, MPI_COMM_WORLD, some_info(), ps, static_cast<std::int64_t>(n),
                   some_springs(static_cast<std::int64_t>(n)), kProtocol, kExtra);
  return name;
}

// The message of the runtime_error read_checkpoint(path) throws ("" if none).
std::string read_error(const std::string& path) {
  try {
    read_checkpoint(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(Checkpoint, RoundTripIsBitForBit) {
  const std::size_t n = 57;
  const ParticleStore ps = random_store(n, 11);
  const ContactHistory springs = some_springs(static_cast<std::int64_t>(n));
  const std::string path = "roundtrip.h5";
  write_checkpoint(path, MPI_COMM_WORLD, some_info(), ps, static_cast<std::int64_t>(n), springs,
                   kProtocol, kExtra);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const Checkpoint c = read_checkpoint(path);
  ASSERT_EQ(c.particles.size(), n);
  EXPECT_EQ(c.particles.n_owned, n);
  for (std::size_t row = 0; row < n; ++row) {
    const std::size_t k = index_of(ps, static_cast<std::int64_t>(row));
#define CHECK_FIELD(type, name, doc) \
  EXPECT_TRUE(same_bytes(c.particles.name[row], ps.name[k])) << #name << " of id " << row;
    SBDEM_PARTICLE_STATE_FIELDS(CHECK_FIELD)
#undef CHECK_FIELD
  }
  // Springs: the repeated key appears once, everything else as given, bits kept.
  SpringArchive want = springs.pairs;
  want.keys.erase(want.keys.begin() + 1);
  want.springs.erase(want.springs.begin() + 1);
  ASSERT_EQ(c.springs.pairs.keys, want.keys);
  for (std::size_t e = 0; e < want.springs.size(); ++e)
    EXPECT_TRUE(same_bytes(c.springs.pairs.springs[e], want.springs[e]));
  ASSERT_EQ(c.springs.walls.size(), 3u);
  for (std::size_t w = 0; w < 3; ++w) {
    EXPECT_EQ(c.springs.walls[w].ids, springs.walls[w].ids);
    for (std::size_t e = 0; e < springs.walls[w].ids.size(); ++e)
      EXPECT_TRUE(same_bytes(c.springs.walls[w].springs[e], springs.walls[w].springs[e]));
  }
  const CheckpointInfo i = some_info();
  EXPECT_EQ(c.info.phase, i.phase);
  EXPECT_EQ(c.info.step, i.step);
  EXPECT_TRUE(same_bytes(c.info.time_s, i.time_s));
  EXPECT_EQ(c.info.phase_start_step, i.phase_start_step);
  EXPECT_TRUE(same_bytes(c.info.drive_omega_rad_s, i.drive_omega_rad_s));
  EXPECT_TRUE(same_bytes(c.info.drive_start_time_s, i.drive_start_time_s));
  EXPECT_EQ(c.info.friction, i.friction);
  EXPECT_EQ(c.info.scene_file, i.scene_file);
  EXPECT_EQ(c.info.scene_text, i.scene_text);
  EXPECT_EQ(c.info.sbdem_version, SBDEM_VERSION);
  EXPECT_EQ(c.protocol, kProtocol);
  ASSERT_EQ(c.extra.size(), kExtra.size());  // order kept, not sorted by name
  for (std::size_t a = 0; a < kExtra.size(); ++a) {
    EXPECT_EQ(c.extra[a].first, kExtra[a].first);
    ASSERT_EQ(c.extra[a].second.size(), kExtra[a].second.size());
    for (std::size_t e = 0; e < kExtra[a].second.size(); ++e)
      EXPECT_TRUE(same_bytes(c.extra[a].second[e], kExtra[a].second[e]));
  }
  ASSERT_NE(find_array(c.extra, "mid"), nullptr);
  EXPECT_EQ(find_array(c.extra, "nope"), nullptr);
  EXPECT_EQ(c.checksums.file, checkpoint_checksums(c).file);
  EXPECT_EQ(c.checksums.state, checkpoint_checksums(c).state);
}

TEST(Checkpoint, RewritingReplacesTheFile) {
  write_sample("rewrite.h5", 20);
  write_sample("rewrite.h5", 31);
  EXPECT_EQ(read_checkpoint("rewrite.h5").particles.size(), 31u);
  EXPECT_FALSE(fs::exists("rewrite.h5.tmp"));
}

TEST(Checkpoint, EmptySpringsAndNoWalls) {
  ParticleStore ps = random_store(5, 2);
  write_checkpoint("bare.h5", MPI_COMM_WORLD, some_info(), ps, 5, {}, {}, {});
  const Checkpoint c = read_checkpoint("bare.h5");
  EXPECT_EQ(c.particles.size(), 5u);
  EXPECT_TRUE(c.springs.pairs.keys.empty());
  EXPECT_TRUE(c.springs.walls.empty());
  EXPECT_TRUE(c.extra.empty());
}

TEST(Checkpoint, MissingFileIsNamed) {
  const std::string msg = read_error("does_not_exist.h5");
  EXPECT_NE(msg.find("does_not_exist.h5"), std::string::npos) << msg;
}

TEST(Checkpoint, TruncatedFileIsReportedNotCrashedOn) {
  const std::string full = write_sample("full.h5");
  const auto size = fs::file_size(full);
  for (const auto keep : {std::uintmax_t{0}, std::uintmax_t{100}, size / 3, size / 2, size - 8}) {
    const std::string cut = "cut.h5";
    fs::copy_file(full, cut, fs::copy_options::overwrite_existing);
    fs::resize_file(cut, keep);
    const std::string msg = read_error(cut);
    EXPECT_NE(msg.find("cut.h5"), std::string::npos) << "kept " << keep << " bytes: " << msg;
  }
}

TEST(Checkpoint, CorruptedDataFailsTheChecksum) {
  const std::size_t n = 57;
  ParticleStore ps = random_store(n, 11);
  const std::size_t k = index_of(ps, 7);
  ps.velocity[k] = {1.2345678901234567, 0.0, 0.0};  // a pattern to find in the file
  write_checkpoint("corrupt.h5", MPI_COMM_WORLD, some_info(), ps, static_cast<std::int64_t>(n),
                   some_springs(static_cast<std::int64_t>(n)), kProtocol, kExtra);
  std::string bytes;
  {
    std::ifstream in("corrupt.h5", std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const double pattern = 1.2345678901234567;
  const std::size_t at = bytes.find(std::string(reinterpret_cast<const char*>(&pattern), 8));
  ASSERT_NE(at, std::string::npos);
  bytes[at] = static_cast<char>(bytes[at] ^ 1);  // one bit of velocity[7].x
  {
    std::ofstream out("corrupt.h5", std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  const std::string msg = read_error("corrupt.h5");
  EXPECT_NE(msg.find("corrupt.h5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("checksum"), std::string::npos) << msg;
}

TEST(Checkpoint, ForeignHdf5FileIsRefused) {
  {
    ParticleSnapshotWriter w("snapshots.h5", MPI_COMM_WORLD, 3);
    ParticleStore ps;
    for (int i = 0; i < 3; ++i) ps.push_back(i, {}, {}, {}, 1.0, 1.0, Motion::free);
    w.write(ps, 0, 0.0);
  }
  const std::string msg = read_error("snapshots.h5");
  EXPECT_NE(msg.find("snapshots.h5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not an sbdem checkpoint"), std::string::npos) << msg;
}

TEST(Checkpoint, BadOwnershipOrSpringsWriteNothing) {
  ParticleStore ps = random_store(10, 4);
  ps.id[3] = ps.id[4];  // one id twice, another missing
  EXPECT_THROW(write_checkpoint("bad_ids.h5", MPI_COMM_WORLD, some_info(), ps, 10, {}, {}, {}),
               std::runtime_error);
  EXPECT_FALSE(fs::exists("bad_ids.h5"));
  EXPECT_FALSE(fs::exists("bad_ids.h5.tmp"));
  ContactHistory s = some_springs(10);
  s.pairs.springs[1].x += 1.0;  // the repeated key now carries two different springs
  EXPECT_THROW(write_checkpoint("bad_springs.h5", MPI_COMM_WORLD, some_info(), random_store(10, 4),
                                10, s, {}, {}),
               std::runtime_error);
  EXPECT_FALSE(fs::exists("bad_springs.h5"));
}

}  // namespace
}  // namespace sbdem
