// The commands of the command line (SPEC section 7). Each returns the process exit
// code: 0 success, 2 bad input (nothing written), 1 run-time failure (with a diagnostic),
// 3 (run) stopped cleanly on request before the end: resumable with --restart.
#pragma once
#include <mpi.h>

#include <string>
#include <vector>

namespace sbdem {

// Exit status of a run stopped cleanly before its end (a stop signal or [output] wall_limit):
// everything is written, checkpoint.h5 continues it. Distinct from success so that a batch
// system or the sweep can tell "resumable" from "done" and from a failure.
constexpr int kExitStopped = 3;
constexpr int kExitStoppedAtStart = 4;  // stopped before anything could be continued

struct CommandOptions {
  std::string scene_path;
  std::vector<std::string> overrides;  // "section.key=value"
  std::string out_dir;                 // run: output directory ("" = out/<scene stem>)
  bool out_given = false;              // run: --out was given (an empty --out is bad input)
  std::string restart_path;            // run: checkpoint to continue from
  bool quiet = false;                  // run: no progress lines
  bool overwrite = false;              // run: replace a run already in the output directory
  bool new_window = false;             // run --restart: discard the checkpoint's averages
  std::vector<std::string> argv;       // the command line as given (recorded in run.json)
};

int run_command(MPI_Comm comm, const CommandOptions& opt);
int check_command(MPI_Comm comm, const CommandOptions& opt);
int info_command(MPI_Comm comm, const CommandOptions& opt);
// Prints docs/scene-keys.md (the scene schema as markdown) on rank 0, or with json the schema
// as JSON (io/scene_keys.hpp).
int keys_command(MPI_Comm comm, bool json);

}  // namespace sbdem
