"""A leaderboard run as asked, every argument checked: the one set of checks that
:func:`rov_gym.eval.run` and ``rov-leaderboard`` share.

:func:`make_request` checks the arguments (agent and scenario names, seeds, workers,
formats, the output folders, the memory the episodes need) before any episode and
returns a frozen :class:`Request`, which :func:`rov_gym.eval.api.score` runs and
:func:`rov_gym.eval.api.write` writes. The command line parses its text into the same
arguments; it differs only in how the messages name the arguments (:class:`Wording`:
``--out`` where the API says ``out``) and in its default output folder. Every error is
one line, a ``ValueError`` subclass (``UsageError``, ``UnknownAgentError``,
``UnknownScenarioError``, ``OutputError``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rov_gym.cli_args import MAX_SEEDS, UsageError
from rov_gym.eval.results import PROG, check_episode_memory, folders_overlap
from rov_gym.eval.runner import DEFAULT_BATCHED
from rov_gym.eval.validate import (
    agent_inputs,
    check_count,
    check_flag,
    check_scenario_name,
    check_seeds,
    check_workers,
    names_of,
    show,
)


@dataclass(frozen=True)
class Wording:
    """How the checks' messages name the arguments: the Python API's keywords
    (:data:`API_WORDING`) or the command line's flags (:data:`CLI_WORDING`)."""

    agents: str
    scenarios: str
    formats: str
    out: str
    video: str
    #: ``out``'s name when the command line's default folder is checked
    default_out: str
    #: templates: ``{given!r}`` (the formats as given), ``{parsed}`` (as a list),
    #: ``{bad}`` (the unknown ones), ``{allowed}`` (the known ones, comma-separated)
    unknown_formats: str
    formats_need_out: str
    traces_need_out: str
    address_needs_ray: str
    overlap: str


#: Each field of :class:`Wording`: (the Python API's text, the command line's).
_TEXTS = {
    "agents": ("agents", "--agents"),
    "scenarios": ("scenarios", "--scenarios"),
    "formats": ("formats", "--format"),
    "out": ("out", "--out"),
    "video": ("video", "--video"),
    "default_out": ("out", "--out (default)"),
    "unknown_formats": (
        "formats {parsed}: unknown {bad}; choose from {allowed}",
        "--format {given!r}: unknown {bad}; choose from {allowed}",
    ),
    "formats_need_out": (
        "formats choose what out receives; give out too",
        "--format chooses what --out receives; give --out DIR too",
    ),
    "traces_need_out": (
        "traces are written into out/traces; give out too",
        "--traces writes into --out DIR/traces; give --out DIR too",
    ),
    "address_needs_ray": (
        "address joins a Ray cluster; give backend='ray' too",
        "--address joins a Ray cluster; give --backend ray too",
    ),
    "overlap": (
        "video and out must be different folders, neither inside the other",
        "--video and --out must be different folders, neither inside the other "
        "(each is replaced whole)",
    ),
}
API_WORDING = Wording(**{field: texts[0] for field, texts in _TEXTS.items()})
CLI_WORDING = Wording(**{field: texts[1] for field, texts in _TEXTS.items()})


@dataclass(frozen=True)
class Request:
    """A checked leaderboard run: what is scored, how, and where the results go.

    ``agents`` are :class:`~rov_gym.eval.agent_spec.AgentSpec` objects (their ``?key=``
    parameters checked), ``scenarios`` :class:`~rov_gym.scenarios.Scenario` objects,
    both without repeats; ``suite`` the scenario and suite names as given, joined by
    ``+``; ``out`` and ``video`` the checked folders (None: not written); ``command``
    the call recorded in the written files' provenance.
    """

    agents: tuple
    scenarios: tuple
    seeds: tuple[int, ...]
    suite: str
    command: tuple[str, ...]
    out: Path | None = None
    video: Path | None = None
    formats: tuple[str, ...] = ()
    traces: bool = False
    batched: bool = DEFAULT_BATCHED
    workers: int = 1
    backend: str = "local"
    address: str | None = None
    progress: bool = False
    optimal: str = "shipped"


