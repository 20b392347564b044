// The schema sections of what a run records and how it runs in parallel: [averaging] (the
// toroidal fields), [output] (snapshots, checkpoints, logs, observables) and [parallel]. One
// entry per key, as in schema.cpp (see src/scene/schema.hpp for the table's contract).
#include "schema_parts.hpp"
#include "section_checks.hpp"

namespace sbdem::schema_parts {

SectionSpec averaging_section() {
  using A = AveragingSpec;
  return {
      .name = "averaging",
      .meaning =
          "Toroidal (r, z) averages into fields.h5 (SPEC 4): on when the section is "
          "present, even empty.",
      .keys = {{.name = "dr",
                .bind = at(&Scene::averaging, &A::dr_m),
                .unit = "m",
                .range = positive,
                .meaning = "Radial bin size, rounded to tile the radial extent exactly (check, "
                           "info and run.json say the size used). Cannot change on --restart.",
                .default_note = "4 radius_mean (two mean diameters)",
                .on_restart = R::grid},
               {.name = "dz",
                .bind = at(&Scene::averaging, &A::dz_m),
                .unit = "m",
                .range = positive,
                .meaning = "Vertical bin size, rounded to tile the bed height at the start of "
                           "the main phase. Cannot change on --restart.",
                .default_note = "4 radius_mean",
                .on_restart = R::grid},
               {.name = "start_degrees",
                .bind = at(&Scene::averaging, &A::start_degrees),
                .unit = "degrees",
                .range = non_negative,
                .meaning = "split_bottom: samples start once the drive has turned this far (the "
                           "steady state). It must lie before the end of the run (exit 2 for a "
                           "run measured in rotation, a warning for one cut by time.steps or "
                           "time.duration, which a restart may extend). particles: not used.",
                .on_restart = R::may_change},
               {.name = "interval",
                .bind = at(&Scene::averaging, &A::interval_s),
                .unit = "s",
                .range = non_negative,
                .meaning = "Simulated time between samples (0: every step).",
                .on_restart = R::may_change},
               {.name = "binning",
                .bind = at(&Scene::averaging, &A::binning),
                .meaning = "How particles and contacts are shared among the bins: \"volume\" "
                           "(each particle, with its mass, momentum, fabric and stress moment, by "
                           "the part of its sphere in each bin), \"branch\" (the same, but each "
                           "contact's -l F along its branch vector) or \"centre\" (particles by "
                           "centre, contacts by contact point). Cannot change on --restart.",
                .on_restart = R::grid},
               {.name = "min_bulk_fraction",
                .bind = at(&Scene::averaging, &A::min_bulk_fraction),
                .unit = "1",
                .range = {.sign = Sign::positive, .lo = 0.0, .hi = 1.0, .lo_open = true},
                .meaning = "A bin is valid when at least this part of it is bulk material: open "
                           "to free particles (beyond the glued shells), below the free surface, "
                           "and at least wall_margin from both.",
                .on_restart = R::free},
               {.name = "wall_margin",
                .bind = at(&Scene::averaging, &A::wall_margin_m),
                .unit = "m",
                .range = positive,
                .meaning = "The layered zone next to the glued walls and the free surface that "
                           "is not bulk (bulk_fraction in fields.h5). A restart keeps the "
                           "checkpoint's value.",
                .default_note = "not set (one mean diameter)",
                .on_restart = R::free},
               {.name = "target_rel_error",
                .bind = at(&Scene::averaging, &A::target_rel_error),
                .unit = "1",
                .range = {.sign = Sign::non_negative, .lo = 0.0, .hi = 1.0, .hi_open = true},
                .meaning = "End the run early, completed (exit 0, run.json's ended_early says "
                           "why), once the band centre's mu has a stated relative standard "
                           "error at or below this (checked every 5 degrees of rotation); the "
                           "progress line and run.json (errors.target) give the current error "
                           "and the window it needs, `sbdem info` the window expected. 0: off.",
                .kinds = U::split_bottom,
                .default_note = "0 (off)",
                .on_restart = R::may_change},
               {.name = "error_subsectors",
                .bind = at(&Scene::averaging, &A::error_subsectors),
                .unit = "1",
                .range = {.sign = Sign::non_negative, .lo = 0.0, .hi = 64.0},
                .meaning = "Azimuthal sub-sectors of the wedge whose separate sums give the "
                           "spatial error of every field (a delete-one jackknife over them): "
                           "NAME_stderr is the larger of it and the time (blocking) error where "
                           "both are stated, the one stated otherwise. It sees the quenched "
                           "structure of the packing that a time error cannot; the fields of "
                           "the mean flow (velocity, angular_velocity, strain_rate, gammadot, I, "
                           "I_k, T_gammadot) keep the time error. 0 or 1: off "
                           "(NAME_stderr is the time error alone). At least 4 when on; a restart "
                           "keeps the checkpoint's value.",
                .default_note = "not set: automatic, as many as leave each sub-sector at least "
                                "3 mean diameters wide at the grid's mid radius, at most 16 "
                                "(off below 4)",
                .on_restart = R::free}},
      .present = [](const Scene& s) { return s.averaging.enabled; },
      .check = check_averaging};
}

SectionSpec output_section() {
  using O = OutputSpec;
  return {.name = "output",
          .meaning = "What is written while running.",
          .keys = {{.name = "snapshot_interval",
                    .bind = at(&Scene::output, &O::snapshot_interval_s),
                    .unit = "s",
                    .range = non_negative,
                    .meaning = "Simulated time between snapshots in particles.h5 (0: the first "
                               "and final states only); 0 or at least dt.",
                    .on_restart = R::may_change},
                   {.name = "checkpoint_interval",
                    .bind = at(&Scene::output, &O::checkpoint_interval_s),
                    .unit = "s",
                    .range = non_negative,
                    .meaning = "Simulated time between checkpoints (0: at the start of every "
                               "phase and at the end only); 0 or at least dt.",
                    .on_restart = R::may_change},
                   {.name = "observables_interval",
                    .bind = at(&Scene::output, &O::observables_interval_s),
                    .unit = "s",
                    .range = non_negative,
                    .meaning = "Simulated time between rows of the observables series "
                               "(observables.h5 /observables: energies, contacts, torques, "
                               "band centre; 0: none); 0 or at least dt.",
                    .on_restart = R::may_change},
                   {.name = "progress_interval",
                    .bind = at(&Scene::output, &O::progress_interval_s),
                    .unit = "s",
                    .range = non_negative,
                    .meaning = "Wall-clock time between progress lines on the terminal and in "
                               "log.txt (0: at every check, every 50 steps).",
                    .on_restart = R::free},
                   {.name = "wall_limit",
                    .bind = at(&Scene::output, &O::wall_limit_s),
                    .unit = "s",
                    .range = non_negative,
                    .meaning = "Stop cleanly (checkpoint, run.json, exit 3: resumable) after "
                               "this much wall-clock time (0: no limit).",
                    .on_restart = R::may_change},
                   {.name = "author",
                    .bind = at(&Scene::output, &O::author),
                    .meaning = "Author of the outputs (particles.h5 /h5md/author, run.json).",
                    .default_note = "$USER",
                    .on_restart = R::free}}};
}

SectionSpec parallel_section() {
  return {.name = "parallel",
          .meaning = "Parallel decomposition.",
          .keys = {{.name = "decomposition",
                    .bind = at(&Scene::parallel, &ParallelSpec::decomposition),
                    .meaning = "How the ranks share the particles: `\"auto\"` (the default: "
                               "sectors where they fit the ranks, METIS otherwise; the choice is "
                               "printed and in run.json), `\"sectors\"` (azimuthal sectors, each "
                               "one interaction range wide at the inner radius) or `\"metis\"` "
                               "(METIS parts of a cell graph).",
                    .on_restart = R::may_change}}};
}

}  // namespace sbdem::schema_parts
