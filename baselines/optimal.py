"""The oracle bound: whole-episode optimal control on the env's exact plant.

For one scenario and one seed, :func:`solve_bound` finds the action sequence that
minimises the episode's task cost (the leaderboard's ``task_cost``: the mean over the
episode's steps of ``w_z e_z^2 + w_theta theta^2 + w_T sum T_i^2``) on the env's own
nonlinear plant, knowing everything a causal controller cannot: the true initial state,
the whole future reference and the seed's realisation of everything that acts on the
plant (its plant factors, its water current). Sensor noise and faults never touch the
plant, so the bound ignores them. No controller that acts on observations can do
better on the same seed: its action sequence is one feasible point of this problem.

The bound is shipped for the default suite's seeds in ``baselines/data/optimal.json``
(:func:`shipped_bounds`); :func:`bounds_for` returns one record per seed, computing
those that are not shipped when asked to.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rov_gym import kernel

if TYPE_CHECKING:
    from rov_gym.config import TaskConfig
    from rov_gym.rollout import EpisodeRecord

#: Where the shipped bounds live, and the command that regenerates them.
DATA_PATH = Path(__file__).with_name("data") / "optimal.json"
REGENERATE = "python -m rov_gym.baselines.optimal --suite default"

#: ``OptimalRecord.status`` values: ``solved`` (a cost), ``failed`` (the solver did not
#: converge, ``reason`` says why), ``not-shipped`` (not in the data file and not computed).
STATUSES = ("solved", "failed", "not-shipped")


@dataclass(frozen=True)
class OptimalRecord:
    """The bound of one scenario and seed.

    ``cost`` is the task cost per step of the optimal plan replayed in the env (``None``
    unless ``status == "solved"``); ``depth_share``, ``pitch_share`` and
    ``thrust_share`` split it into its three terms; ``reason`` is a one-line explanation
    when there is no cost.
    """

    scenario: str
    version: int
    seed: int
    status: str
    cost: float | None = None
    depth_share: float | None = None
    pitch_share: float | None = None
    thrust_share: float | None = None
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def shipped_bounds(path: Path | str | None = None) -> dict[str, dict[str, Any]]:
    """The shipped data file as ``{scenario: {"version": v, "kwargs_hash": h, "seeds":
    {seed: record}}}`` (``path``: default :data:`DATA_PATH`, read at each call)
    (seeds as ``int``, records as :class:`OptimalRecord`); empty when there is no file."""
    path = Path(DATA_PATH if path is None else path)
    if not path.exists():
        return {}
    data = json.loads(path.read_text())
    out: dict[str, dict[str, Any]] = {}
    for name, entry in data.get("scenarios", {}).items():
        version = int(entry["version"])
        kwargs_hash = str(entry["kwargs_hash"])
        seeds = {
            int(s): OptimalRecord(scenario=name, version=version, seed=int(s), **rec)
            for s, rec in entry["seeds"].items()
        }
        out[name] = {"version": version, "kwargs_hash": kwargs_hash, "seeds": seeds}
    return out


def bounds_for(scenario: Any, seeds: list[int], compute: bool = False) -> dict[int, OptimalRecord]:
    """One :class:`OptimalRecord` per seed of ``scenario`` (a
    :class:`rov_gym.scenarios.Scenario`): the shipped one where the data file has this
    scenario with the same arguments (its ``kwargs_hash``), else computed by :func:`solve_bound` when ``compute`` is
    true, else a ``not-shipped`` record whose reason says how to get it."""
    entry = shipped_bounds().get(scenario.name)
    out: dict[int, OptimalRecord] = {}
    for seed in seeds:
        seed = int(seed)
        shipped = entry is not None and entry["kwargs_hash"] == scenario.kwargs_hash
        if shipped and seed in entry["seeds"]:
            out[seed] = entry["seeds"][seed]
        elif compute:
            out[seed] = solve_bound(scenario, seed)
        else:
            out[seed] = OptimalRecord(
                scenario=scenario.name,
                version=scenario.version,
                seed=seed,
                status="not-shipped",
                reason="not shipped for these scenario arguments and this seed (--optimal compute solves it)",
            )
    return out


#: IPOPT's tolerances (the NLP's scaled KKT error and its constraint violation): tight
#: enough that the plan replayed in the env gives the optimiser's cost to ~1e-8.
TOLERANCE = 1e-9
CONSTRAINT_TOLERANCE = 1e-10
#: The controller whose episode starts the solver (its states and actions are the initial
#: guess, and its episode records the water current the seed realises).
WARM_START = "pid-ff-kf"
#: Depth kept from the surface and the floor (m): the plan never touches a termination.
DEPTH_MARGIN = 1e-3


@dataclass
class EpisodeData:
    """What the problem needs of one seed's episode, read from the env after its reset.

    ``plant`` is the kernel's plant row (mismatch, payload and randomization drawn),
    ``cfg`` the task's constant vector, ``ref`` the reference depth by step (m),
    ``x0`` the true initial 12-state, ``thrust0`` the initial lagged thrust (N before
    the gain), ``current`` the earth-frame current acting in each step (m/s, one row a
    step), and the warm start's states, lagged thrusts and actions.
    """

    plant: np.ndarray
    cfg: np.ndarray
    ref: np.ndarray
    x0: np.ndarray
    thrust0: np.ndarray
    current: np.ndarray
    guess_x: np.ndarray
    guess_thrust: np.ndarray
    guess_actions: np.ndarray
    terminated: bool
    extra: dict = field(default_factory=dict)


def episode_data(scenario: Any, seed: int) -> EpisodeData:
    """Reset ``scenario``'s env with ``seed`` and run the warm-start controller through
    the episode, recording what acts on the plant at every step."""
    from rov_gym.baselines.registry import make_agent

    env = scenario.make_env()
    if env.config.randomize_loop:
        raise ValueError(
            f"scenario {scenario.name!r} draws its control period per episode; the bound is "
            "solved for a fixed loop only"
        )
    obs, _ = env.reset(seed=int(seed))
    plant = env.plant  # this episode's plant: mismatch, payload, randomization drawn
    gain = float(plant.thrust_gain)
    first = env.sim_state
    data = EpisodeData(
        plant=kernel.plant_vector(plant),
        cfg=env.config.kernel_constants(),
        ref=np.array(env.reference, dtype=float),
        x0=np.array(first.state, dtype=float),
        thrust0=np.array(first.thrust, dtype=float) / gain,
        current=np.zeros((0, 3)),
        guess_x=np.zeros((0, 12)),
        guess_thrust=np.zeros((0, 4)),
        guess_actions=np.zeros((0, env.config.n_act)),
        terminated=False,
    )
    agent = make_agent(WARM_START, env)
    agent.reset()
    currents, xs, ts, acts = [], [], [], []
    state, start = None, np.array([True])
    for _ in range(env.config.n_steps):
        currents.append(np.array(env.sim_state.current, dtype=float))
        action, state = agent.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.array([False])
        action = np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0)
        obs, _, terminated, truncated, _ = env.step(action)
        now = env.sim_state
        acts.append(action)
        xs.append(np.array(now.state, dtype=float))
        ts.append(np.array(now.thrust, dtype=float) / gain)
        if terminated:
            data.terminated = True
            break
        if truncated:
            break
    env.close()
    data.current = np.array(currents)
    data.guess_x, data.guess_thrust, data.guess_actions = np.array(xs), np.array(ts), np.array(acts)
    return data


def _problem(data: EpisodeData):
    """The NLP of one episode, by multiple shooting: variables the actions ``a_k``
    (in [-1, 1]), the states ``x_k`` and lagged thrusts ``T_k`` (k = 1..N); constraints
    the kernel's transition (``kernel.step_one``'s clip, scaling, delay, thruster lag and
    RK4), the depth inside the pool; objective the task cost per step,
    ``(1/N) sum_k w_z (z_k - z_ref,k)^2 + w_theta theta_k^2 + w_T sum_i (g T_i,k)^2``.
    """
    from rov_gym.baselines.casadi_plant import casadi, transition

    ca = casadi()
    c, cfg = data.plant, data.cfg
    n = int(cfg[kernel.C_NSTEPS])
    n_act = int(cfg[kernel.C_NACT])
    delay = int(cfg[kernel.C_DELAY])
    limit = cfg[kernel.C_LIMIT]
    decay = cfg[kernel.C_DECAY_END]
    active = [int(cfg[kernel.C_ACTIVE + j]) for j in range(n_act)]
    gain = c[kernel.P_GAIN]
    wz, wth, wt = cfg[kernel.C_WZ], cfg[kernel.C_WTH], cfg[kernel.C_WT]
    deg = 180.0 / math.pi

    a = ca.SX.sym("a", n_act, n)
    x = ca.SX.sym("x", 12, n)
    t = ca.SX.sym("t", 4, n)
    g, cost = [], 0
    xk, tk = ca.SX(data.x0), ca.SX(data.thrust0)
    for k in range(n):
        cmd = ca.SX.zeros(4)
        if k >= delay:
            for j in range(n_act):
                cmd[active[j]] = a[j, k - delay] * limit
        x_next, t_next = transition(c, cfg, decay, xk, tk, cmd, data.current[k])
        g.append(x[:, k] - x_next)
        g.append(t[:, k] - t_next)
        xk, tk = x[:, k], t[:, k]
        e = xk[2] - data.ref[k + 1]
        p = gain * tk
        cost += wz * e * e + wth * (xk[4] * deg) ** 2 + wt * ca.sumsqr(p)
    w = ca.vertcat(ca.vec(a), ca.vec(x), ca.vec(t))
    nlp = {"x": w, "f": cost / n, "g": ca.vertcat(*g)}
    lbw = np.full(w.shape[0], -np.inf)
    ubw = np.full(w.shape[0], np.inf)
    na = n_act * n
    lbw[:na], ubw[:na] = -1.0, 1.0
    if delay:  # the last actions never reach the thrusters: held at zero
        lbw[na - n_act * delay : na] = 0.0
        ubw[na - n_act * delay : na] = 0.0
    zi = na + 2 + 12 * np.arange(n)
    lbw[zi], ubw[zi] = DEPTH_MARGIN, cfg[kernel.C_POOL] - DEPTH_MARGIN
    for off in (3, 4):  # roll and pitch away from the Euler singularity
        lbw[na + off + 12 * np.arange(n)] = -1.4
        ubw[na + off + 12 * np.arange(n)] = 1.4
    return nlp, lbw, ubw, n, n_act


class PlanAgent:
    """Replays a fixed action sequence: the optimal plan as an agent of the rollout layer."""

    def __init__(self, actions: np.ndarray) -> None:
        self.actions = np.asarray(actions, dtype=np.float64)
        self.k = 0

    def reset(self) -> None:
        self.k = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        action = self.actions[min(self.k, len(self.actions) - 1)]
        self.k += 1
        return action.astype(np.float32), state


@dataclass(frozen=True)
class Solution:
    """A solved bound: its record, the plan, the solver's own objective and statistics."""

    record: OptimalRecord
    actions: np.ndarray
    objective: float
    iterations: int
    seconds: float


