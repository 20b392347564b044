// What the fuzz target derives from a parsed scene without MPI: model/'s derived parameters
// (contact parameters, time step, step count, the fill plan's checks).
#include "sbdem/model/derived.hpp"

namespace sbdem {
double derive_for_fuzz(const Scene& s) {
  return derive_parameters(s).dt_s;
}
}  // namespace sbdem
