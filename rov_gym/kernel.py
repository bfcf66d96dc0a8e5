"""The compiled step of PoseiBoT-Depth-v0: one definition for the single and the batched env.

Everything that happens in one control period of one vehicle is written here once, as
plain scalar Python compiled by numba, in small functions named after what they do
(after the split of Gymnasium's ``FuncEnv``): :func:`thruster_command` and
:func:`delayed_command` (the action), :func:`transition` (the thruster lag and the RK4
step of the equations of motion, eqs. 1-5 with a water current, from
:mod:`rov_gym.kernel_plant`), :func:`reward` and :func:`termination`, then
:func:`observe` (current update, the four pressure sensors and their fusion, the
other instruments); :func:`fresh_reset` starts an episode. :func:`step_one` strings
them together for one sub-env and :func:`advance` runs it over a batch of sub-envs
with a loop; :class:`rov_gym.env.PoseiBoTDepthEnv` calls it with one sub-env and
:class:`rov_gym.vector.PoseiBoTDepthVectorEnv` with N, so sub-env ``i`` of a batch and
a single env given the same random draws compute the same numbers, bit for bit.

The random draws are taken from each sub-env's numpy generator inside the kernel
(:mod:`rov_gym.kernel_draws`), in blocks of :data:`BLOCK` steps (see
:mod:`rov_gym.simulation`).

Layout
------
Per sub-env arrays have the sub-env on the first axis: ``sim`` holds a row of
:data:`N_SIM` floats per sub-env (true state, lagged thrust, last action, sensor
memory, current; the ``S_*`` offsets), ``k`` its step, ``queue`` its delayed commands,
``normals`` and ``uniforms`` its block of draws, ``obs`` its observation and ``out``
its reward, flags and termination code (the ``O_*`` columns). The plant constants are
a row of :data:`N_PLANT` floats (:func:`plant_vector`), one row shared by all
sub-envs or one per sub-env (domain randomization); the reference likewise. The
task's constants are one float vector ``cfg`` indexed by the ``C_*`` names. Every
offset is generated from the field tables of :mod:`rov_gym.kernel_layout`, imported
here whole. Few arguments keep the call cheap: numba unboxes each array argument on
every call.
"""

# ruff: noqa: F405  (the P_*, S_*, O_*, C_* offsets come from kernel_layout's __all__)
from __future__ import annotations

import math
import os

# numba's threaded loop runs on OpenMP where it is available; a passive wait lets the
# worker threads sleep between steps instead of spinning, which on a machine shared with
# other processes (a leaderboard's workers, a training run) made the threaded step slower
# than the serial one. A value the user set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

from rov_gym.kernel_draws import (  # noqa: E402, F401  (re-exported for the simulation)
    G_STATE,
    N_GEN,
    draw_block,
    generator_row,
    next_double,
    standard_normal,
)
from rov_gym.kernel_layout import *  # noqa: E402, F403  (every generated offset, by name)
from rov_gym.kernel_plant import derivative, rk4  # noqa: E402, F401
from rov_gym.state import TERMINATION_REASONS  # noqa: E402

#: Termination reasons as :func:`advance` codes them and ``info["termination_reason"]``
#: gives them (index into this tuple; 0: none).
REASONS = TERMINATION_REASONS
_DEG = 180.0 / math.pi
_PI = math.pi
_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------- sensors
@njit(cache=True, error_model="numpy")
def quantise(value, resolution, top):
    """Saturate ``value`` to ``[0, top]`` and round it to a multiple of ``resolution`` (m)."""
    v = 0.0 if value < 0.0 else (top if value > top else value)
    if resolution > 0.0:
        v = math.floor(v / resolution + 0.5) * resolution
    return v


@njit(cache=True, error_model="numpy")
def median_of_four(d0, d1, d2, d3):
    """The mean of the two middle values of four: the paper's median filter with its
    intermediate outputs averaged (the larger of the two lows, the smaller of the highs)."""
    lo1, hi1 = (d0, d1) if d0 <= d1 else (d1, d0)
    lo2, hi2 = (d2, d3) if d2 <= d3 else (d3, d2)
    return 0.5 * ((lo1 if lo1 >= lo2 else lo2) + (hi1 if hi1 <= hi2 else hi2))


@njit(cache=True, error_model="numpy")
def _clip(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True, error_model="numpy")
def _wrap(a):
    # angles wrap to [-pi, pi) as an AHRS reports them (Python's floored %)
    return a if -_PI <= a < _PI else (a + _PI) % _TWO_PI - _PI


