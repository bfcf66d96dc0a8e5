"""The registry of classical agents: a name, a factory ``factory(env, **overrides) -> agent``.

The built-in agents are registered here, lazily (their modules are imported when one is
built, so that ``import rov_gym.baselines`` needs no QP solver). Other code adds its own,
here or through ``rov_gym.eval.register_agent``: one table of added names, which
``make_agent`` builds and the leaderboard scores alike::

    from rov_gym.baselines import register, make_agent

    register("my-pd", lambda env, **kw: PDAgent(env, kp=80.0, **kw))
    agent = make_agent("my-pd", env)

A name ending in ``":"`` registers a family of names ``"prefix:ARG"``; its factory is
called as ``factory(env, ARG, **overrides)`` (``mpc-sysid:DIR``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: The characters an agent name is made of (every registry of rov-gym: :func:`register`,
#: ``rov_gym.eval.register_agent``, entry points); a family's prefix ends in ``":"``.
NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyz0123456789_-.")


@dataclass(frozen=True)
class BuiltinAgent:
    """One built-in classical agent: its name, its class ``rov_gym.baselines.<module>.<cls>``
    (imported when first built) and whether the leaderboard lists it."""

    name: str
    module: str
    cls: str
    leaderboard: bool = True


#: The built-in agents, in the leaderboard's order (the paper's four first): the one table
#: every list of built-in names is derived from.
BUILTIN_AGENTS: tuple[BuiltinAgent, ...] = (
    BuiltinAgent("pd", "pd", "PDAgent"),
    BuiltinAgent("mpc", "mpc", "MPCAgent"),
    BuiltinAgent("mpc-pd", "mpc_pd", "MPCPDAgent"),
    BuiltinAgent("penalty-mpc", "penalty_mpc", "PenaltyMPCAgent"),
    BuiltinAgent("pid", "pid", "PIDAgent"),
    BuiltinAgent("pid-ff", "pid_ff", "PIDFFAgent"),
    BuiltinAgent("pid-ff-kf", "pid_ff", "PIDFFKFAgent"),
    BuiltinAgent("lqr-preview", "lqr", "LQRPreviewAgent"),
    BuiltinAgent("mpc-task", "task_mpc", "TaskCostMPCAgent"),
    BuiltinAgent("mpc-kf", "offset_free", "EstimatingMPCAgent"),
    BuiltinAgent("mpc-offset-free", "offset_free", "OffsetFreeMPCAgent"),
    BuiltinAgent("nmpc", "nmpc", "NMPCAgent", leaderboard=False),
    BuiltinAgent("nmpc-ekf", "nmpc", "NMPCEKFAgent", leaderboard=False),
)
#: Built-in agents the leaderboard scores only when named (``--agents nmpc-ekf``): the
#: nonlinear MPCs solve a QP of the full plant's linearization each step, 5 to 11 ms on
#: the idle machine, 90 to 180 times ``pid-ff-kf`` (``bench/nmpc_speed.py``), which would
#: take the default leaderboard far past its time budget (their figures on the default
#: suite are in docs/baselines.md).
OPT_IN_NAMES = tuple(a.name for a in BUILTIN_AGENTS if not a.leaderboard)


def leaderboard_agents() -> tuple[str, ...]:
    """The built-in agents the leaderboard lists, in its order (:data:`BUILTIN_AGENTS`)."""
    return tuple(a.name for a in BUILTIN_AGENTS if a.leaderboard)


def builtin_names() -> tuple[str, ...]:
    """Every built-in agent name, the leaderboard's and the others."""
    return tuple(a.name for a in BUILTIN_AGENTS)


#: The built-in agents the leaderboard lists (:func:`leaderboard_agents`, at import).
AGENT_NAMES = leaderboard_agents()

_FACTORIES: dict[str, Callable[..., Any]] = {}
_PREFIXES: dict[str, Callable[..., Any]] = {}


def check_agent_name(name: Any, where: str, error: type[Exception] = ValueError) -> str:
    """``name`` if it is an agent name (:data:`NAME_CHARS`, not empty; a family's prefix
    may end in ``":"``), else ``error`` with a one-line message starting with ``where``."""
    stem = name[:-1] if isinstance(name, str) and name.endswith(":") else name
    if not isinstance(stem, str) or not stem or not set(stem) <= NAME_CHARS:
        raise error(
            f"{where}: an agent name is lower-case letters, digits and _-. (no spaces), "
            f"got {name!r}"
        )
    return name


class UnknownClassicalAgentError(ValueError):
    """A name that no factory is registered for; the message lists the known ones."""


