#!/usr/bin/python3
"""tools/profile.py: the surface angular-velocity profile of a run and its erf fit of the band.
The code is the package's, sbdem_tools.profile (console script sbdem-profile after `pip install ./tools`);
this script runs it from a clone or a `cmake --install` tree with Debian's python (the
script's own folder, which holds sbdem_tools, is first on sys.path)."""
import sys

from sbdem_tools.profile import main

if __name__ == "__main__":
    sys.exit(main())
