"""The callbacks of a training run, as stable-baselines3 callbacks combined by ``CallbackList``.

:class:`HeldOutEvaluation` scores the policy every ``eval_freq`` steps on the held-out
seeds (the leaderboard's figures, :mod:`rov_gym.train.evaluation`), keeps the best agent
in ``OUT/best`` and the curve in ``OUT/evaluations.json``; :class:`PeriodicCheckpoint`
writes the resumable state every ``checkpoint_freq`` steps (:mod:`rov_gym.train.checkpoints`).
Both are :class:`Periodic`: they act at the start of a rollout, after the algorithm's
update for the data collected so far, so that what they save holds the weights that
belong to its step count; in ``CallbackList([evaluation, checkpoint, ...])`` the
evaluation comes first.
:class:`RunClock` is the run's wall time across resumes, which both record.
:class:`StepsBar` is the run's progress bar, over the steps the run will actually take
(SB3 trains in whole rollouts, so a run may take more than ``--timesteps``); the
evaluation prints its line (:func:`evaluation_line`) above it.

SB3's own ``EvalCallback`` and ``CheckpointCallback`` are not used: the first scores the
wrapped training env with SB3's return, the second writes cloudpickle files
(:mod:`rov_gym.train.training`).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from rov_gym.train.agent_io import atomic_write_json, save_agent
from rov_gym.train.checkpoints import save_checkpoint
from rov_gym.train.evaluation import EVAL_FIGURES, evaluate, predictor, task_config
from rov_gym.train.mixture import combined_cost


class RunClock:
    """Wall time of a run (s) since it started, plus ``offset`` (the time of the runs it
    resumes)."""

    def __init__(self, offset: float = 0.0) -> None:
        self.start = time.perf_counter()
        self.offset = float(offset)

    def elapsed(self) -> float:
        """Seconds of the whole run so far."""
        return self.offset + time.perf_counter() - self.start


def _seeds_text(seeds: Sequence[int]) -> str:
    seeds = list(seeds)
    if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"seeds {seeds[0]}-{seeds[-1]}"
    return f"seeds {', '.join(map(str, seeds))}"


def evaluation_line(row: dict, best: dict, baselines: dict, seeds: Sequence[int],
                    seed: int | None = None) -> str:  # fmt: skip
    """One held-out evaluation as ``rov-train`` prints it: the step, the task cost, the best
    so far (and its step), and PD's and MPC's task costs on the same seeds."""
    who = "" if seed is None else f"seed {seed}, "
    refs = ", ".join(f"{name} {fig['cost']:.3g}" for name, fig in baselines.items())
    return (
        f"rov-train: {who}step {row['timesteps']:,}: task cost {row['cost']:.3g} "
        f"(best {best['cost']:.3g} at {best['timesteps']:,})"
        + (f"; {refs} on the same {_seeds_text(seeds)}" if refs else "")
    )


class StepsBar(BaseCallback):
    """A progress bar (tqdm, on stderr) over the steps the run takes: from ``initial``
    (a resumed run's steps) to ``total`` (:func:`rov_gym.train.training.planned_timesteps`);
    it counts the steps actually run, and the total follows them if the run goes further.
    :meth:`write` prints a line above the bar (on stdout)."""

    def __init__(self, total: int, initial: int = 0, enabled: bool = True) -> None:
        super().__init__(0)
        self.total, self.initial, self.enabled = int(total), int(initial), enabled
        self.bar: Any = None

    def _on_training_start(self) -> None:
        if not self.enabled:
            return
        try:
            from tqdm import tqdm
        except ImportError:  # no tqdm: no bar, the lines still print
            return
        self.bar = tqdm(total=self.total, initial=self.initial, unit="step", unit_scale=True,
                        desc="steps", file=sys.stderr, dynamic_ncols=True)  # fmt: skip

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
            if self.bar.n > self.bar.total:
                self.bar.total = self.bar.n
        return True

    def _on_training_end(self) -> None:
        self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def write(self, line: str) -> None:
        """``line`` on stdout, above the bar while there is one."""
        if self.bar is not None:
            self.bar.write(line, file=sys.stdout)
        else:
            print(line, flush=True)


class Periodic(BaseCallback):
    """Calls :meth:`act` at the first rollout start at or after each multiple of ``every``
    steps (of the model's step count, which a resumed run continues).

    The start of a rollout comes after the algorithm's update for the data collected so
    far, so that what :meth:`act` saves holds the weights that belong to its step count.
    """

    def __init__(self, every: int, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.every = int(every)
        self._due = 0

    def _following(self, now: int) -> int:
        return (now // self.every + 1) * self.every

    def _init_callback(self) -> None:
        # the model's own counter: BaseCallback.num_timesteps is still 0 here (SB3 sets it
        # in on_training_start, after this), which on a resumed run scheduled an
        # evaluation at the resume step a second time
        self._due = self._following(self.model.num_timesteps)

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        now = self.model.num_timesteps
        if now >= self._due:
            self._due = self._following(now)
            self.act(self.model)

    def act(self, model: Any) -> Any:
        """What the callback does when it is due."""
        raise NotImplementedError


class HeldOutEvaluation(Periodic):
    """Every ``config.eval_freq`` steps: the policy on ``config.eval_seeds``, best agent kept.

    Parameters
    ----------
    config:
        The run's :class:`rov_gym.train.training.TrainConfig`.
    vec_normalize:
        The training env's ``VecNormalize`` (its statistics normalize the observations and
        are saved with the agent), or ``None``.
    pipeline:
        The learner's transforms (:func:`rov_gym.wrappers.from_specs`), or ``None``.
    clock:
        The run's :class:`RunClock`.
    history:
        The evaluations of the run so far (a resumed run's, up to its checkpoint): the
        curve goes on from them and the best of them stays best until beaten.
    say:
        Called with each evaluation's line (:func:`evaluation_line`); ``None``: silent.
    baselines:
        Returns PD's and MPC's figures on the evaluation seeds (``{"PD": {"cost": ...}}``),
        computed once, at the first evaluation that prints.
    """

    def __init__(self, config: Any, vec_normalize: Any | None, pipeline: Any | None,
                 clock: RunClock, history: Sequence[dict] = (), verbose: int = 0,
                 say: Callable[[str], None] | None = None,
                 baselines: Callable[[], dict] | None = None) -> None:  # fmt: skip
        super().__init__(config.eval_freq, verbose)
        self.config, self.vec_normalize, self.pipeline, self.clock = (
            config, vec_normalize, pipeline, clock)  # fmt: skip
        self.say, self._baselines = say, baselines
        self.history: list[dict] = list(history)
        self.best: dict | None = min(self.history, key=lambda r: r["cost"]) if history else None

    def act(self, model: Any) -> dict:
        return self.evaluate(model)

    def evaluate(self, model: Any) -> dict:
        """Score ``model`` now: append the row to ``evaluations.json`` and the logger, and
        save it as ``best`` if its cost is the lowest so far; return the row."""
        config = self.config
        rows = []
        for scenario, kwargs in config.components():
            pipeline = self.pipeline
            if config.mixture and pipeline:  # the transforms as built for this component
                from rov_gym.wrappers import from_specs

                pipeline = from_specs(config.wrappers, task_config(config.env_id, kwargs))
            reset = pipeline.reset if pipeline else None  # memory transforms forget
            loop = pipeline.set_loop if pipeline else None  # each episode's own loop
            figures = evaluate(predictor(model, self.vec_normalize, pipeline), config.env_id,
                               kwargs, config.eval_seeds, reset=reset, loop=loop)  # fmt: skip
            rows.append({"scenario": scenario,
                         **{k: v for k, v in figures.items() if k != "episodes"}})  # fmt: skip
        row = {k: v for k, v in rows[0].items() if k != "scenario"}
        if config.mixture:  # the score: the geometric mean of the components' costs
            row["cost"] = combined_cost([r["cost"] for r in rows])
            row["terminations"] = int(sum(r["terminations"] for r in rows))
            row["components"] = rows
        row["timesteps"] = int(model.num_timesteps)
        row["wall_time"] = self.clock.elapsed()
        self.history.append(row)
        atomic_write_json(config.out / "evaluations.json", self.history)
        for key in EVAL_FIGURES:
            model.logger.record(f"eval/{key}", row[key])
        if self.best is None or row["cost"] < self.best["cost"]:
            self.best = row
            self.save_agent(model, config.out / "best", row)
        if self.say is not None:
            refs = self._baselines() if self._baselines is not None else {}
            self.say(evaluation_line(row, self.best, refs, config.eval_seeds))
        return row

    def save_agent(self, model: Any, where: Path, row: dict) -> None:
        """Write ``model`` as an agent directory (:func:`rov_gym.train.agent_io.save_agent`)
        with the evaluation ``row`` and the training details in its metadata."""
        from rov_gym.train import sbx_backend

        config = self.config
        impl = {"implementation": config.impl}
        if config.impl == "sbx":
            impl["implementation_versions"] = sbx_backend.versions()
        save_agent(
            where,
            algo=config.algo,
            # an SBX model is saved as the SB3 policy its actor's weights are copied into
            model=sbx_backend.torch_twin(model, config.algo) if config.impl == "sbx" else model,
            vec_normalize=self.vec_normalize,
            env_id=config.env_id,
            env_kwargs=config.env_kwargs,
            hyperparameters=config.hyperparams,
            seed=config.seed,
            timesteps=int(model.num_timesteps),
            wrappers=self.pipeline.specs() if self.pipeline else [],
            extra_metadata={
                "evaluation": {**row, "seeds": list(config.eval_seeds)},
                "training": {
                    **impl,
                    "scenario": config.scenario,
                    "budget_timesteps": config.timesteps,
                    "wall_time_s": row["wall_time"],
                    "n_threads": config.n_threads,
                    "device": str(model.device),  # the device used, not the one asked for
                    "n_envs": int(config.hyperparams.get("n_envs", 1)),
                    "vectorized_env": type(model.get_env().unwrapped).__name__,
                    **(
                        {
                            "mixture": [
                                {**c.to_json(), "reward_weight": w}
                                for c, w in zip(config.mixture, config.reward_weights()[1:])
                            ]
                        }
                        if config.mixture
                        else {}
                    ),  # fmt: skip
                },
            },
        )


class PeriodicCheckpoint(Periodic):
    """Every ``config.checkpoint_freq`` steps: the resumable state in
    ``OUT/checkpoints/step_<n>`` (:func:`rov_gym.train.checkpoints.save_checkpoint`).

    Parameters
    ----------
    config:
        The run's :class:`rov_gym.train.training.TrainConfig`.
    vec_normalize:
        The training env's ``VecNormalize`` (its statistics are saved), or ``None``.
    clock:
        The run's :class:`RunClock` (its time is saved, a resumed run goes on from it).
    """

    def __init__(self, config: Any, vec_normalize: Any | None, clock: RunClock,
                 verbose: int = 0) -> None:  # fmt: skip
        super().__init__(config.checkpoint_freq, verbose)
        self.config, self.vec_normalize, self.clock = config, vec_normalize, clock

    def act(self, model: Any) -> Path:
        return self.save(model)

    def save(self, model: Any) -> Path:
        """Write ``model``'s state now; return the checkpoint folder."""
        where = self.config.out / "checkpoints" / f"step_{model.num_timesteps}"
        return save_checkpoint(where, self.config, model, self.vec_normalize,
                               self.clock.elapsed())  # fmt: skip
