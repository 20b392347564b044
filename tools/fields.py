#!/usr/bin/python3
"""tools/fields.py: maps of the toroidal averages of a run (RUN_DIR/fields.h5 -> fields.png).
The code is the package's, sbdem_tools.maps (console script sbdem-fields after `pip install ./tools`);
this script runs it from a clone or a `cmake --install` tree with Debian's python (the
script's own folder, which holds sbdem_tools, is first on sys.path)."""
import sys

from sbdem_tools.maps import main

if __name__ == "__main__":
    sys.exit(main())