def _initial_guess(data: EpisodeData, n: int, n_act: int) -> np.ndarray:
    """IPOPT's starting point over the ``n`` steps: the guiding agent's episode
    (``data``), held at its start where it ended early."""
    m = len(data.guess_actions)
    if data.terminated or m < n:
        guess_a = np.zeros((n, n_act))
        guess_x = np.tile(data.x0, (n, 1))
        guess_t = np.tile(data.thrust0, (n, 1))
        guess_a[:m], guess_x[:m], guess_t[:m] = data.guess_actions, data.guess_x, data.guess_thrust
    else:
        guess_a, guess_x, guess_t = data.guess_actions, data.guess_x, data.guess_thrust
    return np.concatenate([guess_a.reshape(-1), guess_x.reshape(-1), guess_t.reshape(-1)])


def _cost_shares(record: EpisodeRecord, cfg: TaskConfig) -> dict[str, float]:
    """The task cost per step split into its depth, pitch and thrust terms."""
    e = record.depth - record.depth_ref
    th = record.pitch * 180.0 / math.pi
    return {
        "depth_share": float(cfg.depth_weight * (e * e).mean()),
        "pitch_share": float(cfg.pitch_weight * (th * th).mean()),
        "thrust_share": float(cfg.thrust_weight * (record.thrust**2).sum(axis=1).mean()),
    }


