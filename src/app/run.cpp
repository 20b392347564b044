// run_scene: the driver's prolog, loop and epilog, and what ends a run. A failure on one rank
// must end the whole job at once: it is reported and the job aborted here, before any
// destructor runs (closing HDF5 files is collective and would wait forever for the other
// ranks). Collective outcomes (bad input, a requested stop, the test interruption, a
// RunFailure of the guards or the settling) unwind normally on every rank; a RunFailure first
// writes run.json saying why (the caller exits 1).
#include "sbdem/app/run.hpp"

#include <cstdio>

#include "sbdem/app/driver.hpp"
#include "sbdem/core/log.hpp"
#include "sbdem/domain/collective.hpp"

namespace sbdem {

void run_scene(const RunContext& ctx) {
  Driver driver(ctx);
  try {
    driver.prolog();
    driver.loop();
    driver.epilog();
  } catch (const InputError&) {
    throw;
  } catch (const RunStopped&) {
    throw;
  } catch (const RunInterrupted&) {
    throw;
  } catch (const RunFailure& e) {  // collective: every rank writes what it can, then exit 1
    try {
      driver.fail(e.what());
    } catch (const std::exception& again) {
      tellf(stderr, "sbdem: run-time failure: %s; then, writing run.json: %s\n", e.what(),
            again.what());
      MPI_Abort(ctx.comm, 1);
    }
    throw;
  } catch (const std::exception& e) {
    tellf(stderr, "sbdem: run-time failure on rank %d: %s\n", rank_of(ctx.comm), e.what());
    std::fflush(stderr);
    MPI_Abort(ctx.comm, 1);
  }
}

}  // namespace sbdem
