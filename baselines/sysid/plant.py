"""The heave-pitch plant of the regressor: simulation, synthetic logs and validation."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rov_gym.baselines.sysid.excitation import ExcitedPD
from rov_gym.baselines.sysid.fit import Identified
from rov_gym.baselines.sysid.logs import LOG_FORMAT, LOG_FORMAT_VERSION, Trace
from rov_gym.baselines.sysid.regression import nominal_parameters, regressors, thrust_integral
from rov_gym.vehicle import VehicleParams


@dataclass(frozen=True)
class HeavePitchPlant:
    """The heave and pitch equations of the regressor as a plant (level roll, no surge/sway).

    Integrated by the implicit trapezoidal rule in the state terms and Simpson's rule in
    the thrust, exactly the discretization the regressor uses, so that a log made with it
    is fitted exactly (the identification's own test), and so that validation simulates the
    identified model as it was fitted.
    """

    mass: float
    inertia_y: float
    values: dict
    """Parameters as :func:`nominal_parameters` names them."""
    thrust_map: np.ndarray
    time_constant: float

    @classmethod
    def of(cls, v: VehicleParams, values: Mapping[str, float] | None = None) -> HeavePitchPlant:
        vals = nominal_parameters(v)
        vals.update(values or {})
        return cls(v.mass, float(v.inertia[1][1]), vals, np.asarray(v.thrust_map),
                   v.thruster_time_constant)  # fmt: skip

    def step(self, x: np.ndarray, zint: float, mint: float, dt: float,
             noise: tuple[float, float] = (0.0, 0.0),
             exogenous: tuple | None = None) -> np.ndarray:  # fmt: skip
        """``[z, theta, w, q]`` one step on, for the thrust integrals ``zint``, ``mint`` (N s,
        N m s) and equation noise (impulses, N s and N m s).

        ``exogenous`` (validation on a log): ``(cphi0, cphi1, zx0, zx1)``, the cosine of the
        logged roll at both ends of the step and the logged surge and sway part of the depth
        rate, ``-sin(theta) u + cos(theta) sin(phi) v``, there; default level, no surge or sway.
        The logs' cross-coupling impulses are added to ``zint`` and ``mint`` by the caller.
        """
        p = self.values
        z0, th0, w0, q0 = x
        cphi0, cphi1, zx0, zx1 = (1.0, 1.0, 0.0, 0.0) if exogenous is None else exogenous
        mq = self.inertia_y - p["M_qdot"]
        mz = self.mass - p["Z_wdot"]
        h2 = 0.5 * dt

        def dq(q: float) -> float:
            return (p["M_q"] + p["M_q|q|"] * abs(q)) * q

        def dw(w: float) -> float:
            return (p["Z_w"] + p["Z_w|w|"] * abs(w)) * w

        rest = (mint - h2 * dq(q0) - h2 * p["K_theta"] * math.sin(th0)
                + h2 * p["x_B_B"] * math.cos(th0) * cphi0 + noise[1])  # fmt: skip
        q1 = q0
        for _ in range(50):  # Newton on the implicit pitch step
            th1 = th0 + h2 * (q0 + q1)
            f = (
                mq * (q1 - q0)
                + h2 * dq(q1)
                + h2 * p["K_theta"] * math.sin(th1)
                - h2 * p["x_B_B"] * math.cos(th1) * cphi1
                - rest
            )
            df = (
                mq
                + h2 * (p["M_q"] + 2.0 * p["M_q|q|"] * abs(q1))
                + h2 * h2 * (p["K_theta"] * math.cos(th1) + p["x_B_B"] * math.sin(th1) * cphi1)
            )
            step = f / df
            q1 -= step
            if abs(step) < 1e-15 * (1.0 + abs(q1)):
                break
        th1 = th0 + h2 * (q0 + q1)
        c0, c1 = math.cos(th0) * cphi0, math.cos(th1) * cphi1
        rest = zint - h2 * dw(w0) - h2 * p["B_minus_W"] * (c0 + c1) + noise[0]
        w1 = w0
        for _ in range(50):
            f = mz * (w1 - w0) + h2 * dw(w1) - rest
            df = mz + h2 * (p["Z_w"] + 2.0 * p["Z_w|w|"] * abs(w1))
            step = f / df
            w1 -= step
            if abs(step) < 1e-15 * (1.0 + abs(w1)):
                break
        z1 = z0 + h2 * (c0 * w0 + zx0 + c1 * w1 + zx1)
        return np.array([z1, th1, w1, q1])

    def thrust_integrals(self, t0: np.ndarray, command: np.ndarray, dt: float,
                         substeps: int = 1) -> tuple[np.ndarray, float, float]:  # fmt: skip
        """Produced thrust at the end of a step from ``t0`` (produced, N) under ``command``
        (produced units), and the heave and pitch integrals over it (Simpson per substep)."""
        tc = self.time_constant
        if tc <= 0.0:
            tint = dt * command
            t1 = command.copy()
        else:
            h = dt / substeps
            tint = np.zeros(4)
            for i in range(substeps):
                a, m, b = (math.exp(-t / tc) for t in (i * h, (i + 0.5) * h, (i + 1) * h))
                tint += h / 6.0 * (6.0 * command + (t0 - command) * (a + 4.0 * m + b))
            t1 = command + (t0 - command) * math.exp(-dt / tc)
        return t1, float(self.thrust_map[2] @ tint), float(self.thrust_map[4] @ tint)


def _exogenous(tr: Trace, added_factor: float) -> tuple[np.ndarray, ...]:
    """Per step of a log: the cross-coupling impulses of heave (N s) and pitch (N m s) and the
    logged roll cosine and surge/sway depth rate at both ends (what :func:`simulate` takes
    from the log: the heave-pitch model does not predict surge, sway, roll and yaw)."""
    reg = regressors([tr], added_factor)
    lmap = tr.vehicle.thrust_map
    tint = thrust_integral(tr)
    heave_cross = reg["heave"].x[:, 0] - tint @ lmap[2]
    pitch_cross = reg["pitch"].x[:, 0] - tint @ lmap[4]
    s = tr.states
    phi, theta, u, v = s[:, 3], s[:, 4], s[:, 6], s[:, 7]
    zx = -np.sin(theta) * u + np.cos(theta) * np.sin(phi) * v
    return heave_cross, pitch_cross, np.cos(phi), zx


def simulate(plant: HeavePitchPlant, tr: Trace, start: int = 0, steps: int | None = None,
             gain: float = 1.0, exogenous: tuple | None = None) -> np.ndarray:  # fmt: skip
    """``[z, theta, w, q]`` of ``plant`` driven by the log's commands (times ``gain``) from the
    logged state at ``start``, for ``steps`` steps (default: to the end); ``(steps + 1, 4)``.

    ``exogenous`` (from :func:`_exogenous`): the logged surge, sway, roll and yaw motion and
    cross-coupling, taken from the log; default none (level, no surge or sway).
    """
    n = tr.steps - start if steps is None else steps
    cmd = tr.commands() * gain
    s = tr.states[start]
    x = np.array([s[2], s[4], s[8], s[10]])
    t = tr.thrust[start].copy()  # produced thrust now
    out = [x]
    for k in range(start, start + n):
        t, zint, mint = plant.thrust_integrals(t, cmd[k], tr.control_period, tr.substeps)
        exo = None
        if exogenous is not None:
            hc, pc, cphi, zx = exogenous
            zint, mint = zint + hc[k], mint + pc[k]
            exo = (cphi[k], cphi[k + 1], zx[k], zx[k + 1])
        x = plant.step(x, zint, mint, tr.control_period, exogenous=exo)
        out.append(x)
    return np.array(out)


def synthetic_log(values: Mapping[str, float], steps: int = 600, seed: int = 0,
                  noise: tuple[float, float] = (0.0, 0.0), excitation: bool = True,
                  control_period: float = 0.1,
                  vehicle: VehicleParams | None = None) -> dict[str, Any]:  # fmt: skip
    """A log of :class:`HeavePitchPlant` with known parameters ``values``, in the log format.

    A PD on the true depth and pitch holds the vehicle at 2.5 m; with ``excitation`` random
    steps in heave force and pitch moment excite it. ``noise`` is the standard deviation of a
    random force and moment impulse per step (N s, N m s): equation error, which least
    squares' standard errors describe. The true state has ``z, theta, w, q`` only.
    """
    from rov_gym.baselines.linearize import heave_allocation, pitch_allocation

    v = vehicle or VehicleParams()
    plant = HeavePitchPlant.of(v, values)
    gain = plant.values["thrust_gain"]
    rng = np.random.default_rng(seed)
    dt, limit = control_period, v.thrust_limit
    a_z, a_m = np.zeros(4), np.zeros(4)
    a_z[[2, 3]], a_m[[2, 3]] = heave_allocation(v), pitch_allocation(v)
    trim = a_z * plant.values["B_minus_W"] / gain  # the heave force that cancels B - W
    heave = 30.0 * ExcitedPD._telegraph(rng, steps, dt) if excitation else np.zeros(steps)
    moment = 6.0 * ExcitedPD._telegraph(rng, steps, dt) if excitation else np.zeros(steps)
    x = np.array([2.5, 0.0, 0.0, 0.0])
    t = gain * trim.copy()  # produced, starting at trim
    states, thrusts, actions = [], [t.copy()], []
    for k in range(steps):
        states.append(x)
        force = 60.0 * (2.5 - x[0]) - 180.0 * x[2] + heave[k]
        mom = -20.0 * x[1] - 10.0 * x[3] + moment[k]
        cmd = np.clip(trim + a_z * force + a_m * mom, -limit, limit)
        actions.append(cmd[2:4] / limit)
        t, zint, mint = plant.thrust_integrals(t, gain * cmd, dt)
        nz = noise[0] * rng.standard_normal() if noise[0] else 0.0
        nm = noise[1] * rng.standard_normal() if noise[1] else 0.0
        x = plant.step(x, zint, mint, dt, (nz, nm))
        thrusts.append(t.copy())
    states.append(x)
    full = np.zeros((steps + 1, 12))
    full[:, [2, 4, 8, 10]] = np.array(states)
    thrusts = np.array(thrusts)
    time = dt * np.arange(1, steps + 1)
    meta = _synthetic_meta(v, seed, steps, control_period, thrusts[0])
    return {
        "time": time,
        "depth": full[1:, 2],
        "depth_ref": np.full(steps, 2.5),
        "pitch": full[1:, 4],
        "thrust": thrusts[1:],
        "actions": np.array(actions),
        "rewards": np.zeros(steps),
        "observations": np.zeros((steps + 1, 33)),
        "states": full,
        "meta": meta,
    }


def _synthetic_meta(
    v: VehicleParams, seed: int, steps: int, control_period: float, thrust0: np.ndarray
) -> dict[str, Any]:
    """The ``meta`` of :func:`synthetic_log`: ``steps`` periods of ``control_period`` (s)
    from a hold at 2.5 m with thrust ``thrust0`` (N)."""
    return {
        "format": LOG_FORMAT,
        "format_version": LOG_FORMAT_VERSION,
        "seed": seed,
        "n_steps": steps,
        "steps": steps,
        "terminated": False,
        "termination_reason": "",
        "start": {"time": 0.0, "depth": 2.5, "depth_ref": 2.5, "thrust": thrust0.tolist()},
        "env_kwargs": {
            "control_period": control_period,
            "episode_duration": steps * control_period,
        },
        "control_period": control_period,
        "substeps": 1,
        "actuation_delay": 0.0,
        "action_mode": "vertical",
        "thrust_limit": v.thrust_limit,
        "thruster_time_constant": v.thruster_time_constant,
        "agent": "synthetic",
        "scenario": "synthetic",
    }


def validate(ident: Identified, traces: Sequence[Trace], horizon: int = 20) -> dict[str, Any]:
    """Depth (and pitch) errors of the identified and the nominal model on held-out logs.

    ``open_loop``: the model driven by the logged commands over the whole episode from the
    logged initial state; ``ahead``: ``horizon`` steps (the MPC's 2 s) from every 10th
    logged state. RMS over all steps and episodes. The surge, sway, roll and yaw motion
    (and the small couplings through them) are taken from the log.
    """
    if not traces:
        return {"episodes": 0}
    v0 = traces[0].vehicle
    models = {
        "identified": (HeavePitchPlant.of(v0, ident.values), ident.values["thrust_gain"]),
        "nominal": (HeavePitchPlant.of(v0), 1.0),
    }
    out: dict[str, Any] = {"episodes": len(traces), "horizon_steps": horizon,
                           "files": [str(t.path.name) for t in traces]}  # fmt: skip
    factors = {"identified": ident.values["Z_wdot"] / v0.added_mass[2], "nominal": 1.0}
    for label, (plant, gain) in models.items():
        ol_z, ol_th, ah_z = [], [], []
        for tr in traces:
            exo = _exogenous(tr, factors[label])
            sim = simulate(plant, tr, gain=gain, exogenous=exo)
            ol_z.append(sim[:, 0] - tr.states[:, 2])
            ol_th.append(sim[:, 1] - tr.states[:, 4])
            for k in range(0, tr.steps - horizon, 10):
                s = simulate(plant, tr, start=k, steps=horizon, gain=gain, exogenous=exo)
                ah_z.append(s[-1, 0] - tr.states[k + horizon, 2])
        out[label] = {
            "depth_rms_open_loop": float(np.sqrt(np.mean(np.concatenate(ol_z) ** 2))),
            "pitch_rms_open_loop_deg": float(np.degrees(np.sqrt(np.mean(np.concatenate(ol_th) ** 2)))),
            "depth_rms_ahead": float(np.sqrt(np.mean(np.square(ah_z)))),
        }  # fmt: skip
    return out
