"""Your own controller on the leaderboard: named by module, by file, by entry point or in Python.

Four ways to name an agent beside the built-in ones (docs/controllers.md); the names and
their rules are kept in :mod:`rov_gym.eval.names`, this module imports and checks targets:

- ``my_pkg.my_module:MyController``: a class (or a factory function) importable by module;
- ``path/to/file.py:MyController``: the same from a Python file, imported by its path;
- an installed package's entry point in the group :data:`ENTRY_POINT_GROUP`
  (``[project.entry-points."rov_gym.agents"] my-ctrl = "my_pkg.my_module:MyController"``),
  then named ``my-ctrl``;
- :func:`register_agent` in Python: ``register_agent("my-ctrl", MyController)``.

Any of them takes parameters after a ``?``: ``my_pkg.my_module:MyController?kp=40&kd=12``.
Each value is read as a JSON scalar (``40``, ``1.5e-3``, ``true``, ``null``, ``"text"``)
and a value that is not JSON is taken as a plain string (``solver=daqp``); lists and
objects are refused. The built-in classical agents take parameters the same way
(``pd?kp=40``: :func:`rov_gym.baselines.make_agent`'s overrides).

The target is built as ``Target(env, **parameters)`` (``Target(**parameters)`` when it
takes no positional argument) for every episode, and must have ``predict`` and
``reset``. Importing the module a user names runs that user's own code; agent
*directories* are still data only (:mod:`rov_gym.train.agent_io`). Worker processes
and Ray tasks import the target again by module or by path (a file is imported under a
module name made from its path's hash), so nothing of it is pickled; a factory given
to :func:`register_agent` is pickled for workers, and one that cannot be is refused
with a one-line error naming the agent.
"""

from __future__ import annotations

import difflib
import hashlib
import importlib
import importlib.util
import inspect
import json
import sys
import traceback
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.eval.names import (  # noqa: F401  (the registries, kept with every other name)
    ENTRY_POINT_GROUP,
    AgentTargetError,
    entry_point_agents,
    register_agent,
    registered_agents,
    unregister_agent,
)


class AgentActionError(ValueError):
    """A user agent's action of the wrong shape, non-finite or outside the action space."""


# ------------------------------------------------------------------------ parsing
def split_parameters(raw: str) -> tuple[str, dict[str, Any]]:
    """``"target?kp=40&kd=12"`` -> ``("target", {"kp": 40, "kd": 12})`` (module docstring)."""
    target, sep, query = raw.partition("?")
    params: dict[str, Any] = {}
    if not sep:
        return target, params
    if not query:
        raise AgentTargetError(f"agent {raw!r}: nothing after '?'; write NAME?key=value&key=value")
    for part in query.split("&"):
        key, eq, text = part.partition("=")
        key = key.strip()
        if not eq or not key.isidentifier():
            raise AgentTargetError(
                f"agent {raw!r}: parameter {part!r} is not key=value with a Python name as key"
            )
        if key in params:
            raise AgentTargetError(f"agent {raw!r}: parameter {key!r} is given twice")
        try:
            value = json.loads(text)
        except ValueError:
            value = text  # a bare word: a string
        if isinstance(value, (list, dict)):
            raise AgentTargetError(
                f"agent {raw!r}: parameter {key}={text} is a JSON {type(value).__name__}; "
                "only scalars (numbers, true/false, null, strings) are allowed"
            )
        params[key] = value
    return target, params


def looks_like_target(name: str) -> bool:
    """Whether ``name`` (parameters removed) names ``module:attr`` or ``file.py:attr``."""
    head, sep, attr = name.rpartition(":")
    return bool(sep and head and attr) and attr.replace(".", "_").isidentifier()


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (hex)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _file_module_name(path: Path) -> str:
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:12]
    stem = "".join(c if c.isalnum() else "_" for c in path.stem)
    return f"rov_gym_user_{stem}_{digest}"


