"""Per-step time of the MPC (N_P = 20) through qpsolvers for each installed solver, beside a
direct call of the same solver on the same QPs, and the penalty MPC's fixed-cost solve.

Run ``python bench/mpc_speed.py`` (``--help`` for options). For each solver an MPC agent
runs episodes of the paper-protocol env; its per-step solve time (forming the QP's
vectors, the qpsolvers call, the result checks) is reported as median and 99th
percentile. The QPs of those steps are recorded and replayed through the solver's own
Python interface: Clarabel (a new solver per QP, as qpsolvers does, and one solver
updated in place), DAQP (``daqp.solve``), OSQP (one solver set up once, vectors updated,
warm-started). Every solution is checked against the constraints. Last, a violent dive
shows the hard MPC keeping the thrust limits where the penalty MPC exceeds them.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import qpsolvers
import scipy.sparse as sp

import rov_gym  # noqa: F401
from rov_gym.baselines import make_agent
from rov_gym.baselines.paper_protocol import PAPER_ENV_KWARGS, run_episode
from rov_gym.metrics import episode_metrics

VIOLENT_DIVE = {"start_depth": 0.5, "end_depth": 4.5, "start_time": 1.0, "duration": 2.0,
                "blend_time": 1.0}  # fmt: skip


def _us(times: list[float]) -> tuple[float, float]:
    t = np.asarray(times) * 1e6
    return float(np.median(t)), float(np.percentile(t, 99))


def _violation(qp, x: np.ndarray, h: np.ndarray | None) -> float:
    v = max(float(np.max(qp.lb - x)), float(np.max(x - qp.ub)))
    if h is not None:
        v = max(v, float(np.max(qp.g @ x - h)))
    return max(v, 0.0)


def record(agent, env, seeds) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """Run episodes and keep every step's QP vectors (q, h)."""
    recorded = []
    solve = agent._solve

    def spy(q, h, s0, u_prev):
        recorded.append((q.copy(), None if h is None else h.copy()))
        return solve(q, h, s0, u_prev)

    agent._solve = spy
    for s in seeds:
        run_episode(agent, env, s)
    agent._solve = solve
    return recorded


def direct_clarabel(qp, qps, persistent: bool) -> tuple[list[float], float]:
    import clarabel

    n = qp.n_var
    rows = [sp.identity(n, format="csc"), -sp.identity(n, format="csc")]
    if qp.g is not None:
        rows.insert(0, sp.csc_matrix(qp.g))
    a = sp.vstack(rows, format="csc")
    p = sp.triu(sp.csc_matrix(qp.p), format="csc")
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    cones = [clarabel.NonnegativeConeT(a.shape[0])]
    times, worst = [], 0.0
    solver = None
    for q, h in qps:
        b = np.concatenate([[] if h is None else h, qp.ub, -qp.lb])
        t = time.perf_counter()
        if persistent and solver is not None:
            solver.update(q=q, b=b)
        else:
            solver = clarabel.DefaultSolver(p, q, a, b, cones, settings)
        x = np.array(solver.solve().x)
        times.append(time.perf_counter() - t)
        worst = max(worst, _violation(qp, x, h))
    return times, worst


def direct_daqp(qp, qps, *_) -> tuple[list[float], float]:
    from ctypes import c_int

    import daqp

    g = np.zeros((0, qp.n_var)) if qp.g is None else qp.g
    sense = np.zeros(qp.n_var + g.shape[0], dtype=c_int)
    times, worst = [], 0.0
    for q, h in qps:
        upper = np.concatenate([qp.ub, [] if h is None else h])
        lower = np.concatenate([qp.lb, np.full(g.shape[0], -1e30)])
        t = time.perf_counter()
        x, _, flag, _ = daqp.solve(qp.p, q, g, upper, lower, sense)
        times.append(time.perf_counter() - t)
        worst = max(worst, _violation(qp, np.asarray(x), h) if flag > 0 else np.inf)
    return times, worst


