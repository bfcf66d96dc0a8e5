"""``python -m rov_gym.train``: the same as ``rov-train``."""

import sys

from rov_gym.train.cli import main

sys.exit(main())
