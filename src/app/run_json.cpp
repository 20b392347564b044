// Cost and setup blocks of run.json (see the header).
#include "sbdem/app/run_json.hpp"

#include "sbdem/domain/collective.hpp"

namespace sbdem {

Json phase_seconds_json(MPI_Comm comm, const PartSeconds& mine, std::int64_t steps) {
  std::array<double, PartSeconds::kParts> seconds = mine.s;
  MPI_Allreduce(MPI_IN_PLACE, seconds.data(), PartSeconds::kParts, MPI_DOUBLE, MPI_MAX, comm);
  Json j = Json::object();
  for (int k = 0; k < PartSeconds::kParts; ++k) j[PartSeconds::kNames[k]] = seconds[k];
  j["steps"] = steps;
  j["note"] =
      "slowest rank per part; averaging includes the state guards after each step; output is "
      "the snapshots and checkpoints written while stepping; this process only on a restart";
  return j;
}

Json phase_seconds_over_ranks_json(MPI_Comm comm, const PartSeconds& mine) {
  std::array<double, PartSeconds::kParts> lo = mine.s, sum = lo, hi = lo;
  MPI_Allreduce(MPI_IN_PLACE, lo.data(), PartSeconds::kParts, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(MPI_IN_PLACE, sum.data(), PartSeconds::kParts, MPI_DOUBLE, MPI_SUM, comm);
  MPI_Allreduce(MPI_IN_PLACE, hi.data(), PartSeconds::kParts, MPI_DOUBLE, MPI_MAX, comm);
  const int ranks = size_of(comm);
  Json j = Json::object();
  for (int k = 0; k < PartSeconds::kParts; ++k)
    j[PartSeconds::kNames[k]] = {{"min", lo[k]}, {"avg", sum[k] / ranks}, {"max", hi[k]}};
  j["ranks"] = ranks;
  j["note"] = "wall seconds of each part: fastest rank, mean over ranks, slowest rank";
  return j;
}

Json grid_json(const AveragingSpec& a, const ToroidalGrid& g) {
  return Json{{"dr_requested_m", a.dr_m},
              {"dr_m", g.dr()},
              {"nr", g.nr},
              {"dz_requested_m", a.dz_m},
              {"dz_m", g.dz()},
              {"nz", g.nz},
              {"r_min_m", g.r_min_m},
              {"r_max_m", g.r_max_m},
              {"z_max_m", g.z_max_m},
              {"note",
               "dr and dz are rounded so that whole bins tile the radial extent and the bed "
               "height"}};
}

Json decomposition_json(MPI_Comm comm, const std::string& requested, DecompositionKind used) {
  return Json{
      {"requested", requested}, {"used", decomposition_name(used)}, {"ranks", size_of(comm)}};
}

}  // namespace sbdem
