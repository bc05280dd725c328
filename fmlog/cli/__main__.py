"""`python -m fmlog.cli <command>`: the same entry point as `fmlog` and `python -m fmlog`."""

import sys

from fmlog.cli import main

sys.exit(main())
