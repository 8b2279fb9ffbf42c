"""``python -m baselines.ppo``: ``vf-train``."""

import sys

from baselines.ppo.cli import main

sys.exit(main())
