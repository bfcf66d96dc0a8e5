"""Bring an agent trained elsewhere with stable-baselines3 onto the leaderboard.

An SB3 ``.zip`` (``model.save``) and a VecNormalize ``.pkl`` hold pickled Python objects:
loading them runs code from the file. The leaderboard never does that. This command does
it once, on your own machine, for files you made yourself or trust, and writes an agent
directory of plain data (:func:`rov_gym.train.agent_io.save_agent`: safetensors and
JSON) that the leaderboard then loads safely::

    python -m rov_gym.train.export_sb3 my_ppo.zip agents/my-ppo --vecnormalize vecnorm.pkl
    rov-leaderboard --agents pd,agents/my-ppo

``OUT`` follows the rules of every output folder (:mod:`rov_gym.outputs`): an agent already
there is replaced whole only with ``--force``, and the directory appears complete or not at
all. Bad input exits with status 2 and a one-line message.

The model must be PPO, SAC or TD3 with an MLP policy on PoseiBoT-Depth-v0's observation
(or on the observation of the rov_gym.wrappers it was trained through: ``--wrappers``
takes their JSON). Its env keyword arguments are recorded from ``--scenario`` and
``--env-kwargs``.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rov_gym.cli_args import Parser, exit_usage
from rov_gym.outputs import OutputError, check_output_dir, staged_output

PROG = "python -m rov_gym.train.export_sb3"


def export(
    model_path: str | Path,
    out: str | Path,
    *,
    vecnormalize_path: str | Path | None = None,
    env_kwargs: dict | None = None,
    wrappers: list | None = None,
    algo: str | None = None,
) -> Path:
    """Load an SB3 model (this unpickles it: trusted files only) and save it as an agent dir."""
    from rov_gym.train.agent_io import save_agent

    model, algo = _load_model(model_path, algo)
    _check_observation_shape(model, model_path, env_kwargs, wrappers)
    vec_normalize = None
    if vecnormalize_path is not None:
        vec_normalize = _load_vecnormalize(vecnormalize_path, env_kwargs)
    return save_agent(
        out,
        algo=algo,
        model=model,
        vec_normalize=vec_normalize,
        env_id="PoseiBoT-Depth-v0",
        env_kwargs=env_kwargs or {},
        hyperparameters={},
        seed=int(getattr(model, "seed", None) or 0),
        timesteps=int(model.num_timesteps),
        wrappers=wrappers,
        extra_metadata={"exported_from": str(model_path)},
    )


def _load_model(model_path: str | Path, algo: str | None) -> tuple[Any, str]:
    """The SB3 model of ``model_path`` and its algorithm: ``algo``'s, or the first of PPO,
    SAC and TD3 that loads it with its own policy class."""
    from stable_baselines3 import PPO, SAC, TD3

    classes = {"ppo": PPO, "sac": SAC, "td3": TD3}
    policies = {"ppo": "ActorCriticPolicy", "sac": "SACPolicy", "td3": "TD3Policy"}
    for name in [algo] if algo is not None else list(classes):
        try:
            candidate = classes[name].load(str(model_path), device="cpu")
        except Exception as e:  # noqa: BLE001  (not this algorithm's archive)
            if algo is not None:
                raise ValueError(
                    f"{model_path}: cannot be loaded as a {name.upper()} model "
                    f"({type(e).__name__}: {e})"
                ) from None
            continue
        if type(candidate.policy).__name__ == policies[name]:
            return candidate, name
    raise ValueError(f"{model_path}: not a PPO, SAC or TD3 model saved by stable-baselines3")


def _check_observation_shape(model: Any, model_path: str | Path, env_kwargs: dict | None,
                             wrappers: list | None) -> None:  # fmt: skip
    """Without wrappers, the model must observe what PoseiBoT-Depth-v0 with ``env_kwargs``
    gives."""
    import gymnasium as gym

    import rov_gym  # noqa: F401

    env = gym.make("PoseiBoT-Depth-v0", **(env_kwargs or {}))
    try:
        env_shape = env.observation_space.shape
    finally:
        env.close()
    if not wrappers and tuple(model.observation_space.shape) != tuple(env_shape):
        raise ValueError(
            f"{model_path}: the model observes shape {tuple(model.observation_space.shape)}, "
            f"PoseiBoT-Depth-v0 with these env kwargs gives {tuple(env_shape)}; pass the env "
            "kwargs it was trained with (--scenario, --env-kwargs) or its --wrappers"
        )


def _load_vecnormalize(vecnormalize_path: str | Path, env_kwargs: dict | None) -> Any:
    """The ``VecNormalize`` statistics of ``vecnormalize_path`` (unpickled: trusted files
    only), loaded for PoseiBoT-Depth-v0 with ``env_kwargs``."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = DummyVecEnv([lambda: gym.make("PoseiBoT-Depth-v0", **(env_kwargs or {}))])
    try:
        return VecNormalize.load(str(vecnormalize_path), venv)
    except Exception as e:  # noqa: BLE001  (unpickling or a space mismatch)
        raise ValueError(
            f"--vecnormalize {vecnormalize_path}: cannot be loaded for this env "
            f"({type(e).__name__}: {e})"
        ) from None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (2 for bad input)."""
    p = Parser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("model", type=Path, help="the SB3 .zip (loaded with SB3: trusted files only)")
    p.add_argument("out", type=Path, help="the agent directory to write")
    p.add_argument("--vecnormalize", type=Path, default=None, help="VecNormalize .pkl, if any")
    p.add_argument("--algo", choices=("ppo", "sac", "td3"), default=None)
    p.add_argument("--scenario", default=None, help="the scenario the agent was trained on")
    p.add_argument("--env-kwargs", default=None, help="env keyword arguments as JSON")
    p.add_argument("--wrappers", default=None, help="its rov_gym.wrappers as a JSON list")
    p.add_argument("--force", action="store_true", help="replace an agent already in OUT")
    args = p.parse_args(argv)
    try:
        if not args.model.is_file():
            raise ValueError(f"{args.model}: no such file")
        if args.vecnormalize is not None and not args.vecnormalize.is_file():
            raise ValueError(f"--vecnormalize {args.vecnormalize}: no such file")
        env_kwargs: dict[str, Any] = {}
        if args.scenario is not None:
            from rov_gym.scenarios import get_scenario

            env_kwargs = dict(get_scenario(args.scenario).env_kwargs)
        if args.env_kwargs is not None:
            extra = json.loads(args.env_kwargs)
            if not isinstance(extra, dict):
                raise ValueError(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
            from rov_gym.scenarios import merge_kwargs

            env_kwargs = merge_kwargs(env_kwargs, extra)
        _check_env_kwargs(env_kwargs)
        wrappers = json.loads(args.wrappers) if args.wrappers else None
        if wrappers is not None and not isinstance(wrappers, list):
            raise ValueError(f"--wrappers must be a JSON list, got {args.wrappers!r}")
        out = _check_out(args.out, args.force)
    except (OutputError, ValueError, KeyError, TypeError) as e:
        return exit_usage(PROG, str(e))
    try:
        # the same output mechanism as every command: a temporary sibling renamed into place
        with staged_output(out, "export_sb3", {"exported_from": str(args.model)}) as tmp:
            export(args.model, tmp, vecnormalize_path=args.vecnormalize,
                   env_kwargs=env_kwargs, wrappers=wrappers, algo=args.algo)  # fmt: skip
    except (ValueError, KeyError, TypeError) as e:
        return exit_usage(PROG, str(e))
    except OSError as e:
        print(f"{PROG}: error: could not write {out} ({e}); nothing was changed", file=sys.stderr)
        return 1
    print(f"wrote the agent directory {out} (plain data: safetensors and JSON)")
    return 0


def _check_env_kwargs(env_kwargs: dict) -> None:
    import gymnasium as gym

    import rov_gym  # noqa: F401

    try:
        gym.make("PoseiBoT-Depth-v0", **env_kwargs).close()
    except (TypeError, ValueError) as e:
        raise ValueError(f"the env rejects the env kwargs {env_kwargs}: {e}") from None


def _check_out(out: Path, force: bool) -> Path:
    """``OUT`` checked as every command checks its output folder; with ``--force`` an
    agent directory written elsewhere by ``save_agent`` (no run marker) may be replaced."""
    try:
        return check_output_dir(out, force=force, flag="OUT", command="export_sb3")
    except OutputError:
        from rov_gym.train.agent_io import FORMAT_NAME, METADATA_FILE

        try:
            ours = json.loads((out / METADATA_FILE).read_text()).get("format") == FORMAT_NAME
        except (OSError, ValueError, AttributeError):
            ours = False
        if not (force and ours):
            raise
        return out


if __name__ == "__main__":
    sys.exit(main())
