"""The agents the leaderboard knows: how each is named, found, checked and built in any process.

An agent is named by a built-in name (:func:`builtin_agents`, kept in
:mod:`rov_gym.eval.names`: the classical agents of :mod:`rov_gym.baselines`, the agents and
families shipped in ``eval/agents``), or by the
path of an agent directory written by ``rov-train`` or of a *family*: a folder of agent
directories, one per training seed (``rov-train --seeds 0-4`` writes one). Directories
are read by :func:`rov_gym.train.agent_io.load_agent`, which never executes code from
them; a malformed or tampered directory is refused with its error and the other agents
are still scored. A shipped agent whose directory is missing is reported as unavailable.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rov_gym.eval import names as agent_names
from rov_gym.eval.agent_parameters import (  # noqa: F401  (kept importable from here)
    accepted_parameters,
    check_parameters,
    effective_parameters,
)
from rov_gym.eval.agent_spec import (  # noqa: F401  (kept importable from here)
    FINAL_SUFFIX,
    AgentRefused,
    AgentSpec,
    AgentUnavailable,
    UnknownAgentError,
)
from rov_gym.eval.names import (  # noqa: F401  (where the leaderboard's names are kept)
    METADATA,
    SHIPPED_AGENTS,
    SHIPPED_DIR,
    builtin_agents,
    classical_agents,
    family_members,
    final_members,
    is_agent_dir,
    is_run_dir,
    named_classical_agents,
)


def _label(path: Path, taken: dict) -> str:
    """A short name for an agent directory: its folder name, with the parent's when the
    folder is ``best``/``final`` or a seed of a run (``runs/sac/best`` -> ``sac/best``),
    or its path on a clash."""
    p = path.resolve()
    label = p.name or str(path)
    if label in ("best", "final") or label.startswith("seed_"):
        label = f"{p.parent.name}/{label}"
    return label if label not in taken and label not in builtin_agents() else str(path)


def resolve_agents(names: Sequence[str], final: bool = False) -> list[AgentSpec]:
    """Agent specs for built-in names and agent or family paths, in order, without repeats.

    A ``rov-train`` run folder is one agent: its ``best/`` (``final/`` with ``final=True``),
    with its ``final/`` scored beside it (:attr:`AgentSpec.finals`); a folder of run
    folders is a family of their ``best/`` (or ``final/``) agents.

    Raises
    ------
    UnknownAgentError
        For a name that is neither built in nor an existing directory (the message lists
        the built-in names and says what a directory must hold).
    """
    from rov_gym.eval.names import entry_point_agents, registered_agents
    from rov_gym.eval.user_agents import looks_like_target, split_parameters

    specs: dict[str, AgentSpec] = {}
    builtin = builtin_agents()
    registered, plugins = registered_agents(), entry_point_agents()
    for raw in names:
        if not isinstance(raw, str):
            raise UnknownAgentError(f"agent {raw!r}: an agent is named by a string")
        name = raw.strip()
        if not name:
            continue
        if (
            "?" in name
            or looks_like_target(name.partition("?")[0])
            or (name in registered or name in plugins)
        ):
            user = _user_spec(name, builtin, registered, plugins, split_parameters)
            if user is not None:
                specs.setdefault(user.name, user)
                continue
        if name in named_classical_agents() or name.startswith("mpc-sysid:"):
            spec = AgentSpec(name, "classical")
        elif name in builtin:
            spec = _folder_spec(name, agent_names.SHIPPED_DIR / name, final)
        elif os.sep in name or "/" in name or Path(name).exists():
            spec = _folder_spec(_label(_agent_dir(name, builtin), specs), Path(name), final)
        else:
            raise _unknown_agent(name, builtin, [*registered, *plugins])
        specs.setdefault(spec.name, spec)
    return list(specs.values())


def _agent_dir(name: str, builtin: Sequence[str]) -> Path:
    """The path ``name`` if it is a directory; a stable-baselines3 ``.zip`` or a missing
    path is refused (:class:`UnknownAgentError`)."""
    path = Path(name)
    if path.suffix.lower() == ".zip":
        raise UnknownAgentError(
            f"{name!r} is a stable-baselines3 .zip, which holds pickled Python objects "
            "that the leaderboard never loads; convert it into an agent directory "
            "first: python -m rov_gym.train.export_sb3 MODEL.zip OUT_DIR "
            "(docs/training.md, 'Agents trained elsewhere')"
        )
    if not path.is_dir():
        raise UnknownAgentError(
            f"agent directory {name!r} does not exist (or is not a directory); "
            f"built-in agents: {', '.join(builtin)}"
        )
    return path


def _unknown_agent(name: str, builtin: Sequence[str], extra: Sequence[str]) -> UnknownAgentError:
    """The error for a name that is no agent: the near names, and every kind of name allowed
    (the built-in ones, the registered or installed ``extra`` ones)."""
    from rov_gym.eval.user_agents import suggestions

    known = [*builtin, *extra]
    return UnknownAgentError(
        f"unknown agent {name!r}{suggestions(name, known)} built-in agents: "
        f"{', '.join(builtin)}"
        + (f", registered or installed agents: {', '.join(extra)}" if extra else "")
        + ", the path of an agent directory (or a family folder of them) written by "
        "rov-train, or your controller as module:Class or file.py:Class "
        "(docs/controllers.md)"
    )


def _user_spec(raw: str, builtin: Sequence[str], registered: dict, plugins: dict,
               split: Callable) -> AgentSpec | None:  # fmt: skip
    """The spec of a user agent or of a built-in name with parameters; None for a name that
    is not one (a ``module:attr`` that turns out to be a directory, ``mpc-sysid:DIR``)."""
    from rov_gym.eval.names import check_plugin_name
    from rov_gym.eval.user_agents import AgentTargetError, import_target, looks_like_target

    base, params = split(raw)
    pairs = tuple(sorted(params.items()))
    if base in named_classical_agents() or base.startswith("mpc-sysid:"):
        if not params:
            return None
        return AgentSpec(raw, "classical", params=pairs, target=base)
    if base in registered:
        return AgentSpec(raw, "factory", factory=registered[base], params=pairs, source=base)
    if base in plugins:
        try:
            check_plugin_name(base)
            import_target(plugins[base], base)  # a broken plugin is refused now, by name
        except AgentTargetError as e:
            raise UnknownAgentError(f"{e} (entry point {base} = {plugins[base]})") from None
        return AgentSpec(raw, "user", target=plugins[base], params=pairs, source=base)
    if base in builtin or Path(base).is_dir():
        if params:
            raise UnknownAgentError(
                f"agent {raw!r}: parameters after '?' are for classical agents and your own "
                "controllers, not for agent directories"
            )
        return None
    if not looks_like_target(base):
        from rov_gym.eval.user_agents import suggestions

        raise UnknownAgentError(
            f"unknown agent {base!r}"
            f"{suggestions(base, [*builtin, *registered, *plugins])} parameters after '?' "
            "follow a built-in name, a registered name or module:Class / file.py:Class"
        )
    try:
        import_target(base, raw)
    except AgentTargetError as e:
        raise UnknownAgentError(str(e)) from None
    return AgentSpec(raw, "user", target=base, params=pairs)


def _path_spec(name: str, path: Path) -> AgentSpec:
    members = family_members(path)
    if members:
        return AgentSpec(name, "family", str(path), members=tuple(str(m) for m in members))
    return AgentSpec(name, "dir", str(path))


def _folder_spec(name: str, path: Path, final: bool = False) -> AgentSpec:
    """The spec of a run folder (one agent), of a family with ``final/`` agents beside its
    ``best/`` ones or scored instead of them (``final``), else :func:`_path_spec`'s."""
    if is_run_dir(path):
        if final:
            if not is_agent_dir(path / "final"):
                raise UnknownAgentError(
                    f"run folder {display_path(str(path))} has no final/ agent (the run did not "
                    "finish); score its best/ without --final"
                )
            return AgentSpec(name, "dir", str(path / "final"))
        finals = tuple(str(m) for m in final_members([path / "best"]))
        return AgentSpec(name, "dir", str(path / "best"), finals=finals)
    members = family_members(path, final)
    if final and not members and family_members(path):
        raise UnknownAgentError(
            f"family {display_path(str(path))} has no run folder with a final/ agent; score "
            "its best/ agents without --final"
        )
    finals = () if final else tuple(str(m) for m in final_members(members))
    if members and (final or finals):
        return AgentSpec(
            name, "family", str(path), members=tuple(str(m) for m in members), finals=finals
        )
    return _path_spec(name, path)