def register(name: str, factory: Callable[..., Any], *, replace: bool = False) -> None:
    """Register ``factory(env, **overrides)`` under ``name`` (``"prefix:"`` for a family).

    Parameters
    ----------
    name:
        Lower-case letters, digits and ``_-.`` (:func:`check_agent_name`); ending in
        ``":"``, it registers ``"name..."``.
    factory:
        Called as ``factory(env, **overrides)`` (a family: ``factory(env, arg, **overrides)``).
    replace:
        Allow replacing an existing registration (default: a clash is an error).

    Raises
    ------
    ValueError
        For a name that breaks the rules, or a clash without ``replace``.
    TypeError
        When ``factory`` is not callable.
    """
    check_agent_name(name, "register")
    if not callable(factory):
        raise TypeError(f"factory for {name!r} must be callable, got {type(factory).__name__}")
    table = _PREFIXES if name.endswith(":") else _FACTORIES
    if (name in table or name in builtin_names()) and not replace:
        raise ValueError(f"agent {name!r} is already registered (pass replace=True to replace it)")
    table[name] = factory


def user_agents() -> dict[str, Callable[..., Any]]:
    """The agents added in this process (by :func:`register` or
    ``rov_gym.eval.register_agent``, which share this table), by name; families left out."""
    builtin = builtin_names()
    return {n: f for n, f in _FACTORIES.items() if n not in builtin}


def unregister(name: str) -> None:
    """Remove an agent added by :func:`register` (no error if there is none); a built-in
    agent, replaced, gets its own factory back."""
    _FACTORIES.pop(name, None)
    _PREFIXES.pop(name, None)


def registered_names() -> tuple[str, ...]:
    """Every registered name, the built-ins first (families as ``"prefix:ARG"``)."""
    builtin = builtin_names()
    extra = tuple(n for n in _FACTORIES if n not in builtin)
    return builtin + extra + tuple(f"{p}ARG" for p in _PREFIXES)


def _factory(name: str) -> Callable[..., Any] | None:
    """The factory of ``name``: one :func:`register` added (or replaced), else the table's."""
    if name in _FACTORIES:
        return _FACTORIES[name]
    for a in BUILTIN_AGENTS:
        if a.name == name:
            return _lazy(a.module, a.cls)
    return None


def make_agent(name: str, env: Any, **overrides: Any) -> Any:
    """Build the classical agent ``name`` for ``env``; keyword overrides go to its settings.

    A built-in agent is built from the task configuration of ``env``
    (:class:`~rov_gym.baselines.base.EnvConfig`) plus its settings object
    (:mod:`rov_gym.baselines.settings`): ``make_agent("pd", env, kp=60)`` is
    ``PDAgent(EnvConfig.from_env(env), PDSettings(kp=60))``.

    Parameters
    ----------
    name:
        A registered name (:data:`AGENT_NAMES`, or one added by :func:`register`), or
        ``"mpc-sysid:DIR"``: ``mpc-kf`` with the model ``rov-sysid`` identified into ``DIR``
        (identified from the true state that ``rov-sysid`` records: an oracle's model).
    env:
        A PoseiBoT-Depth env (wrapped or not); its configuration is read now.
    **overrides:
        Fields of the agent's settings, e.g. ``kp=60`` for ``"pd"``, ``solver="daqp"`` for
        the MPCs.

    Raises
    ------
    UnknownClassicalAgentError
        (a ValueError) for an unknown ``name``.
    TypeError
        For an argument the agent does not take (a built-in agent raises
        :class:`~rov_gym.errors.UnknownParameterError`, a TypeError and a ValueError, whose
        one line lists the allowed keys).
    ValueError
        For a setting out of its range (:class:`~rov_gym.errors.ParameterError`).
    """
    factory = _factory(name) if isinstance(name, str) else None
    args: tuple = ()
    if factory is None and isinstance(name, str):
        for prefix, f in _PREFIXES.items():
            if name.startswith(prefix) and len(name) > len(prefix):
                factory, args = f, (name[len(prefix) :],)
                break
    if factory is None:
        raise UnknownClassicalAgentError(
            f"unknown agent {name!r}; known: {', '.join(registered_names())}"
        )
    try:
        return factory(env, *args, **overrides)
    except TypeError as exc:
        if "unexpected keyword" in str(exc):
            raise TypeError(f"unrecognized keywords for agent {name!r}: {exc}") from None
        raise


def _lazy(module: str, cls: str, **preset: Any) -> Callable[..., Any]:
    """A factory importing ``rov_gym.baselines.<module>.<cls>`` when first called."""

    def factory(env: Any, **overrides: Any) -> Any:
        from rov_gym.baselines.base import EnvConfig

        agent_cls = getattr(importlib.import_module(f"rov_gym.baselines.{module}"), cls)
        # built from the task configuration the env holds; the overrides map onto settings
        return agent_cls(EnvConfig.of(env), **{**preset, **overrides})

    factory.__name__ = f"make_{cls}"
    return factory


def _sysid(env: Any, folder: str, **overrides: Any) -> Any:
    if "model" in overrides:
        raise TypeError(f"agent 'mpc-sysid:{folder}' takes its model from its name; drop model=")
    return _lazy("offset_free", "EstimatingMPCAgent")(env, model=folder, **overrides)


register("mpc-sysid:", _sysid)
