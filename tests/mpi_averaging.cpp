// Toroidal averages do not depend on the decomposition, and a restart continues them.
// A small sheared bed (rotating outer wall and split bottom, a glued bottom layer that is
// partly static and partly rotating, friction on) runs on all ranks of MPI_COMM_WORLD, is
// sampled 20 times and written to fields.h5; rank 0 then runs the same bed alone on
// MPI_COMM_SELF and writes its own file. The engine is bitwise identical on any rank count, so
// the fields differ only by the order of the sums: every dataset must agree to 1e-12 of its
// largest magnitude (regression tolerance; NAME_stderr, NAME_stderr_time and NAME_stderr_space
// against the largest magnitude of NAME; the averager keeps 4 error sub-sectors),
// the valid flags and the integer attributes exactly.
// Restart: a second averager takes the first 10 samples, hands its checkpoint arrays to a
// third one (restore), which takes the last 10; its file must match the uninterrupted one to
// the same tolerance (bitwise on one rank, where the sums are added in the same order).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "sbdem/averaging/toroidal.hpp"
#include "sbdem/io/fields_h5.hpp"
#include "support/beds.hpp"

namespace {

using namespace sbdem;
using sbdem::testing::BedSpec;

constexpr double kOmega = 5.0;      // rad/s
constexpr double kRSplit = 0.0175;  // m

BedSpec bed() {
  BedSpec b;
  b.r_inner_m = 0.010;
  b.r_outer_m = 0.025;
  b.sector_degrees = 90.0;
  b.layers = 4;
  b.friction = 0.3;
  b.g_m_s2 = 20.0;
  return b;
}

// The lattice with its bottom layer glued: rotating beyond the split, static inside it.
ParticleStore glued_bed(const BedSpec& b) {
  ParticleStore ps = sbdem::testing::lattice_bed(b);
  for (std::size_t k = 0; k < ps.size(); ++k) {
    if (ps.position[k].z > 2.2 * b.a_max_m) continue;
    const bool outer = std::hypot(ps.position[k].x, ps.position[k].y) > kRSplit;
    ps.motion[k] = static_cast<std::uint8_t>(outer ? Motion::rotating : Motion::fixed);
  }
  return ps;
}

std::vector<Wall> walls(const BedSpec& b) {
  return {CylinderWall{b.r_inner_m, false, 0.0}, CylinderWall{b.r_outer_m, true, kOmega},
          SplitBottomWall{0.0, kRSplit, kOmega}};
}

AveragerConfig averaging(const BedSpec& b) {
  AveragerConfig a;
  a.r_inner_m = b.r_inner_m, a.r_outer_m = b.r_outer_m, a.z_top_m = 0.012;
  a.dr_m = 3e-3, a.dz_m = 3e-3, a.sector_degrees = b.sector_degrees;
  a.diameter_mean_m = b.a_min_m + b.a_max_m, a.density_kg_m3 = b.density_kg_m3;
  a.stiffness_N_m = b.stiffness_N_m;
  // Three free layers have no bulk a diameter away from both the glued bottom and the
  // surface; this test compares rank counts and restarts, so a thin margin keeps bins valid.
  a.wall_margin_m = 0.25 * a.diameter_mean_m;
  a.min_bulk_fraction = 0.5;
  a.error_subsectors = 4;  // the spatial error's sums too (subsectors.hpp)
  return a;
}

const std::vector<std::pair<std::string, std::string>> kStrings = {
    {"scene", "[scene]\nkind = \"test\"\n"}, {"sbdem_version", "test"}};
const std::vector<std::pair<std::string, double>> kNumbers = {{"dt_s", 1e-5}};

// Runs the bed on comm: the full averager writes full_path, the restarted pair restart_path.
void run_and_write(MPI_Comm comm, const std::string& full_path, const std::string& restart_path) {
  const BedSpec b = bed();
  Simulation sim(comm, sbdem::testing::bed_config(b), glued_bed(b), walls(b));
  sim.start_drive(kOmega);
  sim.run_steps(1500);
  ToroidalAverager full(averaging(b)), first(averaging(b)), second(averaging(b));
  full.set_walls(sim, comm);
  first.set_walls(sim, comm);
  for (int s = 0; s < 20; ++s) {
    sim.run_steps(25);
    full.sample(sim, comm);
    if (s < 10) first.sample(sim, comm);
    if (s == 9) second.restore(first.checkpoint_arrays(comm), comm);
    if (s >= 10) second.sample(sim, comm);
  }
  full.write(full_path, comm, kStrings, kNumbers);
  second.write(restart_path, comm, kStrings, kNumbers);
}

double max_abs(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::fabs(x));
  return m;
}

