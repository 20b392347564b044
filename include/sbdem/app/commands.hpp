// The commands of the command line (SPEC section 7). Each returns the process exit
// code: 0 success, 2 bad input (nothing written), 1 run-time failure (with a diagnostic).
#pragma once
#include <mpi.h>

#include <string>
#include <vector>

namespace sbdem {

struct CommandOptions {
  std::string scene_path;
  std::vector<std::string> overrides;  // "section.key=value"
  std::string out_dir;                 // run: output directory ("" = out/<scene stem>)
  bool out_given = false;              // run: --out was given (an empty --out is bad input)
  std::string restart_path;            // run: checkpoint to continue from
  bool quiet = false;                  // run: no progress lines
  bool overwrite = false;              // run: replace a run already in the output directory
};

int run_command(MPI_Comm comm, const CommandOptions& opt);
int check_command(MPI_Comm comm, const CommandOptions& opt);
int info_command(MPI_Comm comm, const CommandOptions& opt);
// Prints docs/scene-keys.md (the scene schema as markdown) on rank 0.
int keys_command(MPI_Comm comm);

}  // namespace sbdem
