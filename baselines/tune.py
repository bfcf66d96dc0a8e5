"""One tuning protocol for every classical agent (``python -m rov_gym.baselines.tune --out DIR``).

The protocol
------------
*Objective*: the leaderboard's task cost (:mod:`rov_gym.metrics`: the env's reward
weights on depth error, pitch and thrust), the same figure every agent is ranked by.
*Episodes*: tuning seeds :data:`TUNING_SEEDS` (1000 and up; the leaderboard's seeds start
at 0) on tuning scenarios :data:`TUNING_SCENARIOS`, variants that are none of the
leaderboard's: another dive, an ascent on a mismatched plant behind a slower loop with a
delay and sensor faults, a dive with noisy, faulty instruments in a weak current, and a
heavy vehicle's fast ascent where the thrust limits bind.
*Score of a setting*: the geometric mean over the tuning scenarios of the mean task cost
over the tuning seeds and a scenario's :data:`TUNING_VARIANTS` (``tune-noisy``'s
calibration drift at both signs); scale-free: a scenario whose cost is 100 weighs as much
as one whose cost is 0.2.
*Search*: a staged grid (:data:`SEARCH`): each stage tries every combination of its
values with the other settings at the best found so far; the same number of candidates
order of magnitude for every agent (12 to 50). ``pid-ff-kf`` starts from ``pid-ff``'s
result, ``mpc-kf`` and ``mpc-offset-free`` from ``mpc``'s weights.
*Filters*: a stage that sets only a filter's settings (:data:`FILTER_SETTINGS`) chooses,
among the settings within 1 % of the stage's lowest score (:data:`FILTER_COST_SLACK`), the
one whose innovations are whitest (:func:`whiteness`: the heave-rate and pitch-rate innovations'
Ljung-Box statistic over its 95 % threshold, geometric mean over the tuning episodes):
a consistent filter at the task's cost, not the cheapest filter whatever its innovations. The
filters are designed from the nominal sensor specification
(:data:`rov_gym.baselines.estimator.NOMINAL_SENSOR`), never from a scenario's true noise.

Outputs
-------
``--out DIR`` receives ``tune.json`` (every candidate's settings and costs) and
``tune.md`` (the tables docs/baselines.md shows), replaced whole (``--force`` over a
previous run). ``--write-defaults`` also rewrites ``baselines/data/tuned.json``, the
settings the agents read (:mod:`rov_gym.baselines.tuned`).
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from rov_gym.scenarios import PAPER_ENV_KWARGS, merge_kwargs

#: Seeds of the tuning episodes (disjoint from the leaderboard's 0..N-1).
TUNING_SEEDS = (1000, 1001)
#: The most seeds ``--seeds`` takes (1000 and up): more than the protocol's two audit
#: whether its choices hold on more episodes.
MAX_TUNING_SEEDS = 10
#: The tuning scenarios (env keyword arguments), none of them a leaderboard scenario.
TUNING_SCENARIOS: dict[str, dict[str, Any]] = {
    "tune-dive": merge_kwargs(PAPER_ENV_KWARGS, {
        "trajectory": {"start_depth": 1.0, "end_depth": 4.0, "start_time": 3.0,
                       "duration": 30.0, "blend_time": 8.0},
        "episode_duration": 45.0,
    }),
    "tune-ascent-mismatch": merge_kwargs(PAPER_ENV_KWARGS, {
        "trajectory": {"start_depth": 3.5, "end_depth": 1.0, "start_time": 5.0,
                       "duration": 25.0, "blend_time": 6.0},
        "episode_duration": 40.0,
        "control_period": 0.2,
        "actuation_delay": 0.2,
        "sensor": {"depth_noise_std": 0.03, "dropout_rate": 0.03, "corrupt_rate": 0.01},
        "mismatch": {"added_mass": 1.15, "damping": 0.85, "buoyancy": 1.002,
                     "thrust_gain": 0.92},
    }),
    "tune-noisy": merge_kwargs(PAPER_ENV_KWARGS, {
        "trajectory": {"start_depth": 0.8, "end_depth": 3.0, "start_time": 4.0,
                       "duration": 35.0, "blend_time": 9.0},
        "episode_duration": 50.0,
        "sensor": {"depth_noise_std": 0.04, "depth_bias": 0.01, "dropout_rate": 0.03,
                   "corrupt_rate": 0.01, "attitude_noise_std": 0.006},
        "current": {"velocity": [0.05, 0.0, -0.03]},
    }),
    "tune-heavy": merge_kwargs(PAPER_ENV_KWARGS, {
        "vehicle": {"mass": 97.0},
        "thrust_weight": 0.001,
        "trajectory": {"start_depth": 3.8, "end_depth": 0.8, "start_time": 4.0,
                       "duration": 7.0, "blend_time": 1.75},
        "episode_duration": 25.0,
    }),
}  # fmt: skip
#: Variants scored with a tuning scenario, their mean its cost (changes to its kwargs).
#: ``tune-noisy``'s 1 cm calibration drift at both signs: a drift's sign is unknown to the
#: designer, and at one sign alone a controller whose own standing depth offset happens to
#: point the other way is rewarded for the offset (a short-horizon MPC without a
#: cost-to-go was, by 2 %, and lost 7 % at the other sign).
TUNING_VARIANTS: dict[str, list[dict[str, Any]]] = {
    "tune-noisy": [{"sensor": {"depth_bias": -0.01}}],
}
#: Where each agent's search starts.
START: dict[str, dict[str, Any]] = {
    "pid-ff": {"kp": 200.0, "kd": 330.0, "ki": 20.0, "lead": 0.1,
               "pitch_kp": 5.0, "pitch_kd": 2.0, "pitch_ki": 2.0},
    "pid-ff-kf": {"force_noise": 4.0, "moment_noise": 0.5},
    "mpc": {"depth_weight": 1.0e4, "move_weight": 1.0},
    "mpc-task": {"horizon": 20, "move_weight": 1.0e-3},
    "lqr-preview": {"horizon": 20, "move_weight": 1.0e-3},
    "mpc-kf": {"force_noise": 16.0, "moment_noise": 0.5},
    "mpc-offset-free": {"force_noise": 2.0, "moment_noise": 0.5},
    "nmpc": {"horizon": 60, "force_noise": 1.0, "disturbance": False, "disturbance_noise": 0.05,
             "terminal_cost": False, "disturbance_prior": 10.0},
    "nmpc-ekf": {"horizon": 60, "force_noise": 1.0, "disturbance": False,
                 "disturbance_noise": 0.05, "terminal_cost": False, "disturbance_prior": 10.0},
}  # fmt: skip
#: The staged grids: per agent, stages of {setting: candidate values}.
SEARCH: dict[str, list[dict[str, Sequence[Any]]]] = {
    "pid-ff": [
        {"kp": (25.0, 50.0, 100.0, 200.0, 400.0), "kd": (100.0, 200.0, 330.0, 500.0)},
        {"ki": (0.0, 10.0, 20.0, 40.0, 80.0), "lead": (0.1, 0.2, 0.35, 0.5, 0.7)},
        {"pitch_kp": (5.0, 15.0), "pitch_kd": (0.0, 2.0, 5.0)},
    ],
    "pid-ff-kf": [
        {"force_noise": (0.25, 1.0, 4.0, 16.0), "moment_noise": (0.03, 0.1, 0.5)},
        {"kp": (0.5, 1.0, 2.0), "kd": (0.7, 1.0, 1.4)},  # factors on pid-ff's gains
    ],
    "mpc": [
        {"depth_weight": (3.0e3, 1.0e4, 3.0e4, 1.0e5), "move_weight": (0.3, 1.0, 3.0, 10.0)},
    ],
    "mpc-task": [
        {"horizon": (10, 20, 30), "move_weight": (1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1)},
    ],
    "lqr-preview": [
        {"horizon": (10, 20, 30), "move_weight": (1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1)},
    ],
    "mpc-kf": [
        {"force_noise": (0.25, 0.5, 1.0, 2.0, 4.0, 16.0), "moment_noise": (0.03, 0.1, 0.5)},
    ],
    "mpc-offset-free": [
        {"force_noise": (0.25, 0.5, 1.0, 2.0, 4.0), "moment_noise": (0.03, 0.1, 0.5)},
    ],
    # the nonlinear MPCs: the model options first (with the filter's force noise), then
    # the horizon
    "nmpc": [
        {
            "disturbance": (False, True),
            "force_noise": (0.5, 1.0, 2.0),
            "terminal_cost": (False, True),
        },
        {"horizon": (40, 60, 80)},
        {"disturbance_noise": (0.01, 0.02, 0.05), "disturbance_prior": (1.0, 3.0, 10.0)},
    ],
    "nmpc-ekf": [
        {
            "disturbance": (False, True),
            "force_noise": (0.5, 1.0, 2.0),
            "terminal_cost": (False, True),
        },
        {"horizon": (40, 60, 80)},
        {"disturbance_noise": (0.01, 0.02, 0.05), "disturbance_prior": (1.0, 3.0, 10.0)},
    ],
}
#: The filtering agents whose innovation statistics the protocol reports.
FILTERED = ("pid-ff-kf", "mpc-kf", "mpc-offset-free", "nmpc", "nmpc-ekf")
#: The filters' own settings (noises, the disturbance's random walk and prior): a stage of
#: only these is chosen by :func:`whiteness`.
FILTER_SETTINGS = ("force_noise", "moment_noise", "disturbance_noise", "disturbance_prior")
#: How much higher than the stage's best score a filter setting may cost and still be
#: chosen for whiter innovations.
FILTER_COST_SLACK = 0.01
#: The measurements whose innovations the force and moment noises shape.
WHITENESS_CHANNELS = ("w", "q")
#: The agents the protocol tunes, in order (pid-ff-kf needs pid-ff's result).
AGENTS = tuple(SEARCH)
#: Settings of pid-ff-kf's second stage that are factors on pid-ff's tuned gains.
_FACTORS = ("kp", "kd")


def episode_costs(
    name: str, settings: dict[str, Any], seeds: Sequence[int]
) -> tuple[dict[str, float], float | None]:
    """Mean task cost over ``seeds`` of agent ``name`` with ``settings``, per tuning scenario,
    and for a filtering agent its whiteness score (:func:`whiteness`; None otherwise)."""
    import gymnasium as gym

    from rov_gym.baselines import make_agent
    from rov_gym.metrics import episode_metrics
    from rov_gym.rollout import run_episode

    out, white = {}, []
    for scenario in TUNING_SCENARIOS:
        costs = []
        for kwargs in scenario_variants(scenario):
            env = gym.make("PoseiBoT-Depth-v0", disable_env_checker=True, **kwargs)
            agent = make_agent(name, env, **settings)
            config = env.unwrapped.config
            for s in seeds:
                costs.append(episode_metrics(run_episode(agent, env, s), config).cost)
                if name in FILTERED:
                    st = agent.estimator.innovation_statistics()
                    white += [st[c]["ljung_box"] / st[c]["threshold"] for c in WHITENESS_CHANNELS]
            env.close()
        out[scenario] = float(np.mean(costs))
    return out, (whiteness(white) if white else None)


def scenario_variants(scenario: str) -> list[dict[str, Any]]:
    """The env kwargs a tuning scenario's cost averages over: the scenario, then each of its
    :data:`TUNING_VARIANTS`."""
    base = TUNING_SCENARIOS[scenario]
    return [merge_kwargs(base, v) for v in [{}, *TUNING_VARIANTS.get(scenario, [])]]


def choose(rows: Sequence[dict[str, Any]], filters: bool) -> dict[str, Any]:
    """A stage's choice: the lowest score; for a filter stage, the whitest innovations among
    the candidates within :data:`FILTER_COST_SLACK` of the stage's lowest score."""
    low = min(r["score"] for r in rows)
    if not filters:
        return min(rows, key=lambda r: r["score"])
    eligible = [r for r in rows if r["score"] <= (1.0 + FILTER_COST_SLACK) * low]
    return min(eligible, key=lambda r: r["whiteness"])


