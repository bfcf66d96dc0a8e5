"""The identification: every equation fitted, the parameters' identifiability, the mismatch
factors against the nominal vehicle and the identified vehicle (package docstring)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rov_gym.baselines.identified import SysIdError
from rov_gym.baselines.sysid.logs import Trace
from rov_gym.baselines.sysid.regression import (
    fossen_parameters,
    least_squares,
    nominal_parameters,
    regressors,
)
from rov_gym.vehicle import VehicleParams

#: A parameter whose standard error exceeds this share of its nominal magnitude is
#: reported as not identifiable.
IDENTIFIABLE_SE = 0.10
#: Heave speed (m/s) at which the damping factor's combination is reported: the cruise speed.
CRUISE_SPEED = 0.1


@dataclass
class Identified:
    """The fitted parameters, their factors against the nominal vehicle, and the fits."""

    values: dict
    se: dict
    nominal: dict
    identifiable: dict
    factors: dict
    fits: dict
    vehicle: VehicleParams
    """The identified plant in produced-thrust units (thrust_limit scaled by the gain)."""
    notes: list = field(default_factory=list)


def identify(traces: Sequence[Trace]) -> Identified:
    """Fit every equation on ``traces`` and derive the mismatch factors (module docstring)."""
    if not traces:
        raise SysIdError("no episodes to fit")
    nominal_v = traces[0].vehicle
    for tr in traces[1:]:
        if tr.vehicle != nominal_v:
            raise SysIdError(
                f"{tr.path}: logged with another nominal vehicle than {traces[0].path}"
            )
    # pass 1 with the nominal added mass in the small cross terms, pass 2 with it scaled by
    # the heave fit's factor (the Munk moment (X_udot - Z_wdot) w u reaches 1-2 N m)
    factor = 1.0
    for _ in range(2):
        regs = regressors(traces, factor)
        fits = {eq: fossen_parameters(least_squares(reg, eq), reg) for eq, reg in regs.items()}
        z_wdot = float(fits["heave"].theta[0])
        factor = z_wdot / nominal_v.added_mass[2] if z_wdot < 0.0 else 1.0
    values, se = {}, {}
    for fit in fits.values():
        for name, th, s in zip(fit.names, fit.theta, fit.se):
            values[name], se[name] = float(th), float(s)
    nominal = nominal_parameters(nominal_v)
    # a parameter is identifiable when its standard error is small against its nominal size
    scale = {k: abs(v) for k, v in nominal.items()}
    scale["x_B_B"] = 0.05 * abs(nominal["K_theta"])  # nominal 0: 5 cm of lever, a gross offset
    identifiable = {k: bool(se[k] <= IDENTIFIABLE_SE * scale[k]) for k in values}
    notes = []
    for k in ("Z_wdot", "M_qdot"):
        if identifiable[k] and values[k] > 0.0:
            identifiable[k] = False
            notes.append(f"{k} came out positive ({values[k]:.3g}): not physical, not used")
    for k in ("Z_w", "Z_w|w|", "M_q", "M_q|q|", "K_theta"):
        if identifiable[k] and values[k] < 0.0:
            identifiable[k] = False
            notes.append(f"{k} came out negative ({values[k]:.3g}): not physical, not used")
    factors = _factors(values, se, fits, nominal, identifiable, nominal_v)
    vehicle = _identified_vehicle(nominal_v, values, identifiable, factors)
    return Identified(values, se, nominal, identifiable, factors, fits, vehicle, notes)


def _factor(value: float | None, err: float | None, seen: str, unseen: str) -> dict:
    """One mismatch factor's entry: its value and standard error (``None``: not
    identifiable), the terms it is seen through and those it is not."""
    return {
        "value": None if value is None else float(value),
        "se": None if err is None else float(err),
        "identifiable": value is not None,
        "seen_through": seen,
        "not_seen": unseen,
    }


def _damping_factor(values: dict, fits: dict, nominal: dict, ok: dict) -> dict:
    """One damping factor for the heave and pitch terms: the best linear unbiased
    combination of their ratios to nominal (generalized least squares with their
    covariance)."""
    names = [k for k in ("Z_w", "Z_w|w|", "M_q", "M_q|q|") if ok[k]]
    if not names:
        return _factor(None, None, "no damping term identifiable", "every damping term")
    ratios = np.array([values[k] / nominal[k] for k in names])
    cov = np.zeros((len(names), len(names)))
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            fa = "heave" if a.startswith("Z") else "pitch"
            fb = "heave" if b.startswith("Z") else "pitch"
            if fa == fb:
                fit = fits[fa]
                ia, ib = fit.names.index(a), fit.names.index(b)
                cov[i, j] = fit.cov[ia, ib] / (nominal[a] * nominal[b])
    w = np.linalg.solve(cov, np.ones(len(names)))
    value = float(w @ ratios / w.sum())
    return _factor(value, float(1.0 / math.sqrt(w.sum())), ", ".join(names),
        "surge, sway, roll and yaw damping" + (
            "" if len(names) == 4 else
            f"; {', '.join(sorted(set(['Z_w', 'Z_w|w|', 'M_q', 'M_q|q|']) - set(names)))} not identifiable"))  # fmt: skip


def _factors(values: dict, se: dict, fits: dict, nominal: dict, ok: dict,
             v: VehicleParams) -> dict:  # fmt: skip
    out: dict[str, dict] = {}
    # added mass: the heave term (M_qdot is 2.5 % of the pitch inertia: a weak check)
    if ok["Z_wdot"]:
        out["added_mass"] = _factor(
            values["Z_wdot"] / nominal["Z_wdot"], se["Z_wdot"] / abs(nominal["Z_wdot"]),
            "Z_wdot (heave)", "X_udot, Y_vdot, K_pdot, N_rdot")  # fmt: skip
    else:
        out["added_mass"] = _factor(
            None,
            None,
            "Z_wdot (heave): not identifiable",
            "X_udot, Y_vdot, K_pdot, N_rdot",
        )
    out["damping"] = _damping_factor(values, fits, nominal, ok)
    # buoyancy from B - W and the known weight
    b = v.weight + values["B_minus_W"]
    if ok["B_minus_W"]:
        out["buoyancy"] = _factor(
            b / v.buoyancy, se["B_minus_W"] / v.buoyancy, "B - W (heave)", "-"
        )
    else:
        out["buoyancy"] = _factor(None, None, "B - W (heave): not identifiable", "-")
    # centre of buoyancy: K_theta = -z_B B, with B from heave
    bg0 = -v.center_of_buoyancy[2]
    if ok["K_theta"] and ok["B_minus_W"] and bg0 != 0.0:
        f = values["K_theta"] / (b * bg0)
        rel = math.hypot(se["K_theta"] / values["K_theta"], se["B_minus_W"] / b)
        out["center_of_buoyancy"] = _factor(
            f, abs(f) * rel, "z_B from K_theta = -z_B B (pitch) and B (heave)",
            "x_B, y_B (zero nominally; x_B B is fitted as a moment offset)")  # fmt: skip
    else:
        out["center_of_buoyancy"] = _factor(
            None, None, "K_theta (pitch): not identifiable", "x_B, y_B"
        )
    if ok["thrust_gain"]:
        out["thrust_gain"] = _factor(
            values["thrust_gain"], se["thrust_gain"],
            "produced against commanded thrust (T3, T4)", "T1, T2 (not commanded in vertical mode)")  # fmt: skip
    else:
        out["thrust_gain"] = _factor(None, None, "not identifiable (no commands)", "-")
    return out


def _identified_vehicle(v: VehicleParams, values: dict, ok: dict, factors: dict) -> VehicleParams:
    """The nominal vehicle with the identified values, in produced-thrust units."""
    fa = factors["added_mass"]["value"] or 1.0
    fd = factors["damping"]["value"] or 1.0
    added = [a * fa for a in v.added_mass]
    if ok["Z_wdot"]:
        added[2] = values["Z_wdot"]
    if ok["M_qdot"]:
        added[4] = values["M_qdot"]
    lin = [d * fd for d in v.linear_damping]
    quad = [d * fd for d in v.quadratic_damping]
    for name, arr, i in (
        ("Z_w", lin, 2),
        ("Z_w|w|", quad, 2),
        ("M_q", lin, 4),
        ("M_q|q|", quad, 4),
    ):
        if ok[name]:
            arr[i] = values[name]
    buoyancy = v.weight + values["B_minus_W"] if ok["B_minus_W"] else v.buoyancy
    cb = list(v.center_of_buoyancy)
    if ok["K_theta"]:
        cb[2] = -values["K_theta"] / buoyancy
    if ok["x_B_B"]:
        cb[0] = values["x_B_B"] / buoyancy
    gain = values["thrust_gain"] if ok["thrust_gain"] else 1.0
    return v.replace(added_mass=tuple(added), linear_damping=tuple(lin),
                     quadratic_damping=tuple(quad), buoyancy=buoyancy,
                     center_of_buoyancy=tuple(cb), thrust_limit=v.thrust_limit * gain,
                     thrust_gain=1.0)  # fmt: skip
