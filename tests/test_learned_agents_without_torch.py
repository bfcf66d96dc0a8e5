"""Learned agents scored where torch and stable-baselines3 cannot be imported.

The leaderboard's install (``rov-gym[eval]``) has no torch: a child Python whose import
system refuses ``torch`` and ``stable_baselines3`` loads every shipped family and a
user's agent directory through the leaderboard, and must give the actions and the
figures this process gives with torch at hand, bit for bit.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from rov_gym.eval.names import SHIPPED_DIR

pytest.importorskip("stable_baselines3")

#: Installed in the child before anything else: ``import torch`` (and SB3) fails there.
BLOCK = """
import sys

class RefuseTorch:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "stable_baselines3"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, RefuseTorch())
"""

FAMILIES = sorted(p.name for p in SHIPPED_DIR.iterdir() if p.is_dir())
#: A short paper task: enough steps for the figures to depend on every action.
SCENARIO = "get_scenario('paper').with_overrides(episode_duration=8.0)"


def _observations() -> np.ndarray:
    """Observations of a few episodes' first steps (the same in both processes)."""
    import gymnasium as gym

    import rov_gym  # noqa: F401

    env = gym.make("PoseiBoT-Depth-v0")
    rng = np.random.default_rng(11)
    out = []
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        for _ in range(5):
            out.append(obs)
            obs, *_ = env.step(rng.uniform(-0.1, 0.1, 2).astype(np.float32))
    return np.array(out)


def _child(code: str, cwd: Path) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", BLOCK + textwrap.dedent(code)],
        cwd=cwd, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _figures(records: list[dict]) -> list[dict]:
    """The records without the timings (wall-clock, not results)."""
    return [{k: v for k, v in r.items() if "step_us" not in k} for r in records]


@pytest.fixture
def torch_actors(monkeypatch):
    """The leaderboard of this process acting through the actor read from the torch
    policy (``mlp_actor``), as it did when loading needed torch."""
    import rov_gym.eval.specs as specs
    import rov_gym.train.agent_io as agent_io
    from rov_gym.train.inference import mlp_actor

    plain = agent_io.load_agent

    def load_through_torch(path):
        agent = plain(path)
        torch_actor = mlp_actor(agent.metadata["algo"], agent.policy)
        assert torch_actor is not None and torch_actor is not agent._actor
        agent._actor = torch_actor
        return agent

    monkeypatch.setattr(agent_io, "load_agent", load_through_torch)
    monkeypatch.setattr(specs, "_LOADED", {})


def test_the_leaderboard_scores_learned_agents_without_torch_as_with_it(tmp_path, torch_actors):
    from rov_gym.eval.api import run
    from rov_gym.eval.specs import cached_agent
    from rov_gym.scenarios import get_scenario

    mine = tmp_path / "mine"  # a user's agent directory, scored by its path
    shutil.copytree(SHIPPED_DIR / "ppo-residual" / "seed_1", mine)
    obs = _observations()
    np.save(tmp_path / "obs.npy", obs)
    got = _child(
        f"""
        import json
        import numpy as np
        from rov_gym.eval.api import run
        from rov_gym.eval.specs import cached_agent, resolve_agents
        from rov_gym.scenarios import get_scenario

        obs = np.load("obs.npy")
        actions = {{}}
        for family in {FAMILIES!r}:
            for r in resolve_agents([family])[0].runs():
                agent = cached_agent(r.path)
                agent.reset()
                actions[r.path] = [agent.predict(o)[0].tolist() for o in obs]
        board = run(["sac", "ppo-randomized", {str(mine)!r}], scenarios=[{SCENARIO}],
                    seeds=[0, 1], progress=False, optimal="off")
        try:
            cached_agent({str(mine)!r}).predict(obs[0], deterministic=False)
            stochastic = "acted"
        except ImportError as e:
            stochastic = str(e)
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("torch", "stable_baselines3"))
        print(json.dumps({{"actions": actions, "records": board.to_records(),
                          "stochastic": stochastic, "loaded": loaded}}))
        """,
        tmp_path,
    )
    assert got["loaded"] == []  # neither was imported, nor half-imported
    from rov_gym.eval.specs import resolve_agents

    n_runs = 0
    for family in FAMILIES:
        for r in resolve_agents([family])[0].runs():
            agent = cached_agent(r.path)
            agent.reset()
            want = [agent.predict(o)[0].tolist() for o in obs]
            assert got["actions"][r.path] == want, r.path
            n_runs += 1
    assert n_runs == len(got["actions"]) >= 20  # every run of every shipped family
    board = run(["sac", "ppo-randomized", str(mine)],
                scenarios=[get_scenario("paper").with_overrides(episode_duration=8.0)],
                seeds=[0, 1], progress=False, optimal="off")  # fmt: skip
    assert _figures(got["records"]) == _figures(board.to_records())
    assert {r["agent"] for r in got["records"]} == {"sac", "ppo-randomized", "mine"}
    # acting stochastically needs the torch policy: refused in one line, naming the extra
    assert "rov-gym[train]" in got["stochastic"] and "\n" not in got["stochastic"]


