"""Compile the simulation kernel before timed work starts.

numba compiles :mod:`rov_gym.kernel` on its first call (a minute or more on two cores,
once per install: the machine code is cached beside the sources afterwards, and loading
it takes about a second). A command that shows a progress bar calls :func:`compile_kernels`
first, so that the bar's time estimate counts episodes only, and says what it is doing
when the compilation takes longer than a moment (:func:`compile_with_notice`).
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO

import numpy as np

#: Seconds a warm-up may take silently before the notice is printed (loading the cache).
NOTICE_AFTER_S = 1.0


def compile_kernels() -> float:
    """Run every kernel entry point the envs use once (single env, batched env with a
    next-step autoreset); returns the seconds it took. Changes no global state."""
    from rov_gym.env import PoseiBoTDepthEnv
    from rov_gym.vector import PoseiBoTDepthVectorEnv

    t0 = time.perf_counter()
    env = PoseiBoTDepthEnv(episode_duration=0.2)
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))
    venv = PoseiBoTDepthVectorEnv(2, episode_duration=0.2)
    venv.reset(seed=0)
    for _ in range(3):  # two steps end the episodes, the third resets them
        venv.step(np.zeros((2, *venv.single_action_space.shape), np.float32))
    venv.close()
    env.close()
    return time.perf_counter() - t0


def compile_with_notice(stream: TextIO | None = None, enabled: bool = True) -> float:
    """:func:`compile_kernels`, printing to ``stream`` (default stderr) that the kernel is
    compiling, and then how long it took, when it takes more than :data:`NOTICE_AFTER_S`
    (the first run after an install); silent when the cache is warm or ``enabled`` is False."""
    out = sys.stderr if stream is None else stream
    said = threading.Event()

    def notice() -> None:
        said.set()
        print(
            "compiling the simulation kernel (numba; once per install, cached afterwards); "
            "the progress bar starts after it",
            file=out,
            flush=True,
        )

    timer = threading.Timer(NOTICE_AFTER_S, notice) if enabled else None
    if timer is not None:
        timer.daemon = True
        timer.start()
    try:
        seconds = compile_kernels()
    finally:
        if timer is not None:
            timer.cancel()
    if said.is_set():
        print(f"compiled in {seconds:.0f} s", file=out, flush=True)
    return seconds
