"""``python -m rov_gym.baselines.sysid``: the same as ``rov-sysid``."""

from rov_gym.baselines.sysid.cli import main

raise SystemExit(main())
