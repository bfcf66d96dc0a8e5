"""Seeds of a training run's envs: independent across runs, apart from every evaluation.

A run of seed ``s`` with ``n`` sub-envs seeds sub-env ``i`` with the ``i``-th child of
``numpy.random.SeedSequence(s)`` (:func:`subenv_seeds`), a 64-bit number (an env id
other than PoseiBoT-Depth-v0, stepped by SB3's ``DummyVecEnv``, which takes one seed:
sub-env ``i`` gets child 0's seed plus ``i``, a root unrelated to other runs'). Seeding
sub-env ``i`` with ``s + i`` (the ``DummyVecEnv`` convention the first shipped families
used) made run ``s + 1`` replay run ``s``'s env randomness shifted by one sub-env: the
same dives and the same randomized plants, so the "independent" runs of a family shared
almost all of their data. ``SeedSequence`` children of different roots are independent
streams (NumPy's documented way to seed parallel work).

No training episode may start from a seed an evaluation uses: the leaderboard's seeds,
the held-out seeds that choose ``best/`` and the sweeps' trials score on, and the test
seeds of :mod:`rov_gym.train.compare` (:data:`EVALUATION_SEED_RANGES`).
:func:`check_training_seeds` refuses a run whose sub-env seeds fall in one of them, with
a one-line message, before anything is trained. (A 64-bit child seed lands in the first
thousand integers with probability about 1e-16, so the check is a guarantee, not a
filter that users meet.)
"""

from __future__ import annotations

import numpy as np

#: Seed ranges (inclusive) that evaluations use; no training sub-env may be seeded in one.
EVALUATION_SEED_RANGES: dict[str, tuple[int, int]] = {
    "the leaderboard's seeds (rov-leaderboard, a suite's seeds counted from 0)": (0, 899),
    "the held-out evaluation seeds (best/ selection, rov-sweep trials)": (900, 999),
    "the test seeds of rov_gym.train.compare": (1000, 1009),
}
#: The largest run seed (the SeedSequence root): numpy accepts any non-negative integer,
#: rov-train keeps to 32 bits as torch's manual_seed does.
MAX_RUN_SEED = 2**32 - 1


class SeedRangeError(ValueError):
    """A training run's seeds overlap an evaluation's."""


def subenv_seeds(seed: int, n: int) -> list[int]:
    """The seed of each of the ``n`` sub-envs of the run of ``seed``.

    Parameters
    ----------
    seed
        The run's seed (``--seed``), ``0 <= seed <= MAX_RUN_SEED``.
    n
        The number of sub-envs (``n_envs``), at least 1.

    Returns
    -------
    list of int
        ``SeedSequence(seed).spawn(n)[i].generate_state(1, uint64)[0] >> 1`` for each ``i``
        (63 bits: the envs' seeds lie in ``[0, 2**63 - 1]``): the
        same for the same ``(seed, n)``, independent streams for different seeds, and the
        first ``m`` of them the same whatever ``n >= m`` is.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise SeedRangeError(f"seed must be an integer in [0, {MAX_RUN_SEED}], got {seed!r}")
    if not 0 <= int(seed) <= MAX_RUN_SEED:
        raise SeedRangeError(f"seed must be an integer in [0, {MAX_RUN_SEED}], got {seed}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise SeedRangeError(f"the number of sub-envs must be a positive integer, got {n!r}")
    children = np.random.SeedSequence(int(seed)).spawn(int(n))
    return [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in children]


def check_training_seeds(seed: int, n: int,
                         ranges: dict[str, tuple[int, int]] | None = None) -> list[int]:  # fmt: skip
    """:func:`subenv_seeds`, or :class:`SeedRangeError` if one lies in an evaluation range.

    ``ranges`` defaults to :data:`EVALUATION_SEED_RANGES`.
    """
    seeds = subenv_seeds(seed, n)
    for what, (lo, hi) in (EVALUATION_SEED_RANGES if ranges is None else ranges).items():
        for i, s in enumerate(seeds):
            if lo <= s <= hi:
                raise SeedRangeError(
                    f"run seed {seed}: sub-env {i} would be seeded with {s}, one of {what} "
                    f"({lo}-{hi}); choose another --seed"
                )
    return seeds
