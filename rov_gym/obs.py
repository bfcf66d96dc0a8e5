"""The observation's layout, by name: one definition of where each entry sits.

The observation of PoseiBoT-Depth-v0 is ``[instruments (10), last action (n_act),
reference now and over the preview (preview_steps + 1)]``, with ``n_act`` 2 (T3, T4)
or 4 (T1..T4) by ``action_mode``::

    from rov_gym import obs

    depth = o[obs.DEPTH]
    pitch = o[obs.PITCH]
    ref = o[obs.preview(n_act)]        # reference now, then the next preview_steps
    last = o[obs.last_action(n_act)]   # the agent's previous (clipped) action
"""

from __future__ import annotations

#: Depth estimate from the four pressure sensors (m).
DEPTH = 0
#: Roll, pitch, yaw from the AHRS (rad).
ROLL, PITCH, YAW = 1, 2, 3
ATTITUDE = slice(1, 4)
#: Body velocities u, v, w (m/s).
U, V, W = 4, 5, 6
VELOCITY = slice(4, 7)
#: Body rates p, q, r (rad/s).
P, Q, R = 7, 8, 9
RATES = slice(7, 10)
#: The ten instrument entries.
N_INSTRUMENTS = 10
INSTRUMENTS = slice(0, N_INSTRUMENTS)
#: Names of the instrument entries, in order.
INSTRUMENT_NAMES = ("depth", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r")


def last_action(n_act: int) -> slice:
    """Where the previous action sits (``n_act`` entries)."""
    return slice(N_INSTRUMENTS, N_INSTRUMENTS + n_act)


def reference_now(n_act: int) -> int:
    """Index of the reference depth at the current step (m)."""
    return N_INSTRUMENTS + n_act


def preview(n_act: int) -> slice:
    """The reference now and at the next ``preview_steps`` steps (m), to the end."""
    return slice(N_INSTRUMENTS + n_act, None)


def size(n_act: int, preview_steps: int) -> int:
    """Length of the observation."""
    return N_INSTRUMENTS + n_act + preview_steps + 1
