"""What ``rov-sysid`` writes: ``identified.json`` (:func:`identified_document`, read back by
:func:`rov_gym.baselines.identified.vehicle_from_identified`) and its text summary."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from rov_gym.baselines.identified import IDENTIFIED_FORMAT, IDENTIFIED_VERSION
from rov_gym.baselines.sysid.fit import Identified
from rov_gym.baselines.sysid.regression import HEAVE_PARAMS, PITCH_PARAMS, THRUST_PARAMS


def identified_document(ident: Identified, validation: dict, info: Mapping[str, Any]) -> dict:
    """``identified.json`` as a dict (parameters, factors, fits, validation, vehicle)."""
    from dataclasses import asdict

    units = {n: (what, unit) for n, what, unit in HEAVE_PARAMS + PITCH_PARAMS + THRUST_PARAMS}
    params = {}
    for name, value in ident.values.items():
        nom = ident.nominal[name]
        params[name] = {
            "value": value,
            "se": ident.se[name],
            "nominal": nom,
            "ratio_to_nominal": value / nom if nom != 0.0 else None,
            "identifiable": ident.identifiable[name],
            "what": units[name][0],
            "unit": units[name][1],
        }
    fits = {
        eq: {"rows": f.rows, "residual_rms": f.residual_rms, "r2": f.r2,
             "condition_number": f.condition,
             "residual_unit": {"heave": "N s", "pitch": "N m s", "thrust": "N"}[eq]}
        for eq, f in ident.fits.items()
    }  # fmt: skip
    return {
        "format": IDENTIFIED_FORMAT,
        "format_version": IDENTIFIED_VERSION,
        **dict(info),
        "regressor": "Fossen's heave and pitch equations integrated over each step, with the "
        "true state (info['state']) and the produced thrust (info['thrust']) of "
        "the logs; linear least squares per equation",
        "factors": ident.factors,
        "parameters": params,
        "not_identifiable": sorted(k for k, ok in ident.identifiable.items() if not ok),
        "notes": ident.notes,
        "fit": fits,
        "validation": validation,
        "vehicle_units": "produced thrust: thrust_limit is the thrusters' limit times the "
        "identified thrust gain, thrust_gain is 1",
        "vehicle": json.loads(json.dumps(asdict(ident.vehicle))),
    }


def summary(doc: Mapping[str, Any]) -> str:
    """A short text table of the factors, the fits and the validation."""
    lines = ["factor               value     se        seen through"]
    for key, f in doc["factors"].items():
        if f["value"] is None:
            lines.append(f"{key:20s} not identifiable ({f['seen_through']})")
        else:
            lines.append(f"{key:20s} {f['value']:<9.4f} {f['se']:<9.2g} {f['seen_through']}")
    lines.append("parameter            value        se         nominal")
    for key, p in doc["parameters"].items():
        flag = "" if p["identifiable"] else "  (not identifiable)"
        lines.append(f"{key:20s} {p['value']:<12.5g} {p['se']:<10.3g} {p['nominal']:<10.5g}{flag}")
    for eq, f in doc["fit"].items():
        lines.append(f"fit {eq:6s}: {f['rows']} rows, residual RMS {f['residual_rms']:.3g} "
                     f"{f['residual_unit']}, R^2 {f['r2']:.6f}")  # fmt: skip
    val = doc["validation"]
    if val.get("episodes"):
        for label in ("identified", "nominal"):
            v = val[label]
            lines.append(
                f"validation {label:10s}: depth RMS open loop {v['depth_rms_open_loop']:.4g} m, "
                f"{val['horizon_steps']} steps ahead {v['depth_rms_ahead']:.4g} m, pitch RMS "
                f"open loop {v['pitch_rms_open_loop_deg']:.3g} deg ({val['episodes']} held-out)"
            )
    return "\n".join(lines)
