"""The registry of classical agents: a name, a factory ``factory(env, **overrides) -> agent``.

The built-in agents are registered here, lazily (their modules are imported when one is
built, so that ``import rov_gym.baselines`` needs no QP solver). Other code adds its own::

    from rov_gym.baselines import register, make_agent

    register("my-pd", lambda env, **kw: PDAgent(env, kp=80.0, **kw))
    agent = make_agent("my-pd", env)

A name ending in ``":"`` registers a family of names ``"prefix:ARG"``; its factory is
called as ``factory(env, ARG, **overrides)`` (``mpc-sysid:DIR``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

#: The built-in agents, in the leaderboard's order (the paper's four first).
AGENT_NAMES = (
    "pd",
    "mpc",
    "mpc-pd",
    "penalty-mpc",
    "pid",
    "pid-ff",
    "pid-ff-kf",
    "lqr-preview",
    "mpc-task",
    "mpc-kf",
    "mpc-offset-free",
)
#: Built-in agents the leaderboard scores only when named (``--agents nmpc-ekf``): the
#: nonlinear MPCs solve a QP of the full plant's linearization each step, about 20 ms, 60
#: times ``pid-ff-kf``, which would take the default leaderboard far past its time budget
#: (their figures on the default suite are in docs/baselines.md).
OPT_IN_NAMES = ("nmpc", "nmpc-ekf")

_FACTORIES: dict[str, Callable[..., Any]] = {}
_PREFIXES: dict[str, Callable[..., Any]] = {}


class UnknownClassicalAgentError(ValueError):
    """A name that no factory is registered for; the message lists the known ones."""


def register(name: str, factory: Callable[..., Any], *, replace: bool = False) -> None:
    """Register ``factory(env, **overrides)`` under ``name`` (``"prefix:"`` for a family).

    Parameters
    ----------
    name:
        A non-empty name without spaces; ending in ``":"``, it registers ``"name..."``.
    factory:
        Called as ``factory(env, **overrides)`` (a family: ``factory(env, arg, **overrides)``).
    replace:
        Allow replacing an existing registration (default: a clash is an error).

    Raises
    ------
    ValueError
        For an empty name, a name with spaces, or a clash without ``replace``.
    TypeError
        When ``factory`` is not callable.
    """
    if not isinstance(name, str) or not name or any(c.isspace() for c in name):
        raise ValueError(f"an agent name must be a non-empty string without spaces, got {name!r}")
    if not callable(factory):
        raise TypeError(f"factory for {name!r} must be callable, got {type(factory).__name__}")
    table = _PREFIXES if name.endswith(":") else _FACTORIES
    if name in table and not replace:
        raise ValueError(f"agent {name!r} is already registered (pass replace=True to replace it)")
    table[name] = factory


def registered_names() -> tuple[str, ...]:
    """Every registered name, the built-ins first (families as ``"prefix:ARG"``)."""
    return tuple(_FACTORIES) + tuple(f"{p}ARG" for p in _PREFIXES)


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
    factory = _FACTORIES.get(name) if isinstance(name, str) else None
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


for _name, _module, _cls in (
    ("pd", "pd", "PDAgent"),
    ("mpc", "mpc", "MPCAgent"),
    ("mpc-pd", "mpc_pd", "MPCPDAgent"),
    ("penalty-mpc", "penalty_mpc", "PenaltyMPCAgent"),
    ("pid", "pid", "PIDAgent"),
    ("pid-ff", "pid_ff", "PIDFFAgent"),
    ("pid-ff-kf", "pid_ff", "PIDFFKFAgent"),
    ("lqr-preview", "lqr", "LQRPreviewAgent"),
    ("mpc-task", "task_mpc", "TaskCostMPCAgent"),
    ("mpc-kf", "offset_free", "EstimatingMPCAgent"),
    ("mpc-offset-free", "offset_free", "OffsetFreeMPCAgent"),
    ("nmpc", "nmpc", "NMPCAgent"),
    ("nmpc-ekf", "nmpc", "NMPCEKFAgent"),
):
    register(_name, _lazy(_module, _cls))
register("mpc-sysid:", _sysid)
