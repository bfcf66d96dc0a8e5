"""``python -m train``: the same as ``rov-train``."""

import sys

from train.cli import main

sys.exit(main())
