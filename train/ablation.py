"""Ablations of how the learner sees the task: one suspect at a time, several seeds, one figure.

The shipped learned agents lost to PD (SAC, TD3) or stayed far behind MPC (PPO), and two
suspects were documented without being tested to the end (docs/training.md): the scale of
the reward (a termination charges up to about 60,000 in one step) and the scale of the
action (tracking needs 1-5 N about a 2.15 N trim inside a +-100 N box). This command
trains one family per variant of a suspect, on the same budget and seeds, and plots their
learning curves (the task cost on the held-out seeds) with seed bands::

    python -m rov_gym.train.ablation --algo ppo --suspect reward --seeds 0-2 \
        --timesteps 6000000 --eval-freq 250000 --out runs/ablation
    python -m rov_gym.train.ablation --plot runs/ablation    # the figures again

Every variant is a ``rov-train`` run (:func:`rov_gym.train.training.run_seeds`) with the
algorithm's YAML settings, except that the transforms of :mod:`rov_gym.wrappers` named below
replace the YAML's ``env_wrapper`` (none: the raw task, as the env gives it) and the
normalization is :data:`BASE` unless the variant sets its own; the
summary (``OUT/<algo>-<suspect>.json``) holds each variant's final and best evaluations per
seed, and ``OUT/<algo>-<suspect>.png`` the curves (median over seeds, band min to max).
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rov_gym.atomic import atomic_write_json
from rov_gym.cli_args import SEED_FORMS, Parser, UsageError, exit_usage, integer, parse_seeds
from rov_gym.train.plotting import baseline_costs

PROG = "python -m rov_gym.train.ablation"
_TRIM = {"TrimAction": {"scale": 20.0}}
_REL = "RelativeObservation"
_DTERM = {"DiscountedTermination": {"gamma": 0.99}}

_SCALED = {"RewardScale": {"scale": 10.0}}
_LAG = "ThrustLagEstimate"
_INTEGRAL = "ErrorIntegral"
#: the errors, attitude, heave rate, rates and previous actions of the last 4 steps
_HISTORY = {"HistoryWindow": {"horizon": 4, "size": 8}}
_OBS_ONLY = {"normalize": {"norm_obs": True, "norm_reward": False}}
#: The normalization every variant starts from (observations and rewards, as the first
#: shipped settings did); a variant's overrides replace it. Fixed here, not read from the
#: YAML file, so that the ablation's runs stay what they were when the shipped settings move.
BASE = {"normalize": True}

#: Per suspect, the variants: name -> (env_wrapper list, other hyperparameter overrides).
SUSPECTS: dict[str, dict[str, tuple[list, dict]]] = {
    "reward": {
        "raw, normalized": ([], {}),
        "discounted termination, normalized": ([_DTERM], {}),
        "discounted termination, scaled 1/10": ([_DTERM, _SCALED], _OBS_ONLY),
    },
    # the action and observation suspects are tried once the reward is fixed: under the
    # normalized raw reward every variant learns from a signal of about 1e-4 (docs/training.md)
    "action": {
        "+-100 N about 0": ([_DTERM, _SCALED], _OBS_ONLY),
        "+-20 N about the trim": ([_TRIM, _DTERM, _SCALED], _OBS_ONLY),
    },
    "observation": {
        "absolute observation": ([_TRIM, _DTERM, _SCALED], _OBS_ONLY),
        "errors and increments": ([_TRIM, _REL, _DTERM, _SCALED], _OBS_ONLY),
    },
    # memory: what the MPC knows and a memoryless policy cannot see, appended to
    # the shipped transforms (train/ppo.yaml); trained on a randomized scenario (the memory
    # matters where a plant offset, a current or the thrusters' lag must be integrated)
    "memory": {
        "no memory (the shipped transforms)": ([_TRIM, _REL, _DTERM, _SCALED], _OBS_ONLY),
        "+ thrust-lag estimate": ([_TRIM, _REL, _DTERM, _SCALED, _LAG], _OBS_ONLY),
        "+ thrust lag, error integral": (
            [_TRIM, _REL, _DTERM, _SCALED, _LAG, _INTEGRAL],
            _OBS_ONLY,
        ),
        "+ thrust lag, error integral, history window": (
            [_TRIM, _REL, _DTERM, _SCALED, _LAG, _INTEGRAL, _HISTORY],
            _OBS_ONLY,
        ),
    },
    "all": {
        "raw": ([], {}),
        "trim action, relative observation, discounted termination": ([_TRIM, _REL, _DTERM], {}),
        "the shipped transforms (also rewards scaled 1/10)": (
            [_TRIM, _REL, _DTERM, _SCALED],
            _OBS_ONLY,
        ),
    },
}


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in text).strip("-").lower()


def run_ablation(algo: str, suspect: str, seeds: Sequence[int], timesteps: int, out: Path,
                 workers: int = 1, eval_freq: int | None = None, scenario: str | None = None,
                 extra: Sequence[str] = (), env_kwargs: str | None = None,
                 score: Sequence[str] = (), only: Sequence[int] | None = None,
                 score_agents: Sequence[str] = ("best", "final")) -> dict:  # fmt: skip
    """Train every variant of ``suspect``; write and return the summary.

    ``env_kwargs`` (JSON) goes to every run as ``--env-kwargs``; ``score`` names scenarios
    on which every run's ``best/`` and ``final/`` agents are scored afterwards, on the
    leaderboard's seeds (:func:`score_runs`; ``score_agents`` which of them). ``only``
    (indices into the suspect's variants) trains those alone and writes no summary: a
    later call without it finds their runs and trains nothing again.
    """
    from rov_gym.train import cli

    summary: dict[str, Any] = {"algo": algo, "suspect": suspect, "seeds": list(seeds),
                               "timesteps": timesteps, "variants": {}}  # fmt: skip
    for index, (name, (wrappers, overrides)) in enumerate(SUSPECTS[suspect].items()):
        if only is not None and index not in only:
            continue
        # a variant's runs live in a folder named by its settings: the suspects share
        # their common baseline instead of training it again
        key = json.dumps([wrappers, overrides, list(extra), scenario]
                         + ([json.loads(env_kwargs)] if env_kwargs else []), sort_keys=True)  # fmt: skip
        folder = out / algo / f"cfg-{hashlib.sha256(key.encode()).hexdigest()[:10]}"
        # the variant's transforms replace any the YAML file names (none: the raw task)
        hp = [f"env_wrapper={json.dumps(wrappers)}"]
        hp += [f"{k}={json.dumps(v)}" for k, v in {**BASE, **overrides}.items()] + list(extra)
        argv = ["--algo", algo, "--seeds", ",".join(map(str, seeds)), "--timesteps",
                str(timesteps), "--out", str(folder), "--workers", str(workers),
                "--no-progress", "--no-tensorboard", "--no-plot", "--eval-episodes", "30"]  # fmt: skip
        if eval_freq:
            argv += ["--eval-freq", str(eval_freq)]
        if scenario:
            argv += ["--scenario", scenario]
        if env_kwargs:
            argv += ["--env-kwargs", env_kwargs]
        argv += ["--hyperparams", *hp]
        if not all((folder / f"seed_{k}" / "final").exists() for k in seeds):
            if cli.main([*argv, "--force"] if folder.exists() else argv) != 0:
                raise RuntimeError(f"the variant {name!r} could not be trained: {argv}")
            atomic_write_json(folder / "variant.json", {"name": name, "settings": json.loads(key)})
        if only is not None:
            continue
        summary["variants"][name] = _collect(folder, seeds)
        if score:
            summary["variants"][name]["scores"] = score_runs(folder, seeds, score, score_agents)
    if only is None:
        atomic_write_json(out / f"{algo}-{suspect}.json", summary)
    return summary


#: The leaderboard's seeds on which :func:`score_runs` scores (its default 10).
SCORE_SEEDS = tuple(range(10))


def score_runs(folder: Path, seeds: Sequence[int], scenarios: Sequence[str],
               agents: Sequence[str] = ("best", "final")) -> dict:  # fmt: skip
    """The task cost of each run's ``best/`` and ``final/`` agent on each scenario.

    Returns ``{scenario: {"best": [cost per seed], "final": [...]}}`` (the ``agents``
    asked for), each cost the mean
    over :data:`SCORE_SEEDS` of the leaderboard's task cost (one deterministic episode per
    seed, :func:`rov_gym.train.training.evaluate` through the loaded agent).
    """
    from rov_gym.scenarios import get_scenario
    from rov_gym.train.agent_io import load_agent
    from rov_gym.train.training import evaluate

    out: dict[str, dict[str, list[float]]] = {}
    for name in scenarios:
        kwargs = get_scenario(name).env_kwargs
        out[name] = {}
        for which in agents:
            costs = []
            for k in seeds:
                agent = load_agent(folder / f"seed_{k}" / which)
                figures = evaluate(lambda o, a=agent: a.predict(o)[0], "PoseiBoT-Depth-v0",
                                   kwargs, SCORE_SEEDS, reset=agent.reset)  # fmt: skip
                costs.append(figures["cost"])
            out[name][which] = costs
    return out


def _collect(folder: Path, seeds: Sequence[int]) -> dict:
    runs = {}
    for k in seeds:
        evals = json.loads((folder / f"seed_{k}" / "evaluations.json").read_text())
        best = min(evals, key=lambda r: r["cost"])
        runs[str(k)] = {
            "curve": [[r["timesteps"], r["cost"], r["mse_z"], r["mse_pitch"]] for r in evals],
            "final": evals[-1]["cost"],
            "best": best["cost"],
            "best_at": best["timesteps"],
            "wall_time_s": evals[-1]["wall_time"],
        }
    return {"folder": str(folder), "runs": runs}


def plot(summary: dict, path: Path, baselines: dict | None = None) -> Path:
    """Learning curves of every variant: the median over seeds and the min-max band."""
    from rov_gym.train.plotting import plot_seed_bands

    groups = {
        name: [r["curve"] for r in v["runs"].values()] for name, v in summary["variants"].items()
    }
    title = f"{summary['algo'].upper()}: the {summary['suspect']} suspect"
    return plot_seed_bands(groups, path, title, baselines)


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--algo", choices=("ppo", "sac", "td3"), default="ppo")
    p.add_argument("--suspect", choices=tuple(SUSPECTS), default="reward")
    p.add_argument("--seeds", default="0-2", help=SEED_FORMS)
    p.add_argument("--timesteps", type=integer(1, 10**12), default=6_000_000)
    p.add_argument("--eval-freq", type=integer(1, 10**12), default=None)
    p.add_argument("--workers", type=integer(1, 4096), default=1)
    p.add_argument("--scenario", default=None)
    p.add_argument("--env-kwargs", default=None, help="JSON env kwargs for every run")
    p.add_argument("--score", default="", help="comma-separated scenarios to score the runs on")
    p.add_argument("--score-agents", default="best,final", help="best, final or both")
    p.add_argument("--only", default=None,
                   help="train only these variants (indices, e.g. 0,1); no summary")  # fmt: skip
    p.add_argument("--hyperparams", nargs="*", default=[], help="extra overrides for every variant")
    p.add_argument("--out", type=Path, default=Path("runs/ablation"))
    p.add_argument("--plot", type=Path, default=None, help="only redraw the figures of a folder")
    args = p.parse_args(argv)
    if args.plot is not None:
        lines = baseline_costs(None)
        for f in sorted(args.plot.glob("*.json")):
            print(f"wrote {plot(json.loads(f.read_text()), f.with_suffix('.png'), lines)}")
        return 0
    try:
        seeds = parse_seeds(args.seeds)
        if args.timesteps < 1:
            raise UsageError(f"--timesteps must be >= 1, got {args.timesteps}")
    except UsageError as e:
        return exit_usage(PROG, str(e))
    score = [s for s in args.score.split(",") if s]
    only = None if args.only is None else [int(x) for x in args.only.split(",")]
    agents = [a for a in args.score_agents.split(",") if a in ("best", "final")]
    summary = run_ablation(args.algo, args.suspect, seeds, args.timesteps, args.out,
                           args.workers, args.eval_freq, args.scenario, args.hyperparams,
                           args.env_kwargs, score, only, agents)  # fmt: skip
    if only is not None:
        print(f"trained variants {only} of {args.suspect}")
        return 0
    path = plot(
        summary, args.out / f"{args.algo}-{args.suspect}.png", baseline_costs(args.scenario)
    )
    for name, v in summary["variants"].items():
        finals = [r["final"] for r in v["runs"].values()]
        print(f"{name}: final task cost per seed {[round(x, 4) for x in finals]}")
        for scen, costs in v.get("scores", {}).items():
            print(f"  {scen}: " + ", ".join(f"{w}/ {[round(x, 4) for x in c]}"
                                            for w, c in costs.items()))  # fmt: skip
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
