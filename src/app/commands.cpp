// run, check and info: prolog (scene, parameters, initial state), loop (steps with progress
// and snapshots), epilog (final snapshot, run.json). Bad input is caught before anything is
// written; a run-time failure on any rank aborts the whole job with its diagnostic.
#include "sbdem/app/commands.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "sbdem/app/report.hpp"
#include "sbdem/app/setup.hpp"
#include "sbdem/io/h5md.hpp"
#include "sbdem/io/json.hpp"
#include "sbdem/io/scene.hpp"

namespace sbdem {

namespace fs = std::filesystem;

namespace {

int rank_of(MPI_Comm comm) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}

struct Prepared {
  Scene scene;
  DerivedParameters derived;
};

// Parse and derive; prints the error (rank 0) and returns nullopt on bad input.
std::optional<Prepared> prepare(MPI_Comm comm, const CommandOptions& opt) {
  try {
    Prepared p;
    p.scene = read_scene_file(opt.scene_path, opt.overrides);
    p.derived = derive_parameters(p.scene);
    if (rank_of(comm) == 0)
      for (const auto& w : p.scene.warnings) std::fprintf(stderr, "sbdem: warning: %s\n", w.c_str());
    return p;
  } catch (const InputError& e) {
    if (rank_of(comm) == 0) std::fprintf(stderr, "sbdem: error: %s\n", e.what());
    return std::nullopt;
  }
}

std::string default_out_dir(const std::string& scene_path) {
  return (fs::path("out") / fs::path(scene_path).stem()).string();
}

// The output directory must not hold an earlier run (nothing is overwritten).
void check_out_dir(const std::string& dir, const std::string& scene_path) {
  if (fs::exists(dir) && !fs::is_directory(dir))
    throw InputError(scene_path + ": --out " + dir + ": exists and is not a directory");
  if (fs::exists(fs::path(dir) / "run.json"))
    throw InputError(scene_path + ": --out " + dir +
                     ": already holds a run (run.json); choose another directory");
}

}  // namespace

int check_command(MPI_Comm comm, const CommandOptions& opt) {
  auto p = prepare(comm, opt);
  if (!p) return 2;
  if (rank_of(comm) == 0) std::printf("%s: ok\n", opt.scene_path.c_str());
  return 0;
}

int info_command(MPI_Comm comm, const CommandOptions& opt) {
  auto p = prepare(comm, opt);
  if (!p) return 2;
  if (rank_of(comm) == 0) print_info(p->scene, p->derived, stdout);
  return 0;
}

int run_command(MPI_Comm comm, const CommandOptions& opt) {
  auto p = prepare(comm, opt);
  if (!p) return 2;
  const std::string out_dir = opt.out_dir.empty() ? default_out_dir(opt.scene_path) : opt.out_dir;
  try {
    check_out_dir(out_dir, opt.scene_path);
  } catch (const InputError& e) {
    if (rank_of(comm) == 0) std::fprintf(stderr, "sbdem: error: %s\n", e.what());
    return 2;
  }
  try {
    RunContext ctx{comm, p->scene, p->derived, out_dir, opt.quiet};
    run_scene(ctx);
  } catch (const InputError& e) {
    const std::string msg = e.what();
    const std::string& file = p->scene.source_path;
    const std::string named = msg.rfind(file, 0) == 0 ? msg : file + ": " + msg;
    if (rank_of(comm) == 0) std::fprintf(stderr, "sbdem: error: %s\n", named.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sbdem: run-time failure on rank %d: %s\n", rank_of(comm), e.what());
    std::fflush(stderr);
    MPI_Abort(comm, 1);
    return 1;
  }
  return 0;
}

}  // namespace sbdem