@njit(cache=True, error_model="numpy", inline="always")
def _put4(j, v, r0, r1, r2, r3):
    """``(r0, r1, r2, r3)`` with entry ``j`` (3 for any other) replaced by ``v``: four
    values indexed at run time, kept in registers rather than an array."""
    if j == 0:
        return v, r1, r2, r3
    if j == 1:
        return r0, v, r2, r3
    if j == 2:
        return r0, r1, v, r3
    return r0, r1, r2, v


@njit(cache=True, error_model="numpy")
def observe(i, sim, k, normals, uniforms, gens, ref, cfg, obs):
    """Sub-env ``i``'s observation at its step ``k[i]`` into ``obs[i]``, from the row
    ``k % BLOCK`` of its draws (a new block is drawn from its generator ``gens[i]`` when
    that row is 0); advances the Gauss-Markov current first.

    Pressure sensor ``j`` at ``r_j`` reads the depth of its own position,
    ``d_j = z - x_j sin(theta) + y_j cos(theta) sin(phi) + z_j cos(theta) cos(phi)``,
    plus the bias and Gaussian noise, saturated to ``[0, max_depth]`` and quantised;
    a dropped reading keeps the sensor's last value, a corrupted one is uniform over
    the range. The fused depth removes each mounting offset ``z_j`` (or, with
    attitude compensation, ``[R(Theta_measured) r_j]_z``) and averages the two middle
    values of the four (:func:`median_of_four`). The other instruments add Gaussian
    noise (and the pitch bias); angles wrap to [-pi, pi), the rest saturates.
    """
    s = sim[i]
    row = k[i] % BLOCK
    if row == 0:
        draw_block(gens[i], normals[i], uniforms[i], cfg[C_FAULTY] == 1.0)
    n = normals[i, row]
    if cfg[C_GM] == 1.0:
        _advance_current(s, n, cfg)
    sa = cfg[C_SA]
    roll = s[S_X + 3] + sa * n[4]
    pitch = s[S_X + 4] + cfg[C_PB] + sa * n[5]
    u8 = uniforms[i, row if cfg[C_FAULTY] == 1.0 else 0]
    o = obs[i]
    o[0] = _clip(_fused_depth(s, n, u8, cfg, roll, pitch), cfg[C_OBS_Z_LO], cfg[C_OBS_Z_HI])
    o[1] = _wrap(roll)
    o[2] = _wrap(pitch)
    o[3] = _wrap(s[S_X + 5] + sa * n[6])
    _observe_rates(o, s, n, cfg)
    n_act = int(cfg[C_NACT])
    for j in range(n_act):
        o[10 + j] = s[S_LAST + j]
    rr = ref[i if ref.shape[0] > 1 else 0]
    kk = k[i]
    for j in range(int(cfg[C_PREVIEW]) + 1):
        o[10 + n_act + j] = rr[kk + j]


@njit(cache=True, error_model="numpy", inline="always")
def _advance_current(s, n, cfg):
    """One control step of the Gauss-Markov current in the state row ``s`` (from the
    normal draws ``n[13:16]``), and the earth-frame current it makes (m/s)."""
    decay = cfg[C_GM_DECAY]
    drive = cfg[C_GM_DRIVE]
    for j in range(3):
        s[S_GM + j] = decay * s[S_GM + j] + drive * n[13 + j]
    s[S_CURRENT + 0] = cfg[C_VN] + s[S_GM + 0]
    s[S_CURRENT + 1] = cfg[C_VE] + s[S_GM + 1]
    s[S_CURRENT + 2] = cfg[C_VD] + s[S_GM + 2]


