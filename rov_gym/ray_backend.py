"""Ray for the commands that outgrow one machine: one way to find it, start it and join it.

``rov-leaderboard --backend ray``, ``rov-train --seeds ... --backend ray`` and ``rov-sweep``
use Ray when it is installed (the ``scale`` extra: ``pip install 'rov-gym[scale]'``).
Without ``--address`` they start a local Ray with ``--workers`` CPUs and shut it down at
the end (or join the cluster that ``RAY_ADDRESS`` names, as Ray does); ``--address auto``
or ``ray://HOST:PORT`` joins a running cluster (docs/scale.md).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from rov_gym.cli_args import UsageError

#: The extra that installs Ray.
EXTRA = "scale"


def require_ray() -> Any:
    """Import Ray, or raise :class:`~rov_gym.cli_args.UsageError` naming the extra."""
    try:
        import ray
    except ImportError:
        raise UsageError(
            f"--backend ray needs Ray, which is not installed: pip install 'rov-gym[{EXTRA}]'"
        ) from None
    return ray


@contextmanager
def ray_session(workers: int = 1, address: str | None = None) -> Iterator[Any]:
    """Ray, initialised for the block: joined at ``address``, or started locally with
    ``workers`` CPUs (and shut down after). An already initialised Ray is used as it is."""
    ray = require_ray()
    started = False
    if not ray.is_initialized():
        if address is None and os.environ.get("RAY_ADDRESS"):
            # Ray's own convention: RAY_ADDRESS names the cluster to join (ray.init reads
            # it), and a joined cluster refuses num_cpus
            ray.init(log_to_driver=False, configure_logging=False)
        elif address is None:
            # "local": a new Ray of our own, even where `ray start` runs a cluster on this
            # machine (which a plain ray.init joins, and then refuses num_cpus)
            ray.init(address="local", num_cpus=workers, include_dashboard=False,
                     log_to_driver=False, configure_logging=False)  # fmt: skip
        else:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        started = True
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()