def whiteness(q_over_threshold: Sequence[float]) -> float:
    """The filters' objective: the geometric mean over episodes and the heave-rate and
    pitch-rate channels of Ljung-Box ``Q(10)`` over its 95 % threshold (below 1: white;
    geometric, so that one episode far from white does not decide alone)."""
    return float(np.exp(np.mean(np.log(q_over_threshold))))


def score(costs: dict[str, float]) -> float:
    """The protocol's score: the geometric mean of the per-scenario mean costs."""
    return float(math.exp(np.mean([math.log(c) for c in costs.values()])))


def _agent_settings(name: str, current: dict[str, Any], base: dict[str, Any]) -> dict[str, Any]:
    """The constructor settings of a candidate (pid-ff-kf: pid-ff's gains times factors)."""
    if name != "pid-ff-kf":
        return {**base, **current}
    out = {**base, **{k: v for k, v in current.items() if k not in _FACTORS}}
    for k in _FACTORS:
        out[k] = base[k] * current.get(k, 1.0)
    return out


def tune_agent(name: str, seeds: Sequence[int], base: dict[str, Any] | None = None,
               log: Any = None) -> dict[str, Any]:  # fmt: skip
    """Run the staged search for ``name``: ``{"settings", "score", "costs", "candidates"}``."""
    current = dict(START[name])
    if name == "pid-ff-kf":
        current.update({k: 1.0 for k in _FACTORS})
    seen: dict[str, dict[str, Any]] = {}
    best: dict[str, Any] | None = None
    for stage in SEARCH[name]:
        keys = list(stage)
        stage_rows: list[dict[str, Any]] = []
        for values in itertools.product(*(stage[k] for k in keys)):
            cand = {**current, **dict(zip(keys, values))}
            key = repr(sorted(cand.items()))
            if key not in seen:
                settings = _agent_settings(name, cand, base or {})
                costs, white = episode_costs(name, settings, seeds)
                seen[key] = {"search": cand, "settings": settings, "costs": costs,
                             "score": score(costs), "whiteness": white}  # fmt: skip
                if log:
                    log(f"{name} {cand} -> {seen[key]['score']:.5g} (whiteness {white})")
            stage_rows.append(seen[key])
        best = choose(stage_rows, filters=set(keys) <= set(FILTER_SETTINGS))
        current = dict(best["search"])
    assert best is not None
    return {"settings": best["settings"], "score": best["score"], "costs": best["costs"],
            "whiteness": best["whiteness"], "candidates": list(seen.values())}  # fmt: skip