@njit(cache=True, error_model="numpy", inline="always")
def _fused_depth(s, n, u8, cfg, roll, pitch):
    """The four pressure sensors' readings (kept in ``s``) and their fused depth (m)
    (:func:`observe`); ``u8`` holds the step's uniform draws of the faults, ``roll`` and
    ``pitch`` the measured attitude (rad) that compensation uses."""
    z = s[S_X + 2]
    phi = s[S_X + 3]
    theta = s[S_X + 4]
    cf = math.cos(phi)
    sf = math.sin(phi)
    ct = math.cos(theta)
    st = math.sin(theta)
    a = -st
    b = ct * sf
    cc = ct * cf
    sd = cfg[C_SD]
    bias = cfg[C_BIAS]
    res = cfg[C_RES]
    top = cfg[C_TOP]
    faulty = cfg[C_FAULTY] == 1.0
    compensate = cfg[C_COMPENSATE] == 1.0
    drop = cfg[C_DROP]
    bad = cfg[C_BAD]
    ma = mb = mc = 0.0
    if compensate:  # the offsets [R r_j]_z at the measured attitude
        ma = -math.sin(pitch)
        mb = math.cos(pitch) * math.sin(roll)
        mc = math.cos(pitch) * math.cos(roll)
    d0 = d1 = d2 = d3 = 0.0
    for j in range(4):
        px = cfg[C_POSITIONS + 3 * j]
        py = cfg[C_POSITIONS + 3 * j + 1]
        pz = cfg[C_POSITIONS + 3 * j + 2]
        v = quantise(z + a * px + b * py + cc * pz + bias + sd * n[j], res, top)
        if faulty:
            if u8[j] < drop:
                v = s[S_READINGS + j]
            elif u8[j] < bad:
                v = quantise(u8[4 + j] * top, res, top)
        s[S_READINGS + j] = v
        if compensate:
            v -= ma * px + mb * py + mc * pz
        else:
            v -= pz
        d0, d1, d2, d3 = _put4(j, v, d0, d1, d2, d3)
    return median_of_four(d0, d1, d2, d3)


@njit(cache=True, error_model="numpy", inline="always")
def _observe_rates(o, s, n, cfg):
    """The body velocities (m/s) and rates (rad/s) with their noise, saturated, into
    ``o[4:10]``."""
    vmax = cfg[C_OBS_V]
    rmax = cfg[C_OBS_R]
    sv = cfg[C_SV]
    sr = cfg[C_SR]
    o[4] = _clip(s[S_X + 6] + sv * n[7], -vmax, vmax)
    o[5] = _clip(s[S_X + 7] + sv * n[8], -vmax, vmax)
    o[6] = _clip(s[S_X + 8] + sv * n[9], -vmax, vmax)
    o[7] = _clip(s[S_X + 9] + sr * n[10], -rmax, rmax)
    o[8] = _clip(s[S_X + 10] + sr * n[11], -rmax, rmax)
    o[9] = _clip(s[S_X + 11] + sr * n[12], -rmax, rmax)


@njit(cache=True, error_model="numpy")
def reset_one(i, sim, k, normals, uniforms, gens, ref, cfg, obs):
    """Sub-env ``i`` just reset: fill each pressure sensor's memory with the noise-free
    reading of the starting pose, then :func:`observe`."""
    s = sim[i]
    cf = math.cos(s[S_X + 3])
    sf = math.sin(s[S_X + 3])
    ct = math.cos(s[S_X + 4])
    st = math.sin(s[S_X + 4])
    a = -st
    b = ct * sf
    cc = ct * cf
    for j in range(4):
        px = cfg[C_POSITIONS + 3 * j]
        py = cfg[C_POSITIONS + 3 * j + 1]
        pz = cfg[C_POSITIONS + 3 * j + 2]
        d = s[S_X + 2] + a * px + b * py + cc * pz
        s[S_READINGS + j] = quantise(d, cfg[C_RES], cfg[C_TOP])
    observe(i, sim, k, normals, uniforms, gens, ref, cfg, obs)


@njit(cache=True, error_model="numpy")
def fresh_reset(i, sim, k, queue, normals, uniforms, gens, ref, cfg, obs, out):
    """Sub-env ``i`` starts a new episode of the task's own dive and plant, drawing what
    :meth:`rov_gym.simulation.Simulation.reset` draws in that case, in its order: the
    three uniforms of the start pose (numpy's ``uniform(-1, 1)``: ``-1 + 2 next_double``),
    then, with a Gauss-Markov current, three standard normals for its start. Then
    :func:`reset_one`. (A randomized plant or dive is drawn by the Python reset.)"""
    g = gens[i]
    u0 = -1.0 + 2.0 * next_double(g)
    u1 = -1.0 + 2.0 * next_double(g)
    u2 = -1.0 + 2.0 * next_double(g)
    s = sim[i]
    for j in range(s.shape[0]):
        s[j] = 0.0
    s[S_X + 2] = ref[i if ref.shape[0] > 1 else 0, 0] + cfg[C_SPREAD_Z] * u0
    ang = cfg[C_SPREAD_ANG]
    s[S_X + 3] = ang * u1
    s[S_X + 4] = ang * u2
    s[S_CURRENT + 0] = cfg[C_VN]
    s[S_CURRENT + 1] = cfg[C_VE]
    s[S_CURRENT + 2] = cfg[C_VD]
    if cfg[C_GM] == 1.0:
        std = cfg[C_GM_STD]
        for j in range(3):
            s[S_GM + j] = std * standard_normal(g)
            s[S_CURRENT + j] += s[S_GM + j]
    k[i] = 0
    for r in range(queue.shape[1]):
        for j in range(queue.shape[2]):
            queue[i, r, j] = 0.0
    for j in range(out.shape[1]):
        out[i, j] = 0.0
    reset_one(i, sim, k, normals, uniforms, gens, ref, cfg, obs)


