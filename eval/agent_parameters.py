"""The ``?key=value`` parameters of an agent: which ones it takes, and every one it runs with.

``rov-leaderboard`` refuses, before any episode, a parameter an agent does not take
(:func:`check_parameters`), and records the parameters each agent ran with, defaults
included (:func:`effective_parameters`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from rov_gym.eval.agent_spec import AgentSpec, UnknownAgentError


def accepted_parameters(factory: Callable[..., Any]) -> dict[str, Any] | None:
    """The keyword parameters ``factory(env, **params)`` takes, with their defaults
    (``inspect.Parameter.empty`` for a required one); ``None`` when it takes ``**kwargs``
    or has no signature (anything may be accepted)."""
    import inspect

    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return None
    params = list(sig.parameters.values())
    if any(p.kind == p.VAR_KEYWORD for p in params):
        return None
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if positional and positional[0].kind != inspect.Parameter.KEYWORD_ONLY:
        params = [p for p in params if p is not positional[0]]  # the env
    return {p.name: p.default for p in params
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}  # fmt: skip


def _accepted_text(accepted: dict[str, Any]) -> str:
    import inspect

    if not accepted:
        return "it takes no parameters"
    return "accepted: " + ", ".join(
        name if default is inspect.Parameter.empty else f"{name}={default!r}"
        for name, default in accepted.items()
    )


def check_parameters(specs: Sequence[AgentSpec]) -> None:
    """Refuse, before any episode and in one line, a ``?key=value`` parameter an agent does
    not take, listing the ones it does: a classical agent's settings fields (the error of
    its settings' ``build``), a user controller's or registered factory's keyword
    parameters with their defaults. Raises :class:`UnknownAgentError`."""
    for spec in specs:
        if not spec.params:
            continue
        given = dict(spec.params)
        if spec.kind == "classical":
            base = spec.target or spec.name
            if base.startswith("mpc-sysid:"):
                continue
            try:
                from rov_gym.baselines import make_agent
                from rov_gym.env import PoseiBoTDepthEnv
            except ImportError:
                continue  # check_agent reports the missing extra
            try:
                make_agent(base, PoseiBoTDepthEnv(), **given)
            except (TypeError, ValueError) as e:
                raise UnknownAgentError(f"agent {spec.name!r}: {e}") from None
        elif spec.kind in ("user", "factory"):
            from rov_gym.eval.user_agents import AgentTargetError, import_target

            try:
                factory = import_target(spec.target, spec.name)[0] if spec.kind == "user" else (
                    spec.factory)  # fmt: skip
            except AgentTargetError as e:
                raise UnknownAgentError(str(e)) from None
            accepted = accepted_parameters(factory)
            if accepted is None:
                continue
            unknown = sorted(set(given) - set(accepted))
            if unknown:
                import difflib

                near = {k: difflib.get_close_matches(k, list(accepted), n=1) for k in unknown}
                hint = "".join(f"; did you mean {v[0]!r} for {k!r}?" for k, v in near.items() if v)
                raise UnknownAgentError(
                    f"agent {spec.name!r}: unknown parameter(s) {unknown}{hint}; "
                    f"{_accepted_text(accepted)}"
                )


def _json_value(value: Any) -> Any:
    """``value`` as JSON can hold it (tuples as lists, numpy scalars as numbers; anything
    else by its ``repr``)."""
    import numpy as np

    if isinstance(value, (str, bool, int, float)) or value is None:
        return value
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _json_value(v) for k, v in value.items()}
    return repr(value)


def effective_parameters(spec: AgentSpec, agent: Any = None) -> dict[str, Any] | None:
    """Every parameter the agent runs with, defaults included: a classical agent's settings
    (``agent.settings``, a dataclass), a user controller's keyword defaults with the given
    ``?key=value`` over them; ``None`` where they cannot be known (``**kwargs``)."""
    import dataclasses
    import inspect

    given = dict(spec.params)
    if spec.kind == "classical":
        settings = getattr(agent, "settings", None)
        if settings is not None and dataclasses.is_dataclass(settings):
            return {f.name: _json_value(getattr(settings, f.name))
                    for f in dataclasses.fields(settings)}  # fmt: skip
        return None
    if spec.kind in ("user", "factory"):
        from rov_gym.eval.user_agents import import_target

        factory = import_target(spec.target, spec.name)[0] if spec.kind == "user" else (
            spec.factory)  # fmt: skip
        accepted = accepted_parameters(factory)
        if accepted is None:
            return None
        out = {k: _json_value(v) for k, v in accepted.items() if v is not inspect.Parameter.empty}
        return out | {k: _json_value(v) for k, v in given.items()}
    return None
