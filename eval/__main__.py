"""``python -m rov_gym.eval``: the same as ``rov-leaderboard``."""

import sys

from rov_gym.eval.cli import main

sys.exit(main())
