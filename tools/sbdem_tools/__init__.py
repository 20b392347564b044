"""The Python tools of sbdem as one package. Each tool is a module with a main(); the scripts
in tools/ (run with Debian's /usr/bin/python3 from a clone or a `cmake --install` tree) and the
console scripts of `pip install ./tools` (tools/pyproject.toml) call the same mains:

  sweep          tools/sweep          sbdem-sweep           sweeps (the command line; the
                                                            concerns in sweep_file, sweep_runs,
                                                            sweep_queue, sweep_slurm,
                                                            sweep_status)
  sbatch_run     tools/sbatch_run     sbdem-sbatch-run      a Slurm job for one run that
                                                            requeues itself
  rheology       tools/rheology.py    sbdem-rheology        the fits of SPEC section 6 over runs
  maps           tools/fields.py      sbdem-fields          maps of a run's fields.h5
  profile        tools/profile.py     sbdem-profile         the surface profile and its erf fit
  work_precision tools/work_precision sbdem-work-precision  error against CPU seconds

Shared modules:
  tomlio   read TOML (tomllib), apply "section.key" overrides, write TOML back
  fields   read a run's fields.h5 and run.json
  fits     the laws of SPEC section 6 with parameter uncertainties
  schema   the scene keys as sbdem itself states them (`sbdem keys --json`)
  paths    where sbdem, its launcher and its scenes are (clone, install tree or pip)
  slurm    Slurm time limits, headers and requeues

Every module runs under Debian's /usr/bin/python3 (numpy, scipy, h5py, matplotlib).
"""