def solve(
    scenario: Any, seed: int, *, data: EpisodeData | None = None, verbose: bool = False
) -> Solution:
    """Solve the bound of ``scenario`` on ``seed`` and replay its plan in the env.

    The record's cost is the replay's (:func:`rov_gym.metrics.episode_metrics`'s
    ``cost``, exactly as the leaderboard scores an agent); the solution keeps IPOPT's
    objective beside it. A replay that leaves the pool, or a solver that does not
    converge, gives a ``failed`` record with the reason. ``data`` is the seed's
    :func:`episode_data` when the caller has it already.
    """
    from rov_gym.baselines.casadi_plant import casadi
    from rov_gym.metrics import episode_metrics
    from rov_gym.rollout import run_episode

    ca = casadi()
    clock = time.perf_counter()
    base = {"scenario": scenario.name, "version": scenario.version, "seed": int(seed)}
    if data is None:
        data = episode_data(scenario, seed)
    nlp, lbw, ubw, n, n_act = _problem(data)
    w0 = np.clip(_initial_guess(data, n, n_act), lbw, ubw)
    options = {
        "ipopt.tol": TOLERANCE,
        "ipopt.constr_viol_tol": CONSTRAINT_TOLERANCE,
        "ipopt.max_iter": 300,
        "ipopt.print_level": 5 if verbose else 0,
        "print_time": False,
    }
    solver = ca.nlpsol("bound", "ipopt", nlp, options)
    res = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=0.0, ubg=0.0)
    stats = solver.stats()
    seconds = time.perf_counter() - clock
    actions = np.array(res["x"][: n * n_act]).reshape(n, n_act)
    objective = float(res["f"])
    iterations = int(stats.get("iter_count", -1))
    if not stats.get("success", False):
        reason = (
            f"IPOPT stopped: {stats.get('return_status', 'unknown')} after {iterations} iterations"
        )
        return Solution(OptimalRecord(**base, status="failed", reason=reason), actions, objective,
                        iterations, seconds)  # fmt: skip
    env = scenario.make_env()
    record = run_episode(PlanAgent(actions), env, int(seed))
    metrics = episode_metrics(record, env.config)
    env.close()
    if metrics.terminated:
        reason = "the plan replayed in the env left the pool"
        return Solution(OptimalRecord(**base, status="failed", reason=reason), actions, objective,
                        iterations, seconds)  # fmt: skip
    shares = _cost_shares(record, env.config)
    rec = OptimalRecord(**base, status="solved", cost=float(metrics.cost), **shares)
    return Solution(rec, actions, objective, iterations, seconds)


