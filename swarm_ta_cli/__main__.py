"""``python -m swarm_ta_cli ARGS`` is ``swarm-ta ARGS``."""

import sys

from swarm_ta_cli.cli import main

sys.exit(main())
