"""Every agent name the leaderboard knows, and the one set of rules for names.

Built-in names (:func:`builtin_agents`): the classical agents of the registry's table
(:data:`rov_gym.baselines.registry.BUILTIN_AGENTS`, those it lists on the leaderboard),
then the learned agents and families shipped in ``eval/agents``. Your own names: an
agent :func:`register_agent` adds in this process, or an installed package's entry point
in the group :data:`ENTRY_POINT_GROUP`; both follow the registry's rule
(:func:`rov_gym.baselines.registry.check_agent_name`: lower-case letters, digits and
``_-.``) and may not take a built-in name. ``module:Class`` and ``file.py:Class``
targets are parsed by :mod:`rov_gym.eval.user_agents`.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rov_gym.baselines import registry
from rov_gym.baselines.registry import builtin_names, check_agent_name, leaderboard_agents

#: Where the shipped learned agents and families live.
SHIPPED_DIR = Path(__file__).resolve().parent / "agents"
#: Shipped learned agents the default leaderboard lists, in this order, after the
#: classical ones; any other folder in ``eval/agents`` is built in as well.
SHIPPED_AGENTS = ("ppo", "sac", "td3")
_SHIPPED_NAME = re.compile(r"^[a-z0-9][a-z0-9_-]*$")
#: The metadata file that marks an agent directory (rov_gym.train.agent_io.METADATA_FILE).
METADATA = "metadata.json"


#: The entry-point group an installed package adds named agents to.
ENTRY_POINT_GROUP = "rov_gym.agents"


class AgentTargetError(ValueError):
    """A user agent that cannot be named, imported or built; the message names the agent."""


def classical_agents() -> tuple[str, ...]:
    """The classical agents of :mod:`rov_gym.baselines` that the leaderboard lists (the
    registry's table, :data:`rov_gym.baselines.registry.BUILTIN_AGENTS`): every one, whatever
    is installed; one whose packages (the ``mpc`` extra's) are missing fails when built."""
    return leaderboard_agents()


def named_classical_agents() -> tuple[str, ...]:
    """Every classical agent a name finds: the leaderboard's and those it scores only when
    named (``leaderboard=False`` in the registry's table: the nonlinear MPCs)."""
    return builtin_names()


def is_agent_dir(path: Path) -> bool:
    """A folder holding an agent's ``metadata.json``."""
    return (path / METADATA).is_file()


def is_run_dir(path: Path) -> bool:
    """A ``rov-train`` run folder: not itself an agent directory, holding a ``best/`` agent
    (and, once the run finished, a ``final/`` one)."""
    return path.is_dir() and not is_agent_dir(path) and is_agent_dir(path / "best")


def family_members(path: Path, final: bool = False) -> list[Path]:
    """The agent directories of a family folder, sorted by name; empty if ``path`` is not one.

    A member is a sub-folder that is an agent directory (the shipped families:
    ``eval/agents/ppo/seed_0``), or a run folder of ``rov-train --seeds`` whose ``best``
    agent is taken (``runs/ppo/seed_0/best``; its ``final`` agent with ``final=True``, a
    run without one left out). An agent directory or a single run folder (its ``best/``
    and ``final/`` are one run, not two) is not a family.
    """
    if not path.is_dir() or is_agent_dir(path) or is_run_dir(path):
        return []
    members = []
    for p in sorted(path.iterdir()):
        if p.is_dir() and is_agent_dir(p):
            members.append(p)
        elif is_run_dir(p):
            pick = p / ("final" if final else "best")
            if is_agent_dir(pick):
                members.append(pick)
    return members


def final_members(members: Sequence[Path | str]) -> list[Path]:
    """The ``final/`` agents beside the ``best/`` members of a family or a run, where they
    exist (the shipped families hold no run folders, so none)."""
    out = []
    for m in map(Path, members):
        if m.name == "best" and is_agent_dir(m.parent / "final"):
            out.append(m.parent / "final")
    return out


def builtin_agents() -> tuple[str, ...]:
    """Every built-in agent name: the classical agents, :data:`SHIPPED_AGENTS`, then any
    other agent or family shipped in ``eval/agents`` (a lower-case folder name), sorted."""
    names = list(classical_agents())
    shipped = []
    if SHIPPED_DIR.is_dir():
        for d in sorted(SHIPPED_DIR.iterdir()):
            if _SHIPPED_NAME.match(d.name) and (is_agent_dir(d) or family_members(d)):
                shipped.append(d.name)
    names += [a for a in SHIPPED_AGENTS]
    names += [a for a in shipped if a not in SHIPPED_AGENTS]
    return tuple(names)


def register_agent(name: str, factory: Callable[..., Any], *, replace: bool = False) -> None:
    """Add an agent named ``name`` to the leaderboard in this process.

    Parameters
    ----------
    name : str
        Lower-case letters, digits and ``_-.``; not a built-in name.
    factory : callable
        ``factory(env, **parameters)`` returns an object with ``predict`` and ``reset``
        (a class is such a factory). With several worker processes it is pickled, so it
        must be defined at module level (a lambda or a local function is refused then).
    replace : bool
        Replace an agent registered before under the same name.
    """
    check_agent_name(name, "register_agent", AgentTargetError)
    if name.endswith(":"):
        raise AgentTargetError(f"register_agent: {name!r} ends in ':'; name one agent")
    if name in builtin_agents() or name in builtin_names():
        raise AgentTargetError(f"register_agent: {name!r} is a built-in agent; choose another name")
    if not callable(factory):
        raise AgentTargetError(f"register_agent({name!r}): the factory {factory!r} is not callable")
    added = registry.user_agents()
    if name in added and not replace and added[name] is not factory:
        raise AgentTargetError(
            f"register_agent: {name!r} is registered already; pass replace=True to replace it"
        )
    registry.register(name, factory, replace=True)  # the registry's table: make_agent builds it


def unregister_agent(name: str) -> None:
    """Remove an agent :func:`register_agent` added (no error if there is none)."""
    if name not in builtin_names():
        registry.unregister(name)


def registered_agents() -> dict[str, Callable[..., Any]]:
    """The agents added in this process, by name: by :func:`register_agent` or by
    :func:`rov_gym.baselines.register` (one table, :func:`rov_gym.baselines.registry.user_agents`)."""
    return registry.user_agents()


def entry_point_agents() -> dict[str, str]:
    """Agents installed packages add through :data:`ENTRY_POINT_GROUP`: name -> ``module:attr``."""
    from importlib.metadata import entry_points

    return {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}


def check_plugin_name(name: str) -> None:
    """Refuse an entry point's agent name that breaks the rules of :func:`register_agent`
    (the characters, a built-in name), in one line naming the entry point."""
    check_agent_name(name, f"entry point {name!r} of {ENTRY_POINT_GROUP}", AgentTargetError)
    if name in builtin_agents() or name in builtin_names():
        raise AgentTargetError(
            f"entry point {name!r} of {ENTRY_POINT_GROUP}: {name!r} is a built-in agent"
        )
