"""``python -m rov_gym.train.sweep``: the same as ``rov-sweep``."""

import sys

from rov_gym.train.sweep.cli import main

sys.exit(main())
