// run, check, info and keys: prolog (scene, parameters, initial state), loop (steps with
// progress and snapshots), epilog (final snapshot, run.json). Bad input is caught before
// anything is written; a run-time failure on any rank aborts the whole job with its
// diagnostic, and a failure every rank sees (the state guards, an unsettled bed) ends the
// run with exit 1 after run.json says why (the last good checkpoint is kept).
// run --restart FILE reads the checkpoint on every rank (all ranks agree on any error) and
// checks it continues this scene; the output directory may then already hold the run. A
// split_bottom scene with [preparation] packing reads that packing the same way (relative
// paths are taken from the current directory): a prepared.h5, or a LAMMPS data file. A bad
// file is bad input: exit 2. The output directory is locked for the whole run.
#include "sbdem/app/commands.hpp"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "sbdem/app/guards.hpp"
#include "sbdem/app/out_dir.hpp"
#include "sbdem/app/packing_import.hpp"
#include "sbdem/app/provenance.hpp"
#include "sbdem/app/rate_probe.hpp"
#include "sbdem/app/report.hpp"
#include "sbdem/app/run.hpp"
#include "sbdem/app/run_log.hpp"
#include "sbdem/app/run_plan.hpp"
#include "sbdem/app/signals.hpp"
#include "sbdem/core/log.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/domain/collective.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/io/scene_file.hpp"
#include "sbdem/io/scene_keys.hpp"
#include "sbdem/protocol/compatibility.hpp"
#include "sbdem/scene/scene.hpp"
#include "sbdem/scene/schema.hpp"