def direct_osqp(qp, qps, *_) -> tuple[list[float], float]:
    import osqp

    n = qp.n_var
    rows = [sp.identity(n, format="csc")] + ([] if qp.g is None else [sp.csc_matrix(qp.g)])
    a = sp.vstack(rows, format="csc")
    m_g = 0 if qp.g is None else qp.g.shape[0]
    solver = osqp.OSQP()
    q0, h0 = qps[0]
    solver.setup(
        sp.triu(sp.csc_matrix(qp.p), format="csc"), q0, a,
        np.concatenate([qp.lb, np.full(m_g, -np.inf)]),
        np.concatenate([qp.ub, [] if h0 is None else h0]),
        verbose=False, eps_abs=1e-5, eps_rel=1e-5,
    )  # fmt: skip
    times, worst = [], 0.0
    for q, h in qps:
        t = time.perf_counter()
        solver.update(q=q, u=np.concatenate([qp.ub, [] if h is None else h]))
        x = solver.solve().x
        times.append(time.perf_counter() - t)
        worst = max(worst, _violation(qp, np.asarray(x), h))
    return times, worst


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2, help="episodes per solver (600 steps)")
    parser.add_argument("--control-horizon", type=int, default=5, help="N_C (N_P is 20)")
    parser.add_argument("--rate-limit", type=float, default=None, help="Delta U bound (N/step)")
    args = parser.parse_args(argv)
    env = gym.make("PoseiBoT-Depth-v0", **PAPER_ENV_KWARGS)
    seeds = list(range(args.episodes))
    kw = {"horizon": 20, "control_horizon": args.control_horizon, "rate_limit": args.rate_limit}
    print(
        f"MPC per-step solve time, N_P = 20, N_C = {args.control_horizon}, "
        f"{args.episodes * env.unwrapped.n_steps} steps per row (us; median / p99)"
    )
    print(f"{'configuration':<44}{'median':>9}{'p99':>9}{'max violation':>15}")
    recorded = None
    for solver in [s for s in ("clarabel", "daqp", "osqp") if s in qpsolvers.available_solvers] + [
        s for s in qpsolvers.available_solvers if s not in ("clarabel", "daqp", "osqp")
    ]:
        agent = make_agent("mpc", env, solver=solver, **kw)
        qps = record(agent, env, seeds)
        recorded = recorded or (agent.qp, qps)
        med, p99 = _us(agent.stats.solve_times)
        flag = f"{agent.stats['failures']} failures" if agent.stats["failures"] else "0 (checked)"
        print(f"{'qpsolvers ' + solver:<44}{med:>9.1f}{p99:>9.1f}{flag:>15}")
        direct = {
            "clarabel": [("new solver per QP", direct_clarabel, (False,)),
                         ("one solver, update(q, b)", direct_clarabel, (True,))],
            "daqp": [("daqp.solve", direct_daqp, ())],
            "osqp": [("set up once, update, warm start", direct_osqp, ())],
        }.get(solver, [])  # fmt: skip
        for label, fn, extra in direct:
            times, worst = fn(agent.qp, qps, *extra)
            med, p99 = _us(times)
            print(f"{'  direct ' + solver + ': ' + label:<44}{med:>9.1f}{p99:>9.1f}{worst:>15.2g}")
    agent = make_agent("mpc", env, solver="daqp", interface="direct", **kw)
    for s in seeds:
        run_episode(agent, env, s)
    med, p99 = _us(agent.stats.solve_times)
    flag = f"{agent.stats['failures']} failures" if agent.stats["failures"] else "0 (checked)"
    print(f"{'agent, interface=direct (daqp.solve)':<44}{med:>9.1f}{p99:>9.1f}{flag:>15}")
    pen = make_agent("penalty-mpc", env, **kw)
    for s in seeds:
        run_episode(pen, env, s)
    med, p99 = _us(pen.stats.solve_times)
    print(f"{'penalty MPC (Cholesky factored once)':<44}{med:>9.1f}{p99:>9.1f}{'soft':>15}")

    print("\nViolent dive (0.5 m to 4.5 m in 2 s): commands beyond the 100 N limit")
    dive = gym.make("PoseiBoT-Depth-v0", trajectory=VIOLENT_DIVE, episode_duration=10.0)
    for name, extra in (
        ("mpc", {"solver": "clarabel"}),
        ("mpc", {"solver": "daqp", "interface": "direct"}),
        ("penalty-mpc", {}),
    ):
        agent = make_agent(name, dive, **extra)
        ep = episode_metrics(run_episode(agent, dive, 0), dive.unwrapped.config)
        med, _ = _us(agent.stats.solve_times)
        label = f"{name} {extra.get('solver', '')} {extra.get('interface', '')}".strip()
        print(
            f"  {label:<24} steps over the limit {agent.stats['clipped']:>3}, largest excess "
            f"{agent.stats['max_violation']:5.1f} N, depth MSE {ep.mse_z:.3f} m^2, "
            f"median solve {med:.0f} us"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
