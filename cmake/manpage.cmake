# Writes the man page sbdem.1 (OUT) from the program's own --help texts: `SBDEM --help`, the
# help of each subcommand, and `SBDEM --version`, as preformatted sections of a roff page.
# Run at build time (target sbdem_manpage). If the program cannot run here (no MPI singleton
# in a build sandbox), a short page pointing at `sbdem --help` is written instead, with a
# warning, so that the build goes on.
# Input variables: SBDEM (the executable), OUT, VERSION.
function(help_of var)
  execute_process(COMMAND ${SBDEM} ${ARGN} OUTPUT_VARIABLE text ERROR_VARIABLE err
                  RESULT_VARIABLE status TIMEOUT 60)
  if(NOT status EQUAL 0)
    set(${var} "" PARENT_SCOPE)
    set(help_failed "${SBDEM} ${ARGN}: exit ${status} ${err}" PARENT_SCOPE)
    return()
  endif()
  # roff: a backslash is \e, a leading dot or quote must not start a request.
  string(REPLACE "\\" "\\e" text "${text}")
  string(REGEX REPLACE "(^|\n)([.'])" "\\1\\\\&\\2" text "${text}")
  set(${var} "${text}" PARENT_SCOPE)
endfunction()

set(help_failed "")
help_of(main --help)
help_of(run run --help)
help_of(check check --help)
help_of(info info --help)
help_of(version --version)
string(TIMESTAMP today "%Y-%m-%d" UTC)
set(page ".TH SBDEM 1 \"${today}\" \"sbdem ${VERSION}\" \"User Commands\"
.SH NAME
sbdem \\- discrete element simulation of granular flow in a split-bottom ring shear cell
.SH SYNOPSIS
.B sbdem run
.I SCENE.toml
.RB [ --set
.IR section.key=value ]...
.RB [ --out
.IR DIR ]
.RB [ --restart
.IR FILE ]
.br
.B sbdem check
.I SCENE.toml
.br
.B sbdem info
.I SCENE.toml
.br
.B sbdem --version
.SH DESCRIPTION
sbdem runs a scene file (TOML): a split-bottom cell (fill, settle, glue the wall shells,
shear) or a list of particles, on any number of MPI ranks (mpirun -np N sbdem run ...), and
writes run.json, particles.h5 (H5MD, with particles.xdmf for ParaView), fields.h5 (toroidal
averages, readable by xarray, with fields.xdmf) and checkpoint.h5 into the output directory.
The scenes, tools and documentation are installed under share/sbdem and share/doc/sbdem.
")
if(help_failed STREQUAL "")
  string(APPEND page ".SH OPTIONS\n.nf\n${main}\n.fi\n.SS sbdem run\n.nf\n${run}\n.fi\n"
         ".SS sbdem check\n.nf\n${check}\n.fi\n.SS sbdem info\n.nf\n${info}\n.fi\n"
         ".SH VERSION\n.nf\n${version}\n.fi\n")
else()
  message(WARNING "sbdem.1 without the help texts: ${help_failed}")
  string(APPEND page ".SH OPTIONS\nSee\n.B sbdem --help\nand\n.BR \"sbdem run --help\" .\n")
endif()
string(APPEND page ".SH EXIT STATUS
0 done; 1 run-time failure (with the step, the particle and what went wrong; the last good
checkpoint is kept); 2 bad input (the message names the file, the key and what is wrong;
nothing is written); 3 stopped cleanly before the end (SIGTERM, SIGINT, SIGUSR1 or
[output] wall_limit): the outputs are consistent, continue with --restart checkpoint.h5.
.SH SEE ALSO
.BR mpirun (1),
.BR srun (1),
.BR h5dump (1);
README.md and CHANGELOG.md in share/doc/sbdem.
")
file(WRITE "${OUT}.tmp" "${page}")
file(RENAME "${OUT}.tmp" "${OUT}")
