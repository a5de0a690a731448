"""``python -m sim.cli ...`` is ``uam ...``."""

import sys

from sim.cli import main

sys.exit(main())
