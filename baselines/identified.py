"""The ``identified.json`` format that ``rov-sysid`` writes and an MPC reads as its model.

A controller (:mod:`rov_gym.baselines.offset_free`) imports this module, not the
identification package (:mod:`rov_gym.baselines.sysid`, its CLI and its fit): it holds the
format's name and version, the error both sides raise, and the reader,
:func:`vehicle_from_identified`. The writer is
:func:`rov_gym.baselines.sysid.report.identified_document`.
"""

from __future__ import annotations

import os
from pathlib import Path

from rov_gym.datafile import read_json
from rov_gym.vehicle import VehicleParams

#: The result format.
IDENTIFIED_FORMAT = "rov-sysid-identified"
IDENTIFIED_VERSION = 1


class SysIdError(ValueError):
    """An identification that cannot be done: bad logs, too little excitation, bad options."""


def vehicle_from_identified(path: str | os.PathLike) -> VehicleParams:
    """The identified plant of an ``identified.json`` (or its folder), for an MPC's model.

    In produced-thrust units (module docstring of :mod:`rov_gym.baselines.offset_free`).
    """
    path = Path(path)
    if path.is_dir():
        path = path / "identified.json"
    doc = read_json(path, SysIdError)
    if not isinstance(doc, dict) or doc.get("format") != IDENTIFIED_FORMAT:
        raise SysIdError(f"{path}: not an identified.json written by rov-sysid")
    if doc.get("format_version") != IDENTIFIED_VERSION:
        raise SysIdError(f"{path}: format version {doc.get('format_version')!r}, this reads "
                         f"{IDENTIFIED_VERSION}")  # fmt: skip
    try:
        return VehicleParams.from_mapping(doc["vehicle"])
    except (KeyError, TypeError, ValueError) as exc:
        raise SysIdError(f"{path}: its 'vehicle' is not a valid vehicle: {exc}") from None
