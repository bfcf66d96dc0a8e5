"""``python -m eval``: the same as ``rov-leaderboard``."""

import sys

from eval.cli import main

sys.exit(main())
