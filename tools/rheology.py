#!/usr/bin/python3
"""tools/rheology.py: the fits of SPEC section 6 over a study's runs (fits.json, bins.csv, plots).
The code is the package's, sbdem_tools.rheology (console script sbdem-rheology after `pip install ./tools`);
this script runs it from a clone or a `cmake --install` tree with Debian's python (the
script's own folder, which holds sbdem_tools, is first on sys.path)."""
import sys

from sbdem_tools.rheology import main

if __name__ == "__main__":
    sys.exit(main())
