"""Shared Python code of the sbdem tools (tools/sweep, tools/rheology.py).

Modules:
  tomlio   read TOML (tomllib), apply "section.key" overrides, write TOML back
  sweep    sweep files: expansion into run directories, local queue, Slurm script, status
  fields   read a run's fields.h5 and run.json
  fits     the laws of SPEC section 6 with parameter uncertainties

Every script runs under Debian's /usr/bin/python3 (numpy, scipy, h5py, matplotlib).
"""