def run(agents: Sequence[str], seeds: Sequence[int], log: Any = None) -> dict[str, Any]:
    """Tune ``agents`` (pid-ff before pid-ff-kf); the protocol's whole result as JSON values."""
    from rov_gym.baselines.tuned import tuned_defaults

    results: dict[str, Any] = {}
    for name in agents:
        base: dict[str, Any] = {}
        if name == "pid-ff-kf":
            base = results["pid-ff"]["settings"] if "pid-ff" in results else tuned_defaults(
                "pid-ff")  # fmt: skip
        elif name in ("mpc-kf", "mpc-offset-free"):  # on the MPC's tuned weights
            base = results["mpc"]["settings"] if "mpc" in results else tuned_defaults("mpc")
        results[name] = tune_agent(name, seeds, base, log)
    innovations = {name: innovation_report(name, results[name]["settings"], seeds[0])
                   for name in agents if name in FILTERED}  # fmt: skip
    return {"seeds": list(seeds), "scenarios": list(TUNING_SCENARIOS), "agents": results,
            "innovations": innovations}  # fmt: skip


def innovation_report(name: str, settings: dict[str, Any], seed: int) -> dict[str, Any]:
    """The filter's innovation statistics (NIS, lag-1 autocorrelation, Ljung-Box Q(10)) per
    tuning scenario, one episode each (:meth:`HeavePitchEstimator.innovation_statistics`)."""
    import gymnasium as gym

    from rov_gym.baselines import make_agent
    from rov_gym.rollout import run_episode

    out = {}
    for scenario, kwargs in TUNING_SCENARIOS.items():
        env = gym.make("PoseiBoT-Depth-v0", disable_env_checker=True, **kwargs)
        agent = make_agent(name, env, **settings)
        run_episode(agent, env, seed)
        out[scenario] = agent.estimator.innovation_statistics()
        env.close()
    return out


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _score(v: float) -> str:
    return f"{v:.5g}"


