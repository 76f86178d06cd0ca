"""``python -m swarm_ta ARGS`` is ``swarm-ta ARGS``."""

import sys

from swarm_ta.cli import main

sys.exit(main())