@njit(cache=True, error_model="numpy", inline="always")
def config_row(cfg, i):
    """Sub-env ``i``'s task constants: its own row where the loop is randomized per
    episode (one row per sub-env), else the one row all share."""
    return cfg[i if cfg.shape[0] > 1 else 0]


@njit(cache=True, error_model="numpy")
def fresh_resets(idx, sim, k, queue, normals, uniforms, gens, ref, cfg, obs, out):
    """:func:`fresh_reset` for the sub-envs ``idx``."""
    for i in idx:
        fresh_reset(i, sim, k, queue, normals, uniforms, gens, ref, config_row(cfg, i), obs, out)


@njit(cache=True, error_model="numpy")
def reset_observe(idx, sim, k, normals, uniforms, gens, ref, cfg, obs):
    """:func:`reset_one` for the sub-envs ``idx``."""
    for i in idx:
        reset_one(i, sim, k, normals, uniforms, gens, ref, config_row(cfg, i), obs)


@njit(cache=True, parallel=True, error_model="numpy")
def reset_observe_parallel(idx, sim, k, normals, uniforms, gens, ref, cfg, obs):
    """:func:`reset_observe` on numba's threads (the sub-envs ``idx`` are distinct)."""
    for j in prange(idx.shape[0]):
        i = idx[j]
        reset_one(i, sim, k, normals, uniforms, gens, ref, config_row(cfg, i), obs)


# ---------------------------------------------------------------- one step
@njit(cache=True, error_model="numpy", inline="always")
def action_refused(a, n_act):
    """Whether the action row ``a`` has a non-finite entry (then nothing changes)."""
    for j in range(n_act):
        if not math.isfinite(a[j]):
            return True
    return False


@njit(cache=True, error_model="numpy", inline="always")
def thruster_command(a, s, cfg, n_act):
    """The action row ``a`` clipped to [-1, 1] (kept in the state row ``s`` as the last
    action) and mapped to the command ``a * thrust_limit`` of the active thrusters.

    Returns the commands of T1..T4 (N, before the thrust gain) and 1.0 when an entry
    was clipped.
    """
    limit = cfg[C_LIMIT]
    cmd0 = cmd1 = cmd2 = cmd3 = 0.0
    was_clipped = 0.0
    for j in range(n_act):
        v = a[j]
        if v > 1.0:
            v = 1.0
            was_clipped = 1.0
        elif v < -1.0:
            v = -1.0
            was_clipped = 1.0
        s[S_LAST + j] = v
        t = v * limit
        cmd0, cmd1, cmd2, cmd3 = _put4(int(cfg[C_ACTIVE + j]), t, cmd0, cmd1, cmd2, cmd3)
    return (cmd0, cmd1, cmd2, cmd3), was_clipped


@njit(cache=True, error_model="numpy", inline="always")
def delayed_command(queue, k, cfg, cmd):
    """The command that reaches the thrusters at step ``k``: that of ``C_DELAY`` periods
    ago, through the sub-env's ring buffer ``queue`` (which takes ``cmd`` in its place)."""
    delay = int(cfg[C_DELAY])
    if delay == 0:
        return cmd
    q = queue[k % delay]
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    q[0], q[1], q[2], q[3] = cmd
    return (q0, q1, q2, q3)