def make_request(agents: Any = None, scenarios: Any = None, seeds: Any = None, *,
                 episodes: Any = None, out: str | os.PathLike | None = None,
                 force: bool = False, formats: Any = None,
                 video: str | os.PathLike | None = None, traces: bool = False,
                 batched: bool = DEFAULT_BATCHED, workers: Any = 1, backend: str = "local",
                 address: str | None = None, progress: bool = False,
                 optimal: str = "shipped", final: bool = False,
                 default_out: Path | None = None, command: Sequence[str] | None = None,
                 wording: Wording = API_WORDING) -> Request:  # fmt: skip
    """Every argument of :func:`rov_gym.eval.run` checked, before any episode, into a
    :class:`Request`.

    ``default_out`` is the folder written when ``out`` is not given (the command line's
    new ``results/leaderboard/<date_time>``; None: nothing is written); ``final`` scores
    the ``final/`` agents of run folders instead of their ``best/`` (``--final``);
    ``command`` is the call recorded in the provenance (default: this call's arguments).
    Raises a one-line ``ValueError`` subclass worded by ``wording``.
    """
    agents, scenarios, seeds, episodes, workers = _check_values(
        agents, scenarios, seeds, episodes, workers, backend, wording,
        force=force, traces=traces, batched=batched, progress=progress, final=final,
    )  # fmt: skip
    _check_optimal(optimal)
    scs, names = _scenarios(scenarios)
    specs = _specs(agents)
    seeds = _seeds(seeds, episodes, names)
    formats = _formats(formats, wording, needs_out=out is None and default_out is not None)
    _check_backend(traces and out is None, address, backend, wording)
    out_p, video_p = _folders(out if out is not None else default_out, video, force, specs,
                              wording, default=out is None)  # fmt: skip
    if final:
        from rov_gym.eval.specs import use_final

        run_specs = use_final(specs)
    else:
        run_specs = specs
    check_episode_memory(run_specs, scs, seeds, traces=traces)
    if command is None:
        command = ["rov_gym.eval.run", f"agents={[s.name for s in specs]}",
                   f"scenarios={names}", f"seeds={list(seeds)}"]  # fmt: skip
    return Request(tuple(run_specs), tuple(scs), tuple(seeds), "+".join(names), tuple(command),
                   out_p, video_p, formats, traces, batched, workers, backend, address,
                   progress, optimal)  # fmt: skip


def _check_values(agents: Any, scenarios: Any, seeds: Any, episodes: Any, workers: Any,
                  backend: Any, wording: Wording, **flags: Any) -> tuple:  # fmt: skip
    """The arguments checked as the command line checks its options, before any work:
    ``(agents, scenarios, seeds, episodes, workers)``, with names split as
    ``--agents``/``--scenarios`` split them, seeds as plain ints, and every
    :class:`~rov_gym.scenarios.Scenario` object's name checked
    (:func:`~rov_gym.eval.validate.check_scenario_name`)."""
    from rov_gym.scenarios import Scenario

    for name, value in flags.items():
        check_flag(value, name)
    agents = names_of(agents, wording.agents)
    scenarios = names_of(scenarios, wording.scenarios)
    for sc in scenarios or []:
        if isinstance(sc, Scenario):
            check_scenario_name(sc.name)
        elif not isinstance(sc, str):
            raise UsageError(f"scenarios must hold names or Scenario objects, got {show(sc)}")
    if seeds is not None:
        if episodes is not None:
            raise UsageError("give seeds or episodes, not both")
        seeds = check_seeds(seeds)
    if episodes is not None:
        episodes = check_count(episodes, "episodes", MAX_SEEDS)
    workers = check_workers(workers, backend)
    return agents, scenarios, seeds, episodes, workers


def _check_optimal(mode: str) -> None:
    from rov_gym.eval.optimal_ref import MODES

    if mode not in MODES:
        raise UsageError(f"optimal {mode!r}: choose from {', '.join(MODES)}")


