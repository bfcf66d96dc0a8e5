"""What the leaderboard builds an agent from: :class:`AgentSpec`, and the errors of one.

A spec is plain data (a name, a kind, a path, a ``module:attr`` target or a picklable
factory, and its ``?key=value`` parameters), so that every worker process builds the same
agent from it. :mod:`rov_gym.eval.specs` makes specs from names and builds agents from them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


class UnknownAgentError(ValueError):
    """An agent name that is neither built in nor an existing directory."""


class AgentUnavailable(RuntimeError):
    """An agent that cannot be built here (a missing shipped agent or package)."""


class AgentRefused(ValueError):
    """An agent directory that is malformed or tampered with."""


@dataclass(frozen=True)
class AgentSpec:
    """How to build one agent in any process.

    ``kind`` is ``"classical"`` (``rov_gym.baselines.make_agent(name, env, **params)``),
    ``"dir"`` (``load_agent(path)``), ``"family"`` (the agent directories ``members``, one
    training run each), ``"user"`` (``target``, a ``module:attr`` or ``file.py:attr`` named
    on the command line or by an entry point, imported again in every process) or
    ``"factory"`` (``factory(env, **params)``, a picklable callable: :func:`register_agent`
    and stand-in agents). ``params`` are the ``?key=value`` parameters, as sorted pairs.
    """

    name: str
    kind: str
    path: str | None = None
    factory: Callable[..., Any] | None = None
    members: tuple = ()
    target: str | None = None
    params: tuple = ()
    source: str | None = None

    def runs(self) -> list[AgentSpec]:
        """The single agents whose episodes this spec's row is made of (one, or a family's)."""
        if self.kind != "family":
            return [self]
        return [AgentSpec(self.name, "dir", m) for m in self.members]

    # (a field, declared here, after the others: the last in the constructor's order)
    finals: tuple = ()
    """The ``final/`` agents of a run folder or of a family's run folders, scored beside
    the row (``best/``) and reported with it, not ranked."""

    def final_spec(self) -> AgentSpec | None:
        """The spec that scores :attr:`finals` (named ``<name> final/``), or None."""
        if not self.finals:
            return None
        name = f"{self.name} {FINAL_SUFFIX}"
        if self.kind == "family":
            return AgentSpec(name, "family", self.path, members=self.finals)
        return AgentSpec(name, "dir", self.finals[0])


#: What the name of a ``final/`` spec ends with (:meth:`AgentSpec.final_spec`).
FINAL_SUFFIX = "final/"
