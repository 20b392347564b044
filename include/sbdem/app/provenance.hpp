// Where a run comes from, echoed into run.json, particles.h5 (/parameters) and `sbdem
// --version`: the build (version, git describe taken at build time, compiler, MPI and HDF5
// libraries), the invocation (command line, hosts, Slurm job, ISO start and end times) and the
// scene as run.
#pragma once
#include <mpi.h>

#include <string>
#include <vector>

#include "sbdem/io/json.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

// Written at build time by cmake/build_info.cmake (build/generated/build_info.cpp).
extern const char* const kBuildVersion;      // project version, "0.1.0"
extern const char* const kBuildGitDescribe;  // git describe --tags --always --dirty, or "unknown"
extern const char* const kBuildCompiler;     // "GNU 12.2.0"
extern const char* const kBuildType;         // CMAKE_BUILD_TYPE
extern const char* const kBuildFlags;        // sbdem's own compile options

// The first line of MPI_Get_library_version ("Open MPI v4.1.4, ...").
std::string mpi_library_version();
// `sbdem --version`: version and git describe, compiler and build type, MPI and HDF5.
std::string version_text();
// run.json "build": the same as an object.
Json build_json();

// The invocation of this process, gathered once at start-up (collective: the hosts).
struct RunProvenance {
  std::vector<std::string> command_line;  // argv as given
  std::string host;                       // rank 0's host name
  std::vector<std::string> hosts;         // every rank's host, distinct, in rank order
  std::string started;                    // ISO 8601 local time with offset, rank 0's clock
  std::vector<std::string> overrides;     // the --set arguments, "section.key=value"
};
// Collective over comm.
RunProvenance gather_provenance(MPI_Comm comm, const std::vector<std::string>& argv,
                                const std::vector<std::string>& overrides);
// Now, as ISO 8601 local time with the UTC offset: "2024-05-02T14:03:11+02:00".
std::string iso_time_now();
// run.json "invocation" (command line, host(s), Slurm job from the environment, start; the
// end time is given by the caller as it is written last).
Json invocation_json(const RunProvenance& p, const std::string& finished);
// The Slurm job of this process from SLURM_* variables (null when not under Slurm).
Json slurm_json();
// Author of the outputs: [output] author, else $USER, else the login name of this user.
std::string run_author(const Scene& scene);

}  // namespace sbdem