namespace sbdem {

namespace fs = std::filesystem;

namespace {

void print_error(MPI_Comm comm, const std::string& msg) {
  // Messages may quote the input (a junk scene file): its control bytes are shown as \xNN.
  if (rank_of(comm) == 0) tellf(stderr, "sbdem: error: %s\n", printable(msg).c_str());
}

void print_warnings(MPI_Comm comm, const std::vector<std::string>& warnings) {
  if (rank_of(comm) != 0) return;
  for (const auto& w : warnings) tellf(stderr, "sbdem: warning: %s\n", printable(w).c_str());
}

struct Prepared {
  Scene scene;
  DerivedParameters derived;
};

// Parse and derive on every rank (the particle file too), agreeing on any error; prints the
// error (rank 0) and returns nullopt on bad input.
std::optional<Prepared> prepare(MPI_Comm comm, const CommandOptions& opt) {
  Prepared p;
  try {
    std::string error;
    try {
      p.scene = read_scene_file(opt.scene_path, opt.overrides);
      load_particle_file(p.scene);
      p.derived = derive_parameters(p.scene);
      int ranks = 1;
      MPI_Comm_size(comm, &ranks);
      check_memory(p.scene, p.derived, ranks);
      check_decomposition(p.scene, p.derived, ranks);
      check_run_plan(p.scene, p.derived);
    } catch (const InputError& e) {
      error = e.what();
    }
    agree_on_error<InputError>(comm, error);
    print_warnings(comm, p.scene.warnings);
    print_warnings(comm, p.derived.warnings);
    return p;
  } catch (const InputError& e) {
    print_error(comm, e.what());
    return std::nullopt;
  }
}

std::string default_out_dir(const std::string& scene_path) {
  return (fs::path("out") / fs::path(scene_path).stem()).string();
}

// Reads a checkpoint (or, as_lammps, a LAMMPS data file) on every rank; any rank's failure
// is every rank's.
template <class T, class Read>
T read_everywhere(MPI_Comm comm, Read read) {
  T c;
  std::string error;
  try {
    c = read();
  } catch (const std::exception& e) {
    error = e.what();
  }
  agree_on_error<InputError>(comm, error);
  return c;
}

// The checkpoint of --restart and the packing of [preparation] packing, validated.
struct StartFiles {
  std::optional<Checkpoint> restart;
  std::optional<Checkpoint> packing;
  std::optional<ImportedPacking> imported;  // [preparation] packing: a LAMMPS data file
};

void read_restart(MPI_Comm comm, const CommandOptions& opt, const Scene& scene, StartFiles& f) {
  try {
    f.restart =
        read_everywhere<Checkpoint>(comm, [&] { return read_checkpoint(opt.restart_path); });
  } catch (const InputError& e) {
    throw InputError(std::string("--restart: ") + e.what());
  }
  const std::string why = restart_mismatch(scene, *f.restart, opt.new_window);
  if (!why.empty())
    throw InputError("--restart " + opt.restart_path + ": cannot continue " + scene.source_path +
                     ": " + why);
  print_warnings(comm, restart_notes(scene, *f.restart));
}

void read_packing(MPI_Comm comm, const Scene& scene, const DerivedParameters& d, StartFiles& f) {
  const std::string& packing = scene.preparation.packing;
  const std::string key = scene.source_path + ": preparation.packing: ";
  if (!fs::exists(packing)) throw InputError(key + packing + ": cannot open it (no such file)");
  if (!is_hdf5_file(packing)) {
    try {
      f.imported =
          read_everywhere<ImportedPacking>(comm, [&] { return read_lammps_data(packing); });
    } catch (const InputError& e) {
      throw InputError(key + packing +
                       ": neither a prepared.h5 nor a LAMMPS data file: " + e.what());
    }
    check_packing_fits_cell(scene, d, *f.imported);
    return;
  }
  try {
    f.packing = read_everywhere<Checkpoint>(comm, [&] { return read_checkpoint(packing); });
  } catch (const InputError& e) {
    throw InputError(key + e.what());
  }
  const std::string why = packing_mismatch(scene, *f.packing);
  if (!why.empty()) throw InputError(key + packing + ": " + why);
}

StartFiles read_start_files(MPI_Comm comm, const CommandOptions& opt, const Prepared& p) {
  StartFiles f;
  if (!opt.restart_path.empty()) {
    read_restart(comm, opt, p.scene, f);
    return f;  // the packing (if any) was used when the run began
  }
  if (opt.new_window)
    throw InputError(p.scene.source_path +
                     ": --new-window: only with --restart (a new run starts its window anyway)");
  if (p.scene.kind == SceneKind::split_bottom && !p.scene.preparation.packing.empty())
    read_packing(comm, p.scene, p.derived, f);
  return f;
}

// The output directory of run (checked; not yet made).
std::optional<std::string> out_dir_of(MPI_Comm comm, const CommandOptions& opt) {
  if (opt.out_given && opt.out_dir.empty()) {
    print_error(comm, opt.scene_path +
                          ": --out: an empty directory name; give a directory "
                          "(without --out the run goes to " +
                          default_out_dir(opt.scene_path) + ")");
    return std::nullopt;
  }
  if (!opt.out_dir.empty()) return opt.out_dir;
  if (opt.restart_path.empty()) return default_out_dir(opt.scene_path);
  const fs::path parent = fs::path(opt.restart_path).parent_path();  // where the checkpoint is
  return parent.empty() ? std::string(".") : parent.string();
}

}  // namespace

int check_command(MPI_Comm comm, const CommandOptions& opt) {
  auto p = prepare(comm, opt);
  if (!p) return 2;
  try {
    read_start_files(comm, CommandOptions{}, *p);  // the packing, if named
  } catch (const InputError& e) {
    print_error(comm, e.what());
    return 2;
  }
  if (rank_of(comm) == 0) tellf(stdout, "%s: ok\n", opt.scene_path.c_str());
  return 0;
}

int info_command(MPI_Comm comm, const CommandOptions& opt) {
  auto p = prepare(comm, opt);
  if (!p) return 2;
  const MeasuredRate rate = measure_rate(comm, p->scene, p->derived);
  if (rank_of(comm) == 0) print_info(p->scene, p->derived, rate, stdout);
  return 0;
}

int keys_command(MPI_Comm comm, bool json) {
  if (rank_of(comm) != 0) return 0;
  if (json)
    std::fputs((scene_keys_json().dump(2) + "\n").c_str(), stdout);
  else
    std::fputs(scene_keys_markdown().c_str(), stdout);
  return 0;
}

// Collective: a stop requested before the run began ends it here (nothing was written but
// the locked, empty directory).
void stop_if_requested(MPI_Comm comm) {
  int sig = stop_signal();
  MPI_Allreduce(MPI_IN_PLACE, &sig, 1, MPI_INT, MPI_MAX, comm);
  if (sig != 0)
    throw RunStopped(std::string("stopped by ") + signal_name(sig) +
                         " before the run began: nothing to continue from; run the command again",
                     false);
}

int run_command(MPI_Comm comm, const CommandOptions& opt) {
  // A stop while checking the scene is honoured once it is checked; rank 0 alone says so.
  install_stop_handlers(rank_of(comm) == 0);
  const std::optional<std::string> out_dir = out_dir_of(comm, opt);
  if (!out_dir) return 2;
  auto p = prepare(comm, opt);
  if (!p) return 2;
  const bool may_hold_run = opt.overwrite || !opt.restart_path.empty();
  StartFiles start;
  OutDirLock lock;  // held (rank 0) until the run ends; the kernel releases it on a crash
  try {
    check_out_dir(comm, *out_dir, opt.scene_path, may_hold_run);
    start = read_start_files(comm, opt, *p);
    claim_out_dir(comm, *out_dir, opt.scene_path, may_hold_run, lock);
  } catch (const InputError& e) {
    print_error(comm, e.what());
    return 2;
  }
  const RunProvenance provenance = gather_provenance(comm, opt.argv, opt.overrides);
  open_run_log(comm, p->scene, p->derived, *out_dir, provenance,
               start.restart ? &*start.restart : nullptr);
  struct LogCloser {
    ~LogCloser() { close_log(); }
  } closes_log_at_return;
  try {
    RunContext ctx{comm,
                   p->scene,
                   p->derived,
                   *out_dir,
                   opt.quiet,
                   start.restart ? &*start.restart : nullptr,
                   start.packing ? &*start.packing : nullptr};
    ctx.imported = start.imported ? &*start.imported : nullptr;
    ctx.new_window = opt.new_window;
    ctx.provenance = &provenance;
    stop_if_requested(comm);
    run_scene(ctx);
  } catch (const RunStopped& e) {
    if (rank_of(comm) == 0) tellf(stdout, "sbdem: %s\n", e.what());
    std::fflush(stdout);
    return e.resumable() ? kExitStopped : kExitStoppedAtStart;
  } catch (const RunFailure& e) {  // every rank: run.json says why, the checkpoint is kept
    if (rank_of(comm) == 0)
      tellf(stderr,
            "sbdem: run-time failure on rank 0: %s\nsbdem: %s/run.json says why the run "
            "stopped; %s/checkpoint.h5 is its last good state\n",
            e.what(), out_dir->c_str(), out_dir->c_str());
    return 1;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    const std::string& file = p->scene.source_path;
    print_error(comm, msg.rfind(file, 0) == 0 ? msg : file + ": " + msg);
    return 2;
  } catch (const std::exception& e) {
    tellf(stderr, "sbdem: run-time failure on rank %d: %s\n", rank_of(comm), e.what());
    std::fflush(stderr);
    MPI_Abort(comm, 1);
    return 1;
  }
  return 0;
}

}  // namespace sbdem
