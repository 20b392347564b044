// validation/error_coverage (issue 26): fields.h5 derived again from a run's final
// checkpoint.h5 (its averaging block sums) with the error estimate of the library it is
// linked against, so that one set of runs gives the figures of two estimators; optionally
// from the first MAX_SAMPLES samples of the window only, and with the per-block series of
// mu, p, nu, gammadot and valid of every bin written to SERIES_OUT (float64, per block: the
// five fields one after the other, each nr x nz). Not built by CMake; see README.md here.
//   refields SCENE CHECKPOINT OUT_FIELDS [MAX_SAMPLES] [SERIES_OUT]
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "sbdem/averaging/toroidal.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/io/fields_h5.hpp"
#include "sbdem/io/scene_file.hpp"
#include "sbdem/model/derived.hpp"
using namespace sbdem;

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  if (argc < 4) {
    std::fprintf(stderr, "usage\n");
    return 2;
  }
  Scene s = read_scene_file(argv[1], {});
  DerivedParameters d = derive_parameters(s);
  Checkpoint ck = read_checkpoint(argv[2]);
  const AveragingSpec& a = s.averaging;
  AveragerConfig c;
  c.r_inner_m = s.geometry.r_inner_m;
  c.r_outer_m = s.geometry.r_outer_m;
  c.sector_degrees = s.geometry.sector_degrees;
  c.dr_m = a.dr_m, c.dz_m = a.dz_m;
  c.z_top_m = 1.0;
  c.diameter_mean_m = 2.0 * d.radius_mean_m;
  c.density_kg_m3 = s.material.density_kg_m3;
  c.stiffness_N_m = s.material.stiffness_N_m;
  c.min_bulk_fraction = a.min_bulk_fraction;
  c.wall_margin_m = a.wall_margin_m.value_or(0.0);
  ToroidalAverager::Arrays arr = ck.extra;
  std::vector<double>*state = nullptr, *blocks = nullptr, *counts = nullptr;
  for (auto& [n, v] : arr) {
    if (n == "averaging_state") state = &v;
    if (n == "averaging_block_sums") blocks = &v;
    if (n == "averaging_block_counts") counts = &v;
  }
  const std::size_t bs = blocks->size() / counts->size();
  long maxs = argc > 4 ? std::atol(argv[4]) : 0;
  if (maxs > 0) {
    double tot = 0;
    std::size_t nb = 0;
    while (nb < counts->size() && tot + (*counts)[nb] <= maxs) tot += (*counts)[nb++];
    double dtsamp = ((*state)[12] - (*state)[11]) / ((*state)[10] - 1.0);
    counts->resize(nb);
    blocks->resize(nb * bs);
    (*state)[12] = (*state)[11] + (tot - 1) * dtsamp;
    (*state)[10] = tot;
  }
  ToroidalAverager avg(c);
  avg.restore(arr, MPI_COMM_WORLD);
  FieldsFile f = avg.fields(MPI_COMM_WORLD, {}, {});
  write_fields_h5(argv[3], f);
  BandCentre bc = avg.band_centre(MPI_COMM_WORLD);
  std::printf("band bin %d mu %.4f +- %.4g p %.4g +- %.3g nu %.4f +- %.3g blocks %lld\n", bc.bin,
              bc.mu, bc.mu_stderr, bc.p_Pa, bc.p_stderr_Pa, bc.nu, bc.nu_stderr,
              (long long)bc.blocks);
  if (argc > 5) {  // per-block series
    std::ofstream out(argv[5], std::ios::binary);
    const std::size_t n = counts->size();
    const std::vector<double> open = f.find("open_fraction")->values;
    FieldConstants fc{c.diameter_mean_m, c.density_kg_m3, c.stiffness_N_m, c.min_particles,
                      c.min_bulk_fraction};
    std::printf("series: %zu blocks of %g samples, grid %zu x %zu\n", n, (*counts)[0], f.r.size(),
                f.z.size());
    for (std::size_t j = 0; j < n; ++j) {
      FieldValues g = derive_fields(avg.grid(), fc, blocks->data() + j * bs, open, (*counts)[j]);
      for (const std::vector<double>* v : {&g.mu, &g.p, &g.nu, &g.gammadot})
        out.write(reinterpret_cast<const char*>(v->data()), v->size() * 8);
      std::vector<double> v(g.valid.begin(), g.valid.end());
      out.write(reinterpret_cast<const char*>(v.data()), v.size() * 8);
    }
  }
  MPI_Finalize();
}