def _import_module(name: str) -> Any:
    """``importlib.import_module``; a module not found is looked for in the working folder
    too (appended to ``sys.path``, so that it shadows nothing), as ``python -m`` would."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as e:
        cwd = str(Path.cwd())
        if e.name != name.split(".")[0] or cwd in sys.path or "" in sys.path:
            raise
        sys.path.append(cwd)
        return importlib.import_module(name)


def import_target(target: str, agent: str) -> tuple[Any, dict[str, Any]]:
    """Import ``module:attr`` or ``file.py:attr``; the object and its provenance.

    Provenance: ``module``, ``class`` (the attribute's name), and for a file ``path``
    (absolute) and ``sha256``.
    """
    head, _, attr = target.rpartition(":")
    info: dict[str, Any] = {}
    if head.endswith(".py"):
        path = Path(head).expanduser().resolve()
        if not path.is_file():
            raise AgentTargetError(f"agent {agent!r}: file {head} does not exist")
        modname = _file_module_name(path)
        module = sys.modules.get(modname)
        if module is None:
            spec = importlib.util.spec_from_file_location(modname, path)
            if spec is None or spec.loader is None:
                raise AgentTargetError(f"agent {agent!r}: cannot import {head} as Python")
            module = importlib.util.module_from_spec(spec)
            sys.modules[modname] = module
            try:
                spec.loader.exec_module(module)
            except Exception as e:
                del sys.modules[modname]
                raise AgentTargetError(
                    f"agent {agent!r}: importing {head} raised {type(e).__name__}: {e}"
                ) from None
        info = {"module": modname, "path": str(path), "sha256": file_sha256(path)}
    else:
        try:
            module = _import_module(head)
        except Exception as e:
            raise AgentTargetError(
                f"agent {agent!r}: cannot import module {head!r} ({type(e).__name__}: {e}); "
                "is it installed or on PYTHONPATH? A file is named path/to/file.py:Class"
            ) from None
        info = {"module": head}
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            names = [n for n in dir(module) if not n.startswith("_")]
            near = difflib.get_close_matches(attr, names, n=3)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise AgentTargetError(f"agent {agent!r}: {head} has no attribute {attr!r}{hint}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise AgentTargetError(
            f"agent {agent!r}: {target} is a {type(obj).__name__}, not a class or a factory"
        )
    info["class"] = attr
    return obj, info


def call_factory(factory: Callable[..., Any], env: Any, params: dict[str, Any], agent: str) -> Any:
    """``factory(env, **params)``, or ``factory(**params)`` when it takes no positional
    argument; a wrong parameter is a one-line error naming the agent."""
    try:
        sig = inspect.signature(factory)
        positional = [
            p for p in sig.parameters.values()
            if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.VAR_POSITIONAL)
        ]  # fmt: skip
        sig.bind(*([env] if positional else []), **params)
    except TypeError as e:
        raise AgentTargetError(f"agent {agent!r}: bad parameters {params}: {e}") from None
    except ValueError:  # no signature (a builtin): pass the env
        positional = [True]
    return factory(env, **params) if positional else factory(**params)


def check_interface(obj: Any, agent: str) -> None:
    """Refuse, in one line, an agent without callable ``predict`` and ``reset``."""
    missing = [m for m in ("predict", "reset") if not callable(getattr(obj, m, None))]
    if missing:
        raise AgentTargetError(
            f"agent {agent!r}: {type(obj).__name__} has no {' or '.join(m + '()' for m in missing)}; "
            "a controller needs predict(obs, state=None, episode_start=None, deterministic=True)"
            " -> (action, state) and reset() (docs/controllers.md)"
        )


class CheckedAgent:
    """A user agent whose every action is checked against the action space (one-line errors)."""

    def __init__(self, agent: Any, name: str, space: Any) -> None:
        check_interface(agent, name)
        self.agent = agent
        self.name = name
        self.shape = tuple(space.shape)
        self.low = float(space.low.min())
        self.high = float(space.high.max())

    def __getattr__(self, attr: str) -> Any:
        if attr == "agent":
            raise AttributeError(attr)
        return getattr(self.agent, attr)

    def reset(self) -> None:
        self.agent.reset()

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:  # fmt: skip
        out = self.agent.predict(observation, state=state, episode_start=episode_start,
                                 deterministic=deterministic)  # fmt: skip
        if not isinstance(out, tuple) or len(out) != 2:
            raise AgentActionError(
                f"agent {self.name!r}: predict must return (action, state), got "
                f"{type(out).__name__}"
            )
        action, state = out
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise AgentActionError(
                f"agent {self.name!r}: the action {action!r} is not numeric"
            ) from None
        if a.shape != self.shape and a.shape != (1, *self.shape):
            raise AgentActionError(
                f"agent {self.name!r}: action of shape {a.shape}; the action space is "
                f"Box({self.low:g}, {self.high:g}, {self.shape}) ([T3, T4] in 'vertical' mode, "
                "[T1, T2, T3, T4] in 'all')"
            )
        if not np.all(np.isfinite(a)):
            raise AgentActionError(f"agent {self.name!r}: non-finite action {a.tolist()}")
        if a.min() < self.low or a.max() > self.high:
            raise AgentActionError(
                f"agent {self.name!r}: action {np.round(a, 4).tolist()} outside the action space "
                f"[{self.low:g}, {self.high:g}]; clip it (1 asks for the thrust limit)"
            )
        return action, state


def suggestions(name: str, known: Iterable[str]) -> str:
    """``"; did you mean X, Y?"`` for the known names close to ``name`` (or ``";"``)."""
    near = difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
    return f"; did you mean {', '.join(near)}?" if near else ";"


def user_frame(error: BaseException) -> str:
    """`` (at FILE:LINE, in FUNCTION)`` for the innermost frame of ``error``'s traceback
    in a user's code (outside rov-gym, the standard library and installed packages;
    failing that, outside rov-gym and the standard library), else ``""``: where to look,
    in the one-line failure message."""
    import sysconfig

    ours = [Path(__file__).resolve().parent]  # rov_gym.eval, this package
    for name in ("rov_gym", "rov_gym.baselines", "rov_gym.train"):
        spec = importlib.util.find_spec(name)
        ours += [Path(p).resolve() for p in (spec.submodule_search_locations or [])] if spec else []
    paths = sysconfig.get_paths()
    stdlib = [Path(paths[k]).resolve() for k in ("stdlib", "platstdlib")]
    installed = [Path(paths[k]).resolve() for k in ("purelib", "platlib")]
    best: dict[int, str] = {}
    for frame in traceback.extract_tb(error.__traceback__):
        path = Path(frame.filename).resolve()
        if any(path.is_relative_to(d) for d in ours):
            continue
        if any(path.is_relative_to(d) for d in installed):  # (site-packages may lie in stdlib)
            rank = 1
        elif any(path.is_relative_to(d) for d in stdlib):
            continue
        else:
            rank = 0
        best[rank] = f" (at {frame.filename}:{frame.lineno}, in {frame.name})"
    return best.get(0, best.get(1, ""))