def solve_bound(scenario: Any, seed: int) -> OptimalRecord:
    """The :class:`OptimalRecord` of ``scenario`` on ``seed`` (:func:`solve`)."""
    return solve(scenario, seed).record


def problem_key(data: EpisodeData) -> str:
    """A hash of everything that defines the problem of one episode (plant, loop,
    weights, reference, initial state, current): two scenarios that differ only in
    their sensors (``paper`` and ``noisy-sensor``) share it, and so share a bound."""
    import hashlib

    cfg = data.cfg
    n = int(cfg[kernel.C_NSTEPS])
    used = [kernel.C_NSTEPS, kernel.C_NACT, kernel.C_DELAY, kernel.C_LIMIT, kernel.C_DECAY_END,
            kernel.C_WZ, kernel.C_WTH, kernel.C_WT, kernel.C_POOL, kernel.C_H,
            kernel.C_SUBSTEPS]  # fmt: skip
    n_act = int(cfg[kernel.C_NACT])
    used += [kernel.C_ACTIVE + j for j in range(n_act)]
    used += [kernel.C_DECAYS + j for j in range(3 * int(cfg[kernel.C_SUBSTEPS]))]
    h = hashlib.sha256()
    for part in (data.plant, cfg[used], data.ref[: n + 1], data.x0, data.thrust0, data.current):
        h.update(np.ascontiguousarray(part, dtype=np.float64).tobytes())
    return h.hexdigest()