@njit(cache=True, error_model="numpy", inline="always")
def thrust_forces(c, t0, t1, t2, t3):
    """The generalized force ``g L T`` (6 entries) of the thrusts ``T1..T4``, summed over
    the thrusters in order (eq. 2: ``tau = B u`` with ``B`` the gain times the map)."""
    gl = P_GL
    return (
        c[gl + 0] * t0 + c[gl + 1] * t1 + c[gl + 2] * t2 + c[gl + 3] * t3,
        c[gl + 4] * t0 + c[gl + 5] * t1 + c[gl + 6] * t2 + c[gl + 7] * t3,
        c[gl + 8] * t0 + c[gl + 9] * t1 + c[gl + 10] * t2 + c[gl + 11] * t3,
        c[gl + 12] * t0 + c[gl + 13] * t1 + c[gl + 14] * t2 + c[gl + 15] * t3,
        c[gl + 16] * t0 + c[gl + 17] * t1 + c[gl + 18] * t2 + c[gl + 19] * t3,
        c[gl + 20] * t0 + c[gl + 21] * t1 + c[gl + 22] * t2 + c[gl + 23] * t3,
    )


@njit(cache=True, error_model="numpy", inline="always")
def transition(c, s, cfg, cmd):
    """One control period of the plant ``c`` from the state row ``s`` under the command
    ``cmd`` (held over the period): the RK4 step (:func:`rk4`) and the first-order lag
    ``T <- T_cmd + (T - T_cmd) exp(-control_period / t_T)``.

    Writes the lagged thrust into ``s`` and returns the new 12-state as a tuple (not
    written: the caller keeps the last finite one).
    """
    cmd0, cmd1, cmd2, cmd3 = cmd
    t0 = s[S_THRUST + 0]
    t1 = s[S_THRUST + 1]
    t2 = s[S_THRUST + 2]
    t3 = s[S_THRUST + 3]
    # tau_c = g L T_cmd and dtau = g L (T_0 - T_cmd)
    tc = thrust_forces(c, cmd0, cmd1, cmd2, cmd3)
    dt = thrust_forces(c, t0 - cmd0, t1 - cmd1, t2 - cmd2, t3 - cmd3)
    x = (
        s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11],
    )  # fmt: skip
    new = rk4(c, x, tc, dt, cfg, s[S_CURRENT], s[S_CURRENT + 1], s[S_CURRENT + 2])
    e = cfg[C_DECAY_END]
    s[S_THRUST + 0] = cmd0 + (t0 - cmd0) * e
    s[S_THRUST + 1] = cmd1 + (t1 - cmd1) * e
    s[S_THRUST + 2] = cmd2 + (t2 - cmd2) * e
    s[S_THRUST + 3] = cmd3 + (t3 - cmd3) * e
    return new


@njit(cache=True, error_model="numpy", inline="always")
def reward(c, s, cfg, z_ref):
    """The reward of the state row ``s`` against the reference depth ``z_ref`` (m):
    ``-(w_z e^2 + w_theta theta^2 + w_T sum T_i^2)`` with the true depth error ``e``,
    the pitch ``theta`` (deg) and the produced thrusts ``T = g T_lag``."""
    err = s[S_X + 2] - z_ref
    pitch_deg = s[S_X + 4] * _DEG
    g = c[P_GAIN]
    p0 = g * s[S_THRUST + 0]
    p1 = g * s[S_THRUST + 1]
    p2 = g * s[S_THRUST + 2]
    p3 = g * s[S_THRUST + 3]
    return -(
        cfg[C_WZ] * err * err
        + cfg[C_WTH] * pitch_deg * pitch_deg
        + cfg[C_WT] * (p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3)
    )


@njit(cache=True, error_model="numpy", inline="always")
def termination(s, cfg):
    """The termination code of the state row ``s``: 1 at or above the surface, 2 at or
    below the pool's floor (CG depth out of ``(0, pool_depth)``), 0 otherwise."""
    z = s[S_X + 2]
    if z <= 0.0:
        return 1
    if z >= cfg[C_POOL]:
        return 2
    return 0


@njit(cache=True, error_model="numpy", inline="always")
def write_outcome(o, r, code, kk, n_steps, was_clipped):
    """The outcome row ``o`` of a step: reward, flags, termination code, clipping.

    Truncated means the episode's last step, whether or not it also terminated there
    (Gymnasium's ``TimeLimit``: both flags are True when the vehicle leaves the pool on
    the last step)."""
    o[O_REWARD] = r
    o[O_TERMINATED] = 1.0 if code != 0 else 0.0
    o[O_TRUNCATED] = 1.0 if kk >= n_steps else 0.0
    o[O_REASON] = code
    o[O_CLIPPED] = was_clipped