def _scenarios(given: Sequence[Any] | None) -> tuple[list, list[str]]:
    """The scenarios of ``given`` (names, suite names or Scenario objects; default: the
    ``default`` suite), without repeats, and the names as given."""
    from rov_gym.scenarios import Scenario, resolve_scenarios

    given_sc = list(given) if given is not None else ["default"]
    scs = []
    for item in given_sc:
        for sc in [item] if isinstance(item, Scenario) else resolve_scenarios([item]):
            if sc.name not in {s.name for s in scs}:
                scs.append(sc)
    return scs, [sc if isinstance(sc, str) else sc.name for sc in given_sc]


def _specs(agents: Sequence[Any] | None) -> list:
    """The specs of ``agents`` (names or AgentSpec objects; default: every built-in agent),
    without repeats, their ``?key=`` parameters checked. Names alone are resolved together,
    so that two agent folders of the same name get distinct labels."""
    from rov_gym.eval.specs import AgentSpec, builtin_agents, check_parameters, resolve_agents

    given = list(agents) if agents is not None else list(builtin_agents())
    if all(isinstance(a, str) for a in given):
        found = resolve_agents(given)
    else:
        specs: dict[str, AgentSpec] = {}
        for a in given:
            for spec in [a] if isinstance(a, AgentSpec) else resolve_agents([a]):
                specs.setdefault(spec.name, spec)
        found = list(specs.values())
    check_parameters(found)  # an unknown ?key= is refused before any episode
    return found


def _seeds(seeds: Sequence[int] | None, episodes: int | None, names: list[str]) -> list[int]:
    """``seeds``, or seeds 0 to ``episodes - 1`` (default: the first suite's count, else 10)."""
    from rov_gym.scenarios import SUITES

    if seeds is not None:
        return list(seeds)
    if episodes is None:
        episodes = SUITES[names[0]].seeds if names[0] in SUITES else 10
    return list(range(episodes))


def _formats(formats: Any, wording: Wording, needs_out: bool) -> tuple[str, ...]:
    """What ``out`` receives (default: every one of :data:`rov_gym.eval.report.FORMATS`),
    checked; ``needs_out``: formats other than the default need ``out`` given."""
    from rov_gym.eval.report import FORMATS

    parsed = tuple(FORMATS if formats is None else names_of(formats, wording.formats))
    bad = sorted(set(parsed) - set(FORMATS))
    if bad or not parsed:
        raise UsageError(wording.unknown_formats.format(
            given=formats, parsed=list(parsed), bad=bad, allowed=", ".join(FORMATS)))  # fmt: skip
    if formats is not None and needs_out:
        raise UsageError(wording.formats_need_out)
    return parsed


def _check_backend(traces_without_out: bool, address: str | None, backend: str,
                   wording: Wording) -> None:  # fmt: skip
    """``traces`` need ``out``; ``address`` needs ``backend="ray"``, which needs Ray."""
    if traces_without_out:
        raise UsageError(wording.traces_need_out)
    if address is not None and backend != "ray":
        raise UsageError(wording.address_needs_ray)
    if backend == "ray":
        from rov_gym.ray_backend import require_ray

        require_ray()


def _folders(out: Any, video: Any, force: bool, specs: list, wording: Wording, *,
             default: bool) -> tuple[Path | None, Path | None]:  # fmt: skip
    """``out`` (``default``: the default folder) and ``video`` checked: neither may hold an
    agent the run reads, nor overlap the other; ``video`` needs the render extra. The two
    folders, or None where not given."""
    from rov_gym.outputs import check_output_dir

    inputs = agent_inputs(specs)
    out_p = video_p = None
    if out is not None:
        flag = wording.default_out if default else wording.out
        out_p = check_output_dir(out, force=force and not default, flag=flag, command=PROG,
                                 inputs=inputs)  # fmt: skip
    if video is None:
        return out_p, None
    video_p = check_output_dir(video, force=force, flag=wording.video, command=PROG,
                               inputs=inputs)  # fmt: skip
    if out_p is not None and folders_overlap(out_p, video_p):
        raise UsageError(wording.overlap)
    try:
        import rov_gym.eval.video  # noqa: F401
    except ImportError as e:
        raise UsageError(
            f"{wording.video} needs the render extra (pip install 'rov-gym[render]'): {e}"
        ) from None
    return out_p, video_p
