"""Sample-efficiency and wall-time figures: curves read from runs, seed bands, the command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rov_gym.eval.efficiency import band, main, read_family, read_run

SHIPPED = Path(__file__).resolve().parent.parent / "eval" / "agents"


def _run(folder: Path, costs: list[float], seed: int, env_kwargs: dict | None = None) -> Path:
    (folder / "best").mkdir(parents=True)
    meta = {"env_kwargs": env_kwargs or {}, "seed": seed,
            "evaluation": {"cost": min(costs), "timesteps": 100, "seeds": [900, 901]}}  # fmt: skip
    (folder / "best" / "metadata.json").write_text(json.dumps(meta))
    rows = [{"timesteps": 100 * (i + 1), "cost": c, "wall_time": 10.0 * (i + 1) + seed}
            for i, c in enumerate(costs)]  # fmt: skip
    (folder / "evaluations.json").write_text(json.dumps(rows))
    return folder


def test_a_family_of_run_folders_gives_median_and_band_cut_to_common_evaluations(tmp_path):
    fam = tmp_path / "fam"
    _run(fam / "seed_0", [3.0, 2.0, 1.0, 0.5], 0)
    _run(fam / "seed_1", [5.0, 1.0, 2.0], 1)
    _run(fam / "seed_2", [4.0, 3.0, 0.5], 2)
    f = read_family(fam)
    assert f.name == "fam" and len(f.runs) == 3 and all(r.curve for r in f.runs)
    assert f.seeds == [900, 901]
    x, med, lo, hi = band(f.runs, "steps")
    assert x.tolist() == [100.0, 200.0, 300.0]  # the fourth evaluation only seed_0 has
    assert med.tolist() == [4.0, 2.0, 1.0] and lo.tolist() == [3.0, 1.0, 0.5]
    assert hi.tolist() == [5.0, 3.0, 2.0]
    x, _, _, _ = band(f.runs, "wall")
    assert x.tolist() == [11.0, 21.0, 31.0]  # the runs' median wall time (10 k + seed)


def test_a_shipped_agent_without_curve_is_one_point_from_its_metadata():
    run, meta = read_run(SHIPPED / "ppo" / "seed_0")
    assert not run.curve and run.cost.tolist() == [meta["evaluation"]["cost"]]
    assert run.steps.tolist() == [float(meta["evaluation"]["timesteps"])]
    assert run.wall.tolist() == [meta["training"]["wall_time_s"]]


def test_the_command_writes_both_figures_and_refuses_a_folder_without_runs(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    fam = tmp_path / "fam"
    for k in (0, 1):
        _run(fam / f"seed_{k}", [2.0, 1.0 + k], k)
    single = _run(tmp_path / "one", [3.0, 1.5], 0)
    out = tmp_path / "figures"
    out.mkdir()
    assert main([str(fam), str(single), "--out", str(out), "--no-baselines"]) == 0
    for name in ("sample_efficiency.png", "wall_time.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a family folder" in err


def test_pd_and_mpc_lines_are_costs_on_the_evaluation_env(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    import rov_gym.train.plotting as plotting
    from rov_gym.eval import efficiency

    seen = []

    def fake(scenario=None, seeds=(), env_kwargs=None):
        seen.append((list(seeds), env_kwargs))
        return {"pd": 1.0, "mpc": 0.2}

    monkeypatch.setattr(plotting, "baseline_costs", fake)
    fam = tmp_path / "fam"
    _run(fam / "seed_0", [2.0, 1.0], 0, {"episode_duration": 7.0})
    _run(tmp_path / "other" / "seed_0", [2.0, 1.0], 0, {})
    families = [read_family(fam), read_family(tmp_path / "other")]
    efficiency.plot(families, tmp_path)
    # two training envs: two panels, each with its own PD and MPC lines
    assert seen == [([900, 901], {"episode_duration": 7.0}), ([900, 901], {})]
    assert np.isfinite(families[0].runs[0].wall).all()