def _data_file(records: dict[str, dict[str, Any]]) -> dict[str, Any]:
    return {
        "what": (
            "The oracle bound of each scenario and seed: whole-episode optimal control on "
            "the env's exact plant (baselines/optimal.py), solved by IPOPT to tol "
            f"{TOLERANCE:g}, each plan replayed in the env; cost is the replay's task cost "
            "per step, split into its depth, pitch and thrust shares."
        ),
        "command": REGENERATE,
        "scenarios": records,
    }


def main(argv: list[str] | None = None) -> int:
    """``python -m rov_gym.baselines.optimal``: solve the bounds of a suite's scenarios
    and seeds into the shipped data file (or ``--out``), keeping the records already
    there for unchanged scenarios (a stopped run goes on where it stopped)."""
    from rov_gym.atomic import atomic_write_json
    from rov_gym.cli_args import parse_seeds
    from rov_gym.scenarios import SUITES, get_scenario

    args = _parser().parse_args(argv)
    suite = SUITES[args.suite]
    names = args.scenarios.split(",") if args.scenarios else list(suite.scenarios)
    scenarios = [get_scenario(name.strip()) for name in names]
    seeds = parse_seeds(args.seeds) if args.seeds else list(range(suite.seeds))
    out = Path(args.out)
    records: dict[str, dict[str, Any]] = {}
    if out.exists():
        records = json.loads(out.read_text()).get("scenarios", {})
    solved: dict[str, dict[str, Any]] = {}  # problem key -> record fields, within this run
    for sc in scenarios:
        entry = records.get(sc.name)
        if entry is None or entry.get("kwargs_hash") != sc.kwargs_hash:
            entry = {"version": sc.version, "kwargs_hash": sc.kwargs_hash, "seeds": {}}
            records[sc.name] = entry
        for seed in seeds:
            if str(seed) in entry["seeds"]:
                continue
            data = episode_data(sc, seed)
            key = problem_key(data)
            if key in solved:
                fields = solved[key]
                how = "the same problem as solved above"
            else:
                sol = solve(sc, seed, data=data)
                fields = {k: v for k, v in sol.record.to_dict().items()
                          if k not in ("scenario", "version", "seed")}  # fmt: skip
                how = f"{sol.iterations} iterations, {sol.seconds:.0f} s"
                solved[key] = fields
            entry["seeds"][str(seed)] = fields
            atomic_write_json(out, _data_file(records), indent=1)
            cost = "-" if fields["cost"] is None else f"{fields['cost']:.5f}"
            print(f"{sc.name} seed {seed}: {fields['status']} {cost} ({how})", flush=True)
    return 0


def _parser() -> argparse.ArgumentParser:
    """The parser of :func:`main`'s command line."""
    from rov_gym.scenarios import SUITES

    parser = argparse.ArgumentParser(prog="python -m rov_gym.baselines.optimal",
                                     description=main.__doc__)  # fmt: skip
    parser.add_argument(
        "--suite",
        default="default",
        choices=sorted(SUITES),
        help="the suite whose scenarios are solved (default: default)",
    )
    parser.add_argument(
        "--scenarios", default=None, help="comma-separated scenario names instead of the suite's"
    )
    parser.add_argument(
        "--seeds", default=None, help="seeds, e.g. 0-9 or 0,3 (default: the suite's 0..seeds-1)"
    )
    parser.add_argument(
        "--out",
        default=str(DATA_PATH),
        help=f"the data file written, atomically (default: {DATA_PATH})",
    )
    return parser


if __name__ == "__main__":
    raise SystemExit(main())
