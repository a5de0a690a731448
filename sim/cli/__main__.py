"""``python -m sim.cli ...`` is ``uam ...``."""

import sys

from sim.cli.uam import main

sys.exit(main())