@njit(cache=True, error_model="numpy")
def step_one(i, actions, sim, k, queue, normals, uniforms, gens, plant, ref, cfg, obs, out):
    """One control period of sub-env ``i``: action, physics, reward, termination, observation.

    The action is clipped and mapped to the thrusters (:func:`thruster_command`),
    delayed by ``C_DELAY`` periods (:func:`delayed_command`); :func:`transition` moves
    the state and the produced thrust, then :func:`reward` and :func:`termination`
    judge the new state. A termination (:func:`termination`, or a non-finite state,
    code 3, which keeps the last finite one and costs ``C_NONFINITE``) charges
    ``C_PENALTY`` for every remaining step (``out[i, O_REASON]``: the index into
    :data:`REASONS`). A non-finite action changes nothing and sets ``out[i, O_REASON]``
    to -1 (the env then raises). Last, :func:`observe`.
    """
    n_act = int(cfg[C_NACT])
    if action_refused(actions[i], n_act):
        out[i, O_REASON] = -1.0
        return
    c = plant[i if plant.shape[0] > 1 else 0]
    s = sim[i]
    cmd, was_clipped = thruster_command(actions[i], s, cfg, n_act)
    cmd = delayed_command(queue[i], k[i], cfg, cmd)
    new = transition(c, s, cfg, cmd)
    k[i] += 1
    kk = k[i]
    n_steps = int(cfg[C_NSTEPS])
    n0, n1, n2, n3, n4, n5, n6, n7, n8, n9, n10, n11 = new
    total = n0 + n1 + n2 + n3 + n4 + n5 + n6 + n7 + n8 + n9 + n10 + n11
    if not math.isfinite(total):  # keep the last finite state for the observation
        code = 3
        r = -cfg[C_NONFINITE]
    else:
        s[S_X + 0] = n0
        s[S_X + 1] = n1
        s[S_X + 2] = n2
        s[S_X + 3] = n3
        s[S_X + 4] = n4
        s[S_X + 5] = n5
        s[S_X + 6] = n6
        s[S_X + 7] = n7
        s[S_X + 8] = n8
        s[S_X + 9] = n9
        s[S_X + 10] = n10
        s[S_X + 11] = n11
        r = reward(c, s, cfg, ref[i if ref.shape[0] > 1 else 0, kk])
        code = termination(s, cfg)
    if code != 0:
        r -= cfg[C_PENALTY] * (n_steps - kk)
    write_outcome(out[i], r, code, kk, n_steps, was_clipped)
    observe(i, sim, k, normals, uniforms, gens, ref, cfg, obs)


@njit(cache=True, error_model="numpy")
def advance(mask, actions, sim, k, queue, normals, uniforms, gens, plant, ref, cfg, obs, out):
    """:func:`step_one` for every sub-env ``i`` with ``mask[i]``, one after another.

    Next-step autoresets run in a call of their own (:func:`fresh_resets`): with
    :func:`fresh_reset` in this loop, every step ran about 25 % slower (docs/speed.md).
    """
    for i in range(mask.shape[0]):
        if mask[i]:
            row = config_row(cfg, i)
            step_one(i, actions, sim, k, queue, normals, uniforms, gens, plant, ref, row, obs, out)


@njit(cache=True, parallel=True, error_model="numpy")
def advance_parallel(
    mask, actions, sim, k, queue, normals, uniforms, gens, plant, ref, cfg, obs, out
):
    """:func:`advance` with the sub-envs shared among numba's threads (``prange``).

    Every sub-env reads and writes only its own rows, so the numbers do not depend
    on the threads or their number.
    """
    for j in prange(mask.shape[0]):
        i = np.int64(j)  # prange's index may be unsigned; the row arithmetic wants int64
        if mask[i]:
            row = config_row(cfg, i)
            step_one(i, actions, sim, k, queue, normals, uniforms, gens, plant, ref, row, obs, out)


@njit(cache=True, parallel=True, error_model="numpy")
def fresh_resets_parallel(idx, sim, k, queue, normals, uniforms, gens, ref, cfg, obs, out):
    """:func:`fresh_resets` on numba's threads (the sub-envs ``idx`` are distinct)."""
    for j in prange(idx.shape[0]):
        i = idx[j]
        fresh_reset(i, sim, k, queue, normals, uniforms, gens, ref, config_row(cfg, i), obs, out)
