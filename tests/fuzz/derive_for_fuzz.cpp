// The parts of app/setup that need no MPI, for the fuzz target: derived parameters.
#include "sbdem/protocol/setup.hpp"

namespace sbdem {
double derive_for_fuzz(const Scene& s) {
  return derive_parameters(s).dt_s;
}
}  // namespace sbdem