def test_what_needs_torch_is_refused_without_it_in_one_line(tmp_path):
    import torch
    from safetensors.torch import load_file

    pt = tmp_path / "pt"  # the weights as model.pt: read with torch.load only
    shutil.copytree(SHIPPED_DIR / "ppo" / "seed_0", pt)
    torch.save(load_file(pt / "model.safetensors"), pt / "model.pt")
    (pt / "model.safetensors").unlink()
    import gymnasium as gym
    from stable_baselines3 import SAC

    from rov_gym.train.agent_io import save_agent

    sde = tmp_path / "sde"  # gSDE's clipped mean acts only through torch
    model = SAC("MlpPolicy", gym.make("PoseiBoT-Depth-v0"), use_sde=True,
                policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")  # fmt: skip
    save_agent(sde, algo="sac", model=model, vec_normalize=None, env_id="PoseiBoT-Depth-v0",
               env_kwargs={}, hyperparameters={}, seed=0, timesteps=0)  # fmt: skip
    got = _child(
        f"""
        import json
        from rov_gym.eval.specs import AgentRefused, AgentUnavailable, cached_agent
        out = {{}}
        for name, path in (("pt", {str(pt)!r}), ("sde", {str(sde)!r})):
            try:
                cached_agent(path)
                out[name] = "loaded"
            except (AgentRefused, AgentUnavailable) as e:
                out[name] = type(e).__name__ + ": " + str(e)
        print(json.dumps(out))
        """,
        tmp_path,
    )
    assert got["pt"].startswith("AgentRefused: ") and "model.pt" in got["pt"]
    assert "torch, which is not installed: pip install 'rov-gym[train]'" in got["pt"]
    assert got["sde"].startswith("AgentUnavailable: ") and str(sde) in got["sde"]
    assert "acts through torch" in got["sde"] and "pip install 'rov-gym[train]'" in got["sde"]
    assert "\n" not in got["pt"] + got["sde"]


def _extra(extras: dict, name: str) -> set[str]:
    """The requirement names of ``extras[name]``, its ``rov-gym[...]`` extras expanded."""
    out = set()
    for req in extras[name]:
        base = req.split(";")[0].strip()
        if base.startswith("rov-gym["):
            for inner in base[len("rov-gym[") : -1].split(","):
                out |= _extra(extras, inner.strip())
        else:
            out.add(base.split("[")[0].split(">")[0].split("=")[0].split("<")[0].strip().lower())
    return out


def test_the_leaderboards_extra_pulls_no_torch_and_all_still_has_it():
    tomllib = pytest.importorskip("tomllib")
    root = Path(__file__).resolve().parents[1]
    extras = tomllib.loads((root / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert not {"torch", "stable-baselines3"} & _extra(extras, "eval")
    assert {"torch", "stable-baselines3", "safetensors"} <= _extra(extras, "train")
    everything = set().union(
        *(_extra(extras, k) for k in extras if k not in ("all", "dev", "clients", "jax"))
    )
    assert _extra(extras, "all") == everything


def test_training_without_torch_is_refused_in_one_line_naming_the_extra(tmp_path):
    got = _child(
        f"""
        import contextlib, io, json
        from rov_gym.train.cli import main
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = main(["--algo", "ppo", "--timesteps", "1000", "--out", {str(tmp_path / "run")!r}])
        print(json.dumps({{"rc": rc, "err": err.getvalue()}}))
        """,
        tmp_path,
    )
    assert got["rc"] == 2 and got["err"].count("\n") == 1
    assert (
        "torch and stable_baselines3 are not installed: pip install 'rov-gym[train]'" in got["err"]
    )
    assert not (tmp_path / "run").exists()