def use_final(specs: Sequence[AgentSpec]) -> list[AgentSpec]:
    """``specs`` with every run folder's and family's ``final/`` agents as the row instead
    of their ``best/`` ones (``rov-leaderboard --final``); other agents as they are.

    Raises
    ------
    UnknownAgentError
        For a run folder or a family none of whose runs has a ``final/`` agent.
    """
    out = []
    for spec in specs:
        path = None if spec.path is None else Path(spec.path)
        if (
            spec.kind == "dir"
            and path is not None
            and path.name == "best"
            and (is_run_dir(path.parent))
        ):
            spec = _folder_spec(spec.name, path.parent, final=True)
        elif spec.kind == "family" and any(Path(m).name == "best" for m in spec.members):
            spec = _folder_spec(spec.name, path, final=True)
        out.append(spec)
    return out


# ------------------------------------------------------------------------- loading
_LOADED: dict[str, Any] = {}  # learned agents loaded in this process, by path


def single_thread() -> None:
    """One PyTorch thread: the same arithmetic in every process, and no oversubscription."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def _load_dir_agent(path: str) -> Any:
    """``load_agent(path)`` with its failures sorted into refused or unavailable."""
    if not Path(path).is_dir():
        raise AgentUnavailable(f"agent directory {display_path(path)} not found")
    try:
        from rov_gym.train.agent_io import AgentFormatError, load_agent
    except ImportError as e:
        raise AgentUnavailable(
            f"learned agents need the eval extra (pip install 'rov-gym[eval]'): {e}"
        ) from e
    try:
        return load_agent(path)
    except AgentFormatError as e:
        raise AgentRefused(str(e)) from e
    except ImportError as e:  # an agent that acts through torch, where torch is absent
        raise AgentUnavailable(str(e)) from e
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise AgentRefused(f"{path}: {type(e).__name__}: {e}") from e


def cached_agent(path: str) -> Any:
    """The learned agent of ``path``, loaded once per process."""
    if path not in _LOADED:
        _LOADED[path] = _load_dir_agent(path)
        single_thread()
    return _LOADED[path]


def check_agent(spec: AgentSpec) -> dict:
    """What the leaderboard says about ``spec``; raises if it cannot be built.

    Directories are loaded (and so validated) once; classical agents need the
    ``rov_gym.baselines`` packages.

    Returns
    -------
    dict
        ``kind``, and for directories and families ``path``, ``algo``, ``trained_on`` (the
        scenario whose env kwargs the agent was trained with), ``env_kwargs`` (those
        kwargs, a family's first run's), for families ``runs`` (how many training runs),
        and where the metadata records the figures of a run's ``final/`` agent (a shipped
        agent, ``train/ship.py``) ``recorded_evaluations``: per run its ``seed``, ``best``
        (its ``test_evaluation``) and ``final`` (its ``final_evaluation``).

    Raises
    ------
    AgentUnavailable, AgentRefused
    """
    info: dict = {"kind": spec.kind}
    if spec.kind in ("dir", "family"):
        metas = [getattr(cached_agent(r.path), "metadata", None) or {} for r in spec.runs()]
        meta = metas[0]
        info["path"] = display_path(spec.path)
        info["algo"] = meta.get("algo")
        mixture = (meta.get("training") or {}).get("mixture") or []
        info["trained_on"] = trained_on(meta.get("env_kwargs"), mixture)
        info["env_kwargs"] = meta.get("env_kwargs")
        if mixture:  # the scenarios mixed into its training (rov-train --mix)
            info["mixture"] = mixture
        info["abs_path"] = str(Path(spec.path).resolve())
        info["weights"] = weights_provenance(spec)
        if spec.kind == "family":
            info["runs"] = len(metas)
            info["seeds"] = [m.get("seed") for m in metas]
        if any(m.get("final_evaluation") for m in metas):
            # a shipped run's final/ agent is not shipped, its figures are (train/ship.py)
            info["recorded_evaluations"] = [
                {"seed": m.get("seed"), "best": m.get("test_evaluation"),
                 "final": m.get("final_evaluation")}
                for m in metas
            ]  # fmt: skip
    elif spec.kind == "classical":
        try:
            from rov_gym.baselines import make_agent  # noqa: F401
        except ImportError as e:
            raise AgentUnavailable(
                f"the classical agents need the mpc extra (pip install 'rov-gym[mpc]'): {e}"
            ) from e
        info |= _classical_provenance(spec)
    elif spec.kind in ("user", "factory"):
        info |= _user_provenance(spec)
    return info


def _classical_provenance(spec: AgentSpec) -> dict:
    base = spec.target or spec.name
    if base.startswith("mpc-sysid:"):
        return {"agent": base, "parameters": dict(spec.params)}
    from rov_gym.baselines import make_agent
    from rov_gym.env import PoseiBoTDepthEnv

    out: dict = {"agent": base, "parameters": dict(spec.params)}
    if base in named_classical_agents():
        try:
            agent = make_agent(base, PoseiBoTDepthEnv(), **dict(spec.params))
        except (TypeError, ValueError) as e:
            raise AgentRefused(f"agent {spec.name!r}: {e}") from None
        out = {"module": type(agent).__module__, "class": type(agent).__qualname__} | out
        effective = effective_parameters(spec, agent)
        if effective is not None:
            out["effective_parameters"] = effective
    return out


def _user_provenance(spec: AgentSpec) -> dict:
    """``module``, ``class``, ``parameters`` (and ``path``, ``sha256`` for a file, ``entry_point``
    for a package's agent) of a user agent; a named one is built once on a default env to
    check its interface."""
    from rov_gym.env import PoseiBoTDepthEnv
    from rov_gym.eval.user_agents import AgentTargetError, check_interface, import_target

    try:
        if spec.kind == "user":
            _, info = import_target(spec.target, spec.name)
            if spec.source is not None:
                info = {"entry_point": spec.source, "target": spec.target} | info
        else:
            f = spec.factory
            info = {"module": getattr(f, "__module__", None),
                    "class": getattr(f, "__qualname__", type(f).__name__)}  # fmt: skip
            if spec.source is not None:
                info["registered"] = spec.source
        info["parameters"] = dict(spec.params)
        effective = effective_parameters(spec)
        if effective is not None:
            info["effective_parameters"] = effective
        if spec.kind == "user":  # a factory is only built in its episodes (it may be a stand-in)
            check_interface(_build_user(spec, PoseiBoTDepthEnv(), checked=False), spec.name)
    except AgentTargetError as e:
        raise AgentRefused(str(e)) from None
    except Exception as e:  # the user's constructor raised
        from rov_gym.eval.user_agents import user_frame

        raise AgentRefused(
            f"agent {spec.name!r}: building it raised {type(e).__name__}: {e}{user_frame(e)}"
        ) from None
    return info


def _build_user(spec: AgentSpec, env: Any, checked: bool = True) -> Any:
    from rov_gym.eval.user_agents import CheckedAgent, call_factory, import_target

    if spec.kind == "user":
        factory, _ = import_target(spec.target, spec.name)
    else:
        factory = spec.factory
    agent = call_factory(factory, env, dict(spec.params), spec.name)
    return CheckedAgent(agent, spec.name, env.action_space) if checked else agent


def display_path(path: str) -> str:
    """A shipped agent's path relative to the project (the same on every machine)."""
    p = Path(path).resolve()
    try:
        return p.relative_to(agent_names.SHIPPED_DIR.parent.parent).as_posix()
    except ValueError:
        return str(path)


def trained_on(env_kwargs: Any, mixture: Any = ()) -> str | None:
    """The scenario (``name vN``) whose env kwargs equal ``env_kwargs``, else a description;
    with ``mixture`` (the components ``rov-train --mix`` recorded) each mixed-in scenario
    and its share of the sub-envs after it."""
    if env_kwargs is None:
        return None
    own = _trained_on(env_kwargs)
    extra = []
    for c in mixture or ():
        if isinstance(c, dict) and "env_kwargs" in c:
            extra.append(f"{_trained_on(c['env_kwargs'])} on {100 * float(c.get('share', 0)):g} % "
                         "of the sub-envs")  # fmt: skip
    return own if not extra else f"{own} + {' + '.join(extra)}"


def _trained_on(env_kwargs: Any) -> str:
    from rov_gym.scenarios import SCENARIOS, canonical_json

    key = canonical_json(env_kwargs)
    for sc in SCENARIOS.values():
        if canonical_json(sc.env_kwargs) == key:
            return sc.label
    if not env_kwargs:
        return "env defaults"
    if not isinstance(env_kwargs, dict):
        return "other env kwargs"
    paper = SCENARIOS["paper"]
    keys = sorted(set(env_kwargs) | set(paper.env_kwargs))
    changed = [
        k for k in keys if json.dumps(env_kwargs.get(k), sort_keys=True)
        != json.dumps(paper.env_kwargs.get(k), sort_keys=True)
    ]  # fmt: skip
    return f"{paper.label} with other {', '.join(changed)}"


def build_agent(spec: AgentSpec, env: Any) -> Any:
    """The agent of ``spec`` (not a family: one of its ``runs()``) for ``env``; a fresh one,
    except cached learned agents."""
    if spec.kind == "classical":
        try:
            from rov_gym.baselines import make_agent
        except ImportError as e:
            raise AgentUnavailable(f"rov_gym.baselines.make_agent is not available ({e})") from e
        return make_agent(spec.target or spec.name, env, **dict(spec.params))
    if spec.kind == "dir":
        agent = cached_agent(spec.path)
        # the transforms that follow the env (the physical action range, a residual's base)
        return agent.for_env(env) if hasattr(agent, "for_env") else agent
    if spec.kind in ("factory", "user"):
        return _build_user(spec, env)
    raise ValueError(f"cannot build a {spec.kind!r} spec directly; build its runs()")


def check_picklable(specs: Sequence[AgentSpec], where: str) -> None:
    """Refuse, in one line naming the agent, a factory that cannot be sent to ``where``
    (worker processes or Ray tasks pickle it; named targets are imported there instead)."""
    import pickle

    for spec in specs:
        if spec.kind != "factory":
            continue
        try:
            pickle.dumps(spec.factory)
        except Exception as e:
            what = getattr(spec.factory, "__qualname__", type(spec.factory).__name__)
            raise ValueError(
                f"agent {spec.name!r}: its factory {what} cannot be pickled for {where} "
                f"({type(e).__name__}); define it at module level, name it as module:Class "
                "or file.py:Class, or run with workers=1"
            ) from None


def weights_provenance(spec: AgentSpec) -> list[dict[str, str]]:
    """For a learned agent (or each run of a family): the absolute path of its weights file
    (``model.safetensors``, or ``model.pt``) and that file's SHA-256."""
    from rov_gym.eval.user_agents import file_sha256
    from rov_gym.train.agent_io import MODEL_FILE

    out = []
    for run in spec.runs():
        if run.path is None:
            continue
        folder = Path(run.path).resolve()
        for name in (MODEL_FILE, "model.pt"):
            f = folder / name
            if f.is_file():
                out.append({"path": str(f), "sha256": file_sha256(f)})
                break
    return out