def format_tables(result: dict[str, Any]) -> str:
    """Markdown: the chosen settings per agent, then each agent's candidates by score."""
    names = result["scenarios"]
    lines = [f"Tuning seeds {result['seeds']}; scenarios {', '.join(names)}; score = geometric "
             "mean of the per-scenario mean task cost.", "",
             "| agent | chosen settings | score | " + " | ".join(names) + " |",
             "|---|---|---|" + "---|" * len(names)]  # fmt: skip
    for agent, r in result["agents"].items():
        settings = ", ".join(f"{k}={_fmt(v)}" for k, v in r["settings"].items())
        lines.append(f"| `{agent}` | {settings} | {_score(r['score'])} | "
                     + " | ".join(f"{r['costs'][n]:.4g}" for n in names) + " |")  # fmt: skip
    for agent, r in result["agents"].items():
        keys = list(r["candidates"][0]["search"])
        filt = r.get("whiteness") is not None
        order = "whiteness" if agent in ("mpc-kf", "mpc-offset-free") else "score"
        lines += ["", f"`{agent}`: {len(r['candidates'])} candidates, best five by {order}", "",
                  "| " + " | ".join(keys) + " | score |" + (" whiteness |" if filt else ""),
                  "|" + "---|" * (len(keys) + 1 + filt)]  # fmt: skip
        for c in sorted(r["candidates"], key=lambda c: c[order])[:5]:
            lines.append("| " + " | ".join(_fmt(c["search"][k]) for k in keys)
                         + f" | {_score(c['score'])} |"
                         + (f" {c['whiteness']:.3f} |" if filt else ""))  # fmt: skip
    if result.get("innovations"):
        lines += ["", "Innovations of the chosen filters (seed "
                  f"{result['seeds'][0]}): NIS / lag-1 autocorrelation / Ljung-Box Q(10) "
                  "(white below 18.31)", "",
                  "| agent | scenario | depth | pitch | w | q |", "|---|---|---|---|---|---|"]  # fmt: skip
        for agent, per in result["innovations"].items():
            for scenario, st in per.items():
                cells = [f"{st[c]['nis']:.2f} / {st[c]['lag1']:+.2f} / {st[c]['ljung_box']:.1f}"
                         for c in ("depth", "pitch", "w", "q")]  # fmt: skip
                lines.append(f"| `{agent}` | {scenario} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def defaults_file(result: dict[str, Any], previous: dict[str, Any]) -> dict[str, Any]:
    """``tuned.json``'s content: the chosen settings, previous entries of agents not tuned now."""
    agents = dict(previous.get("agents", {}))
    for agent, r in result["agents"].items():
        agents[agent] = {"settings": r["settings"], "score": r["score"], "costs": r["costs"]}
    return {"protocol": "python -m rov_gym.baselines.tune (docs/baselines.md, 'One tuning "
            f"protocol'): task cost, seeds {result['seeds']}, scenarios "
            f"{', '.join(result['scenarios'])}", "agents": agents}  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring)."""
    import json

    from rov_gym.atomic import atomic_write_json, atomic_write_text
    from rov_gym.baselines.tuned import TUNED_FILE
    from rov_gym.outputs import check_output_dir, staged_output

    parser = argparse.ArgumentParser(prog="python -m rov_gym.baselines.tune",
                                     description=__doc__.splitlines()[0])  # fmt: skip
    parser.add_argument("--out", required=True, help="folder for tune.json and tune.md")
    parser.add_argument("--agents", default=",".join(AGENTS),
                        help=f"comma-separated, from {', '.join(AGENTS)} (default: all)")  # fmt: skip
    parser.add_argument(
        "--seeds",
        type=int,
        default=len(TUNING_SEEDS),
        help=f"how many tuning seeds, from 1000 (default {len(TUNING_SEEDS)}: the protocol's "
        f"{list(TUNING_SEEDS)}; up to {MAX_TUNING_SEEDS}, to audit its choices on more episodes)",
    )
    parser.add_argument(
        "--write-defaults",
        action="store_true",
        help=f"also rewrite {TUNED_FILE.name}, the settings the agents read",
    )
    parser.add_argument("--force", action="store_true", help="replace a previous run in --out")
    parser.add_argument("--quiet", action="store_true", help="no per-candidate lines")
    args = parser.parse_args(argv)
    agents = [a for a in args.agents.split(",") if a]
    unknown = [a for a in agents if a not in AGENTS]
    if unknown:
        parser.error(f"--agents: unknown {', '.join(unknown)}; known: {', '.join(AGENTS)}")
    if not 1 <= args.seeds <= MAX_TUNING_SEEDS:
        parser.error(f"--seeds must be in [1, {MAX_TUNING_SEEDS}], got {args.seeds}")
    try:
        check_output_dir(args.out, force=args.force, command="python -m rov_gym.baselines.tune")
    except ValueError as exc:
        parser.error(str(exc))
    t0 = time.perf_counter()
    seeds = tuple(range(TUNING_SEEDS[0], TUNING_SEEDS[0] + args.seeds))
    result = run(agents, seeds, log=None if args.quiet else print)
    result["seconds"] = round(time.perf_counter() - t0, 1)
    with staged_output(args.out, "python -m rov_gym.baselines.tune") as tmp:
        atomic_write_json(tmp / "tune.json", result)
        atomic_write_text(tmp / "tune.md", format_tables(result))
    if args.write_defaults:
        previous = json.loads(TUNED_FILE.read_text()) if TUNED_FILE.is_file() else {}
        atomic_write_json(TUNED_FILE, defaults_file(result, previous), indent=1)
    print(format_tables(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
