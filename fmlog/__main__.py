"""`python -m fmlog <command>`: the same entry point as the `fmlog` console script."""

import sys

from fmlog.cli import main

sys.exit(main())