// The integer attributes but the checksum (a CRC of the data, which differ in round-off).
std::vector<std::pair<std::string, std::int64_t>> counts_of(const FieldsFile& f) {
  std::vector<std::pair<std::string, std::int64_t>> out;
  for (const auto& a : f.integer_attrs)
    if (a.first != "checksum_crc32") out.push_back(a);
  return out;
}

// Largest |a - b| of each dataset over its scale; fails beyond tol. Returns the worst ratio.
double compare(const FieldsFile& ref, const FieldsFile& got, double tol, const char* label) {
  EXPECT_EQ(ref.valid, got.valid) << label;
  EXPECT_EQ(counts_of(ref), counts_of(got)) << label;
  EXPECT_EQ(ref.fields.size(), got.fields.size()) << label;
  double worst = 0.0;
  for (const FieldDataset& r : ref.fields) {
    const FieldDataset* g = got.find(r.name);
    if (g == nullptr || g->shape != r.shape) {
      ADD_FAILURE() << label << ": " << r.name << " missing or of another shape";
      continue;
    }
    double scale = max_abs(r.values);
    if (const std::size_t at = r.name.find("_stderr"); at != std::string::npos)
      scale = std::max(scale, max_abs(ref.find(r.name.substr(0, at))->values));
    for (std::size_t e = 0; e < r.values.size(); ++e) {
      if (std::isnan(r.values[e]) && std::isnan(g->values[e])) continue;  // flagged errors
      const double d = std::fabs(r.values[e] - g->values[e]);
      if (d == 0.0) continue;
      worst = std::max(worst, d / scale);
      EXPECT_LE(d, tol * scale) << label << ": " << r.name << " element " << e << ": "
                                << r.values[e] << " vs " << g->values[e];
    }
  }
  return worst;
}

TEST(MpiAveraging, FieldsDoNotDependOnRanksAndRestartsContinueThem) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  run_and_write(MPI_COMM_WORLD, "fields.h5", "fields_restart.h5");
  if (rank != 0) return;
  run_and_write(MPI_COMM_SELF, "fields_serial.h5", "fields_serial_restart.h5");
  const FieldsFile parallel = read_fields_h5("fields.h5");
  const FieldsFile serial = read_fields_h5("fields_serial.h5");
  const FieldsFile restarted = read_fields_h5("fields_restart.h5");
  int n_valid = 0;
  for (std::uint8_t v : serial.valid) n_valid += v;
  EXPECT_GT(n_valid, 3);
  const double ranks_worst = compare(serial, parallel, 1e-12, "ranks");
  const double restart_worst = compare(parallel, restarted, 1e-12, "restart");
  if (size == 1) {
    EXPECT_EQ(restart_worst, 0.0) << "one rank: a restart adds the same sums in the same order";
  }
  double gd = 0.0;
  for (double x : serial.find("gammadot")->values) gd = std::max(gd, x);
  std::printf(
      "%d ranks: %d valid bins, max gammadot %.3f 1/s; worst scaled difference vs one rank %.2e, "
      "restart vs uninterrupted %.2e\n",
      size, n_valid, gd, ranks_worst, restart_worst);
}

}  // namespace
