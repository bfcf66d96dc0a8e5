"""The ablation command: one family per variant, shared runs, curves with seed bands."""

from __future__ import annotations

import json

import pytest

from rov_gym.train import ablation
from rov_gym.train.plotting import family_curves, plot_seed_bands

TINY = ["n_envs=2", "n_steps=32", "batch_size=32", "n_epochs=1", "policy_kwargs={net_arch: [8]}"]


@pytest.mark.slow  # six short training runs, each evaluated on ten full episodes
def test_variants_train_once_share_runs_and_plot(tmp_path, monkeypatch):
    calls = []
    from rov_gym.train import cli

    real = cli.main
    monkeypatch.setattr(cli, "main", lambda argv: calls.append(argv) or real(argv))
    out = tmp_path / "abl"
    kw = dict(workers=1, eval_freq=64, scenario=None, extra=TINY)
    action = ablation.run_ablation("ppo", "action", [0, 1], 128, out, **kw)
    assert list(action["variants"]) == list(ablation.SUSPECTS["action"])
    for variant in action["variants"].values():
        runs = variant["runs"]
        assert sorted(runs) == ["0", "1"]
        assert all([c[0] for c in r["curve"]] == [64, 128] for r in runs.values())
        assert all(r["best"] <= r["final"] for r in runs.values())
    # each variant ran with its own transforms, not those the YAML names
    configs = [json.loads(p.read_text()) for p in (out / "ppo").glob("cfg-*/seed_0/config.json")]
    wrappers = {tuple(w["name"] for w in c["hyperparams"]["env_wrapper"]) for c in configs}
    assert wrappers == {
        ("DiscountedTermination", "RewardScale"),
        ("TrimAction", "DiscountedTermination", "RewardScale"),
    }
    assert all(c["hyperparams"]["normalize"] == {"norm_obs": True, "norm_reward": False}
               for c in configs)  # fmt: skip
    assert len(calls) == 2
    # "observation" shares its trimmed variant with "action": one new variant trains
    ablation.run_ablation("ppo", "observation", [0, 1], 128, out, **kw)
    assert len(calls) == 3
    path = ablation.plot(action, tmp_path / "action.png", {"pd": 1.0})
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    folder = action["variants"]["+-20 N about the trim"]["folder"]
    curves = family_curves(folder)
    assert len(curves) == 2 and [t for t, _ in curves[0]] == [64, 128]
    png = plot_seed_bands({"trim": curves}, tmp_path / "fam.png", "family")
    assert png.stat().st_size > 10_000


def test_seed_bands_cut_runs_to_their_common_evaluations(tmp_path):
    for k, costs in enumerate(([3.0, 2.0, 1.0], [4.0, 1.5])):  # the second run stopped early
        run = tmp_path / "fam" / f"seed_{k}"
        run.mkdir(parents=True)
        rows = [{"timesteps": 100 * (i + 1), "cost": c} for i, c in enumerate(costs)]
        (run / "evaluations.json").write_text(json.dumps(rows))
    curves = family_curves(tmp_path / "fam")
    assert curves == [[(100, 3.0), (200, 2.0), (300, 1.0)], [(100, 4.0), (200, 1.5)]]
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    png = plot_seed_bands({"fam": curves}, tmp_path / "fam.png", "t", {"pd": 2.5})
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.get_fignums()  # the figure was closed
