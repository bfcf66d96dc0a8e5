"""The kernel's layout tables: offsets generated in order, packers that fill every field."""

from __future__ import annotations

import numpy as np
import pytest

from rov_gym import kernel, kernel_layout
from rov_gym.config import TaskConfig
from rov_gym.vehicle import VehicleParams

TABLES = {
    "P_": kernel_layout.PLANT,
    "S_": kernel_layout.STATE,
    "O_": kernel_layout.OUT,
    "C_": kernel_layout.TASK,
}


@pytest.mark.parametrize("prefix", sorted(TABLES))
def test_offsets_follow_the_table_without_gaps_or_overlaps(prefix: str) -> None:
    table = TABLES[prefix]
    at = 0
    for name, size, meaning in table:
        assert getattr(kernel_layout, prefix + name) == at, name
        assert getattr(kernel, prefix + name) == at, name  # the kernel reads the same names
        assert meaning
        at += size
    totals = {"P_": "N_PLANT", "S_": "N_SIM", "O_": "N_OUT"}
    if prefix in totals:
        assert getattr(kernel_layout, totals[prefix]) == at


def test_offsets_refuse_a_repeated_name_and_an_inner_variable_field() -> None:
    with pytest.raises(ValueError, match="twice"):
        kernel_layout.offsets((("A", 1, "a"), ("A", 2, "a again")))
    with pytest.raises(ValueError, match="last field"):
        kernel_layout.offsets((("A", 0, "tail"), ("B", 1, "b")))


def test_pack_places_values_and_refuses_unknown_or_oversized_fields() -> None:
    table = (("A", 1, "a"), ("B", 3, "b"), ("T", 0, "tail"))
    row = kernel_layout.pack(table, {"B": [1.0, 2.0], "T": [5.0, 6.0]}, 6)
    np.testing.assert_array_equal(row, [0.0, 1.0, 2.0, 0.0, 5.0, 6.0])
    with pytest.raises(KeyError, match="Z"):
        kernel_layout.pack(table, {"Z": 1.0}, 6)
    with pytest.raises(ValueError, match="holds 3"):
        kernel_layout.pack(table, {"B": [1.0, 2.0, 3.0, 4.0]}, 6)


def test_plant_vector_fills_the_named_fields() -> None:
    p = VehicleParams()
    c = kernel_layout.plant_vector(p)
    assert c.shape == (kernel_layout.N_PLANT,)
    assert c[kernel_layout.P_M] == p.mass
    j = c[kernel_layout.P_J : kernel_layout.P_J + 9].reshape(3, 3)
    r = c[kernel_layout.P_R : kernel_layout.P_R + 9].reshape(3, 3)
    np.testing.assert_allclose(j @ r, np.eye(3), atol=1e-12)
    gl = c[kernel_layout.P_GL : kernel_layout.P_GL + 24].reshape(6, 4)
    np.testing.assert_array_equal(gl, np.asarray(p.thrust_map) * p.thrust_gain)
    assert c[kernel_layout.P_GAIN] == p.thrust_gain


def test_task_constants_fill_the_named_fields() -> None:
    config = TaskConfig.from_kwargs(
        substeps=3, action_mode="all", actuation_delay=0.2,
        current={"velocity": (0.1, -0.2, 0.05), "gauss_markov_std": 0.03},
    )  # fmt: skip
    cfg = config.kernel_constants()
    L = kernel_layout
    assert cfg.shape == (L.n_cfg(3),)
    assert cfg[L.C_H] == pytest.approx(0.1 / 3)
    assert (cfg[L.C_SUBSTEPS], cfg[L.C_DELAY], cfg[L.C_NACT]) == (3.0, 2.0, 4.0)
    np.testing.assert_array_equal(cfg[L.C_ACTIVE : L.C_ACTIVE + 4], [0, 1, 2, 3])
    np.testing.assert_array_equal(cfg[[L.C_VN, L.C_VE, L.C_VD]], [0.1, -0.2, 0.05])
    assert cfg[L.C_GM] == 1.0 and cfg[L.C_GM_STD] == 0.03
    tc = config.vehicle.thruster_time_constant
    h = 0.1 / 3
    np.testing.assert_allclose(
        cfg[L.C_DECAYS :], np.exp(-np.array([0, 0.5, 1, 1, 1.5, 2, 2, 2.5, 3]) * h / tc)
    )
