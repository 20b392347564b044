// run, check and info: prolog (scene, parameters, initial state), loop (steps with progress
// and snapshots), epilog (final snapshot, run.json). Bad input is caught before anything is
// written; a run-time failure on any rank aborts the whole job with its diagnostic.
// run --restart FILE reads the checkpoint on every rank (all ranks agree on any error) and
// checks it continues this scene; the output directory may then already hold the run. A
// split_bottom scene with [preparation] packing reads that packing the same way (relative
// paths are taken from the current directory). A bad file is bad input: exit 2.
#include "sbdem/app/commands.hpp"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>

#include "sbdem/app/provenance.hpp"
#include "sbdem/app/report.hpp"
#include "sbdem/app/setup.hpp"
#include "sbdem/app/signals.hpp"
#include "sbdem/io/checkpoint.hpp"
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
    int ranks = 1;
    MPI_Comm_size(comm, &ranks);
    check_memory(p.scene, p.derived, ranks);
    check_decomposition(p.scene, p.derived, ranks);
    if (rank_of(comm) == 0) {
      for (const auto& w : p.scene.warnings) std::fprintf(stderr, "sbdem: warning: %s\n", w.c_str());
      for (const auto& w : p.derived.warnings) std::fprintf(stderr, "sbdem: warning: %s\n", w.c_str());
    }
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
void check_out_dir(const std::string& dir, const std::string& scene_path, bool overwrite) {
  if (fs::exists(dir) && !fs::is_directory(dir))
    throw InputError(scene_path + ": --out " + dir + ": exists and is not a directory");
  if (!overwrite && (fs::exists(fs::path(dir) / "run.json") || fs::exists(fs::path(dir) / "checkpoint.h5")))
    throw InputError(scene_path + ": --out " + dir +
                     ": already holds a run (run.json or checkpoint.h5); choose another directory, continue it "
                     "with --restart " + (fs::path(dir) / "checkpoint.h5").string() + ", or replace it with --overwrite");
}

// The output directory must be writable before any time is spent: make it and write a probe
// (rank 0; every rank learns the outcome). Nothing else is created on failure.
void check_writable(MPI_Comm comm, const std::string& dir, const std::string& scene_path) {
  std::string error;
  if (rank_of(comm) == 0) {
    std::error_code ec;
    const bool existed = fs::exists(dir);
    fs::create_directories(dir, ec);
    const fs::path probe = fs::path(dir) / ".sbdem_write_probe";
    std::FILE* f = ec ? nullptr : std::fopen(probe.c_str(), "wb");
    if (f == nullptr || std::fputs("probe\n", f) < 0 || std::fflush(f) != 0)
      error = scene_path + ": --out " + dir + ": cannot write there (" +
              (ec ? ec.message() : std::string(std::strerror(errno))) + ")";
    if (f != nullptr) std::fclose(f);
    fs::remove(probe, ec);
    if (!error.empty() && !existed) fs::remove(dir, ec);
  }
  int length = static_cast<int>(error.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, comm);
  error.resize(static_cast<std::size_t>(length));
  MPI_Bcast(error.data(), length, MPI_CHAR, 0, comm);
  if (!error.empty()) throw InputError(error);
}

// Reads a checkpoint on every rank; any rank's failure is every rank's (the lowest failing
// rank's message is thrown everywhere as an InputError).
Checkpoint read_everywhere(MPI_Comm comm, const std::string& path) {
  Checkpoint c;
  std::string error;
  try {
    c = read_checkpoint(path);
  } catch (const std::exception& e) {
    error = e.what();
  }
  int size = 1;
  MPI_Comm_size(comm, &size);
  int failing = error.empty() ? size : rank_of(comm);
  MPI_Allreduce(MPI_IN_PLACE, &failing, 1, MPI_INT, MPI_MIN, comm);
  if (failing == size) return c;
  unsigned long long len = error.size();
  MPI_Bcast(&len, 1, MPI_UNSIGNED_LONG_LONG, failing, comm);
  error.resize(len);
  MPI_Bcast(error.data(), static_cast<int>(len), MPI_CHAR, failing, comm);
  throw InputError(error);
}

// The checkpoint of --restart and the packing of [preparation] packing, validated.
struct StartFiles {
  std::optional<Checkpoint> restart;
  std::optional<Checkpoint> packing;
};

StartFiles read_start_files(MPI_Comm comm, const CommandOptions& opt, const Scene& scene) {
  StartFiles f;
  if (!opt.restart_path.empty()) {
    try {
      f.restart = read_everywhere(comm, opt.restart_path);
    } catch (const InputError& e) {
      throw InputError(std::string("--restart: ") + e.what());
    }
    const std::string why = restart_mismatch(scene, *f.restart);
    if (!why.empty())
      throw InputError("--restart " + opt.restart_path + ": cannot continue " + scene.source_path +
                       ": " + why);
    return f;  // the packing (if any) was used when the run began
  }
  const std::string& packing = scene.preparation.packing;
  if (scene.kind != SceneKind::split_bottom || packing.empty()) return f;
  try {
    f.packing = read_everywhere(comm, packing);
  } catch (const InputError& e) {
    throw InputError(scene.source_path + ": preparation.packing: " + e.what());
  }
  const std::string why = packing_mismatch(scene, *f.packing);
  if (!why.empty())
    throw InputError(scene.source_path + ": preparation.packing: " + packing + ": " + why);
  return f;
}

}  // namespace

int check_command(MPI_Comm comm, const CommandOptions& opt) {
  auto p = prepare(comm, opt);
  if (!p) return 2;
  try {
    read_start_files(comm, CommandOptions{}, p->scene);  // the prepared packing, if named
  } catch (const InputError& e) {
    if (rank_of(comm) == 0) std::fprintf(stderr, "sbdem: error: %s\n", e.what());
    return 2;
  }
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
  install_stop_handlers();  // a stop request during set-up stops at the first step
  auto p = prepare(comm, opt);
  if (!p) return 2;
  std::string out_dir = opt.out_dir.empty() ? default_out_dir(opt.scene_path) : opt.out_dir;
  if (opt.out_dir.empty() && !opt.restart_path.empty())  // continue where the checkpoint is
    out_dir = fs::path(opt.restart_path).parent_path().empty()
                  ? std::string(".")
                  : fs::path(opt.restart_path).parent_path().string();
  StartFiles start;
  try {
    if (opt.restart_path.empty())
      check_out_dir(out_dir, opt.scene_path, opt.overwrite);
    else if (fs::exists(out_dir) && !fs::is_directory(out_dir))
      throw InputError(opt.scene_path + ": --out " + out_dir + ": exists and is not a directory");
    start = read_start_files(comm, opt, p->scene);
    check_writable(comm, out_dir, opt.scene_path);
  } catch (const InputError& e) {
    if (rank_of(comm) == 0) std::fprintf(stderr, "sbdem: error: %s\n", e.what());
    return 2;
  }
  const RunProvenance provenance = gather_provenance(comm, opt.argv, opt.overrides);
  try {
    RunContext ctx{comm,
                   p->scene,
                   p->derived,
                   out_dir,
                   opt.quiet,
                   start.restart ? &*start.restart : nullptr,
                   start.packing ? &*start.packing : nullptr};
    ctx.provenance = &provenance;
    run_scene(ctx);
  } catch (const RunStopped& e) {
    if (rank_of(comm) == 0) std::printf("sbdem: %s\n", e.what());
    std::fflush(stdout);
    return kExitStopped;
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
