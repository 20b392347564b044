// sbdem command line: sbdem run|check|info SCENE.toml [--set section.key=value]... [--out DIR]
// [--restart FILE], sbdem keys [--json] (the scene keys, docs/scene-keys.md) and sbdem --version.
// A scene that is not a path is looked up in the installed scenes (app/scene_lookup.hpp). MPI is
// initialised here and nowhere else; every rank parses the same arguments, only rank 0 prints.
#include <mpi.h>

#include <CLI/CLI.hpp>
#include <cstdio>

#include "sbdem/app/commands.hpp"
#include "sbdem/app/provenance.hpp"
#include "sbdem/app/scene_lookup.hpp"
#include "sbdem/core/error.hpp"

namespace {
void add_scene_options(CLI::App* cmd, sbdem::CommandOptions& opt) {
  cmd->add_option("scene", opt.scene_path, "scene file (TOML)")->required();
  cmd->add_option("--set", opt.overrides, "override a scene key: section.key=value (repeatable)");
}
}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  CLI::App app{"sbdem: DEM of a split-bottom ring shear cell (MPI, toroidal averages in HDF5)",
               "sbdem"};
  app.require_subcommand(1);
  app.set_version_flag("--version", sbdem::version_text(),
                       "print the version (git describe), compiler, MPI and HDF5 libraries");
  sbdem::CommandOptions opt;
  opt.argv.assign(argv, argv + argc);
  CLI::App* run = app.add_subcommand("run", "run a scene");
  add_scene_options(run, opt);
  CLI::Option* out = run->add_option(
      "--out", opt.out_dir,
      "output directory (default out/<scene name>; with --restart, the checkpoint's directory)");
  run->add_option(
      "--restart", opt.restart_path,
      "continue the run of this checkpoint.h5 bit for bit, up to the scene's last step; "
      "snapshots are appended to particles.h5 (one series; particles_restart_STEP.h5 when that "
      "file cannot be continued), checkpoint.h5 and run.json are rewritten");
  run->add_flag("--quiet", opt.quiet, "no progress lines");
  run->add_flag("--overwrite", opt.overwrite, "replace a run already in the output directory");
  run->add_flag("--new-window", opt.new_window,
                "with --restart: discard the averages the checkpoint holds and start a new "
                "averaging window (the grid and window keys may then change; fields.h5 says so)");
  CLI::App* check = app.add_subcommand("check", "validate a scene file and exit");
  add_scene_options(check, opt);
  CLI::App* info = app.add_subcommand("info", "derived parameters, time scales, cost estimate");
  add_scene_options(info, opt);
  CLI::App* keys = app.add_subcommand("keys", "every scene key: type, default, unit, meaning");
  bool keys_json = false;
  keys->add_flag("--json", keys_json,
                 "the schema as JSON (key, type, unit, default, allowed values, description)");
  app.footer(  // after the subcommands, which would inherit it
      "Exit status: 0 done; 1 run-time failure; 2 bad input (nothing written); 4 stopped before "
      "anything could be continued (while filling the cell: run the command again); 3 stopped "
      "cleanly "
      "before the end (SIGTERM, SIGINT, SIGUSR1 or [output] wall_limit): checkpoint.h5 is "
      "consistent, continue with --restart.");
  int code = 0;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    code = rank == 0 ? app.exit(e) : (e.get_exit_code() == 0 ? 0 : 2);
    if (code != 0) code = 2;
    MPI_Finalize();
    return code;
  }
  opt.out_given = out->count() > 0;
  if (*run || *check || *info) {
    try {  // the same files on every rank: every rank agrees
      opt.scene_path = sbdem::resolve_scene_argument(opt.scene_path);
    } catch (const sbdem::InputError& e) {
      if (rank == 0) std::fprintf(stderr, "sbdem: error: %s\n", e.what());
      MPI_Finalize();
      return 2;
    }
  }
  if (*run) code = sbdem::run_command(MPI_COMM_WORLD, opt);
  if (*keys) code = sbdem::keys_command(MPI_COMM_WORLD, keys_json);
  if (*check) code = sbdem::check_command(MPI_COMM_WORLD, opt);
  if (*info) code = sbdem::info_command(MPI_COMM_WORLD, opt);
  MPI_Finalize();
  return code;
}
