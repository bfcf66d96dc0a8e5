"""Named, documented and versioned env configurations that the leaderboard scores agents on.

A :class:`Scenario` is a set of keyword arguments of
:class:`rov_gym.PoseiBoTDepthEnv` with a name, a version and a description.
The version is raised whenever a scenario's arguments change, so that two
leaderboards name the same conditions only when they print the same version.
Every scenario starts from the ``paper`` scenario's arguments (the paper's
simulation test) and changes only what its description says.

``paper_figures`` holds, for the scenarios the paper reports on, the paper's
own numbers per controller (``"pd"`` for PD, ``"mpc-pd"`` for MPC+PD) in the
leaderboard's metric names: Tables II and III for ``paper`` (simulation),
Tables IV and V for ``pool`` (implementation).

The robustness scenarios use env options (``current``, ``mismatch``,
``randomize``, ``actuation_delay`` and sensor faults) that the installed
``rov_gym`` may not accept yet; :meth:`Scenario.missing_options` says which are
missing and the default suite leaves such scenarios out.
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

#: The paper's figures for its simulation test (Tables II and III). Table III gives one
#: RMS value for "T3-T4", of ``u = tau - tau0``: compared with the leaderboard's
#: ``rms_trim``. ``rov_gym.baselines.paper_protocol.PAPER_TABLES`` is preferred where it exists.
PAPER_SIMULATION_FIGURES: dict[str, dict[str, float]] = {
    "pd": {"mse_z": 0.0066, "rms_trim": 4.1139},
    "mpc-pd": {"mse_z": 0.0040, "rms_trim": 0.9578},
}

#: The paper's figures for its pool test (Tables IV and V). Table IV prints the pitch MSE
#: in "deg", read as deg^2 like Table II's "m" is read as m^2.
PAPER_POOL_FIGURES: dict[str, dict[str, float]] = {
    "pd": {"mse_z": 0.4869, "mse_pitch": 0.1360, "rms_t3": 83.3950, "rms_t4": 88.2674},
    "mpc-pd": {"mse_z": 0.0969, "mse_pitch": 0.1367, "rms_t3": 72.3631, "rms_t4": 75.3926},
}

#: The paper's name of each controller whose figures it prints.
PAPER_CONTROLLER_NAMES = {"pd": "PD", "mpc-pd": "MPC+PD"}


class UnknownScenarioError(KeyError):
    """A scenario or suite name that is not defined; the message lists the known ones."""

    def __str__(self) -> str:  # KeyError would print the message quoted
        return str(self.args[0])


class ScenarioUnavailableError(RuntimeError):
    """A scenario needs env options that the installed ``rov_gym`` does not accept."""


@dataclass(frozen=True)
class Scenario:
    """One named, versioned configuration of ``PoseiBoT-Depth-v0``.

    Parameters
    ----------
    name : str
        The name the command line takes (``--scenarios``).
    version : int
        Raised whenever ``env_kwargs`` change.
    description : str
        What the scenario models and why its values were chosen.
    env_kwargs : dict
        Keyword arguments of :class:`rov_gym.PoseiBoTDepthEnv`.
    paper_figures : dict or None
        The paper's figures per controller (``"pd"``, ``"mpc-pd"``) and metric name,
        for the scenarios that reproduce a test of the paper.
    paper_tables : str
        Which of the paper's tables ``paper_figures`` come from.
    """

    name: str
    version: int
    description: str
    env_kwargs: dict = field(default_factory=dict)
    paper_figures: dict | None = None
    paper_tables: str = ""

    @property
    def label(self) -> str:
        """``name v<version>``, as the leaderboard prints it."""
        return f"{self.name} v{self.version}"

    def missing_options(self) -> list[str]:
        """Names of the env options this scenario uses that the installed env lacks."""
        from rov_gym.env import PoseiBoTDepthEnv
        from rov_gym.sensors import SensorParams

        accepted = set(inspect.signature(PoseiBoTDepthEnv.__init__).parameters)
        missing = [k for k in self.env_kwargs if k not in accepted]
        sensor = self.env_kwargs.get("sensor")
        if isinstance(sensor, Mapping):
            known = {f for f in SensorParams.__dataclass_fields__}
            missing += [f"sensor.{k}" for k in sensor if k not in known]
        return missing

    @property
    def available(self) -> bool:
        """Whether the installed env accepts every option this scenario uses."""
        return not self.missing_options()

    def make_env(self, **overrides: Any) -> Any:
        """A fresh :class:`rov_gym.PoseiBoTDepthEnv` of this scenario.

        ``overrides`` are merged over ``env_kwargs`` (mappings such as ``sensor``
        are merged key by key).

        Raises
        ------
        ScenarioUnavailableError
            If the installed env lacks an option this scenario uses.
        """
        missing = self.missing_options()
        if missing:
            raise ScenarioUnavailableError(
                f"scenario {self.name!r} needs env option(s) {', '.join(missing)}, "
                "which the installed rov_gym does not accept yet"
            )
        from rov_gym.env import PoseiBoTDepthEnv

        return PoseiBoTDepthEnv(**merge_kwargs(self.env_kwargs, overrides))

    def with_overrides(self, **overrides: Any) -> Scenario:
        """The same scenario with ``overrides`` merged into its env arguments (for tests)."""
        return Scenario(
            self.name,
            self.version,
            self.description,
            merge_kwargs(self.env_kwargs, overrides),
            self.paper_figures,
            self.paper_tables,
        )


def merge_kwargs(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict:
    """Deep copy of ``base`` with ``changes`` applied; mapping values are merged key by key."""
    out = copy.deepcopy(dict(base))
    for key, value in changes.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_kwargs(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def paper_env_kwargs() -> dict:
    """The env arguments of the paper's simulation test.

    ``rov_gym.baselines.paper_protocol.PAPER_ENV_KWARGS`` where it exists (the classical
    agents' protocol owns them), else ``{}``: the env's defaults, which are the
    paper's test.
    """
    try:
        from rov_gym.baselines.paper_protocol import PAPER_ENV_KWARGS
    except ImportError:
        return {}
    return copy.deepcopy(dict(PAPER_ENV_KWARGS))


def paper_simulation_figures() -> dict[str, dict[str, float]]:
    """Tables II and III in the leaderboard's names.

    From ``rov_gym.baselines.paper_protocol.PAPER_TABLES`` (rows ``"PD"``, ``"MPC+PD"``, keys
    ``mse_z``, ``rms_t3_t4``) where it exists, so that the figures the classical agents
    are calibrated on and the ones printed are the same; else
    :data:`PAPER_SIMULATION_FIGURES`.
    """
    try:
        from rov_gym.baselines.paper_protocol import PAPER_TABLES
    except ImportError:
        return copy.deepcopy(PAPER_SIMULATION_FIGURES)
    names = {"PD": "pd", "MPC+PD": "mpc-pd"}
    keys = {"mse_z": "mse_z", "rms_t3_t4": "rms_trim"}
    out = {
        names[row]: {keys[k]: float(v) for k, v in figs.items() if k in keys}
        for row, figs in PAPER_TABLES.items()
        if row in names
    }
    return out or copy.deepcopy(PAPER_SIMULATION_FIGURES)


# ----------------------------------------------------------------------------- scenarios
def _paper() -> Scenario:
    return Scenario(
        name="paper",
        version=1,
        description=(
            "The paper's simulation test (Sec. V, Figs. 5-6, Tables II and III): the LSPB "
            "depth reference from 0.5 m to 3.5 m, the nominal plant, 10 Hz control, and the "
            "pressure-sensor noise that rov_gym.baselines.paper_protocol calibrates so that the PD "
            "reproduces the paper's PD row."
        ),
        env_kwargs=paper_env_kwargs(),
        paper_figures=paper_simulation_figures(),
        paper_tables="Tables II and III",
    )


#: Sensor faults of ``noisy-sensor``: 5 cm of noise on each pressure sensor (about 3x the
#: paper scenario's 1.7 cm), a 2 cm calibration drift, 5 % stale and 2 % corrupted readings
#: per sensor and step, 0.5 deg of AHRS noise and a 0.5 deg IMU misalignment in pitch.
NOISY_SENSOR = {
    "depth_noise_std": 0.05,
    "depth_bias": 0.02,
    "dropout_rate": 0.05,
    "corrupt_rate": 0.02,
    "attitude_noise_std": 0.0087,
    "pitch_bias": 0.0087,
}


def _noisy_sensor() -> Scenario:
    return Scenario(
        name="noisy-sensor",
        version=1,
        description=(
            "The paper test with degraded instruments: pressure noise 5 cm per sensor (about "
            "3x the paper scenario's), 2 cm depth bias, 5 % stale and 2 % corrupted pressure readings per "
            "sensor and step (the median-of-four fusion rejects one bad sensor, not two), "
            "0.5 deg attitude noise and a 0.5 deg pitch bias."
        ),
        env_kwargs=merge_kwargs(paper_env_kwargs(), {"sensor": NOISY_SENSOR}),
    )


#: Water current of ``current``: 0.10 m/s north and 0.05 m/s down, plus a Gauss-Markov
#: gust of 0.05 m/s standard deviation and 20 s correlation time.
CURRENT = {"velocity": [0.10, 0.0, 0.05], "gauss_markov_std": 0.05, "gauss_markov_time": 20.0}


def _current() -> Scenario:
    return Scenario(
        name="current",
        version=1,
        description=(
            "The paper test in moving water: a constant current of 0.10 m/s north and "
            "0.05 m/s down (earth frame) with a first-order Gauss-Markov variation of "
            "0.05 m/s standard deviation and 20 s correlation time. A vertical current is "
            "what a depth controller must reject; a horizontal one drags the vehicle and "
            "couples into pitch through the quadratic damping."
        ),
        env_kwargs=merge_kwargs(paper_env_kwargs(), {"current": CURRENT}),
    )


#: Plant factors of ``mismatch`` (the controllers keep the nominal model).
MISMATCH = {
    "added_mass": 1.3,
    "damping": 0.7,
    "buoyancy": 1.005,
    "center_of_buoyancy": 0.7,
    "thrust_gain": 0.85,
}


def _mismatch() -> Scenario:
    return Scenario(
        name="mismatch",
        version=1,
        description=(
            "The paper test on a plant that differs from the model the controllers were "
            "designed on: added mass x1.3 (the spheroid approximation the paper blames), "
            "damping x0.7, buoyancy x1.005 (about 4 N more lift), metacentric height x0.7 "
            "(weaker pitch restoring moment) and thrusters delivering 85 % of the command."
        ),
        env_kwargs=merge_kwargs(paper_env_kwargs(), {"mismatch": MISMATCH}),
    )


#: The pool conditions of the paper's implementation test (Sec. V, Tables IV and V).
POOL = {
    "sensor": {"depth_noise_std": 0.03, "dropout_rate": 0.10, "corrupt_rate": 0.05},
    "control_period": 0.2,
    "actuation_delay": 0.2,
    "mismatch": {"added_mass": 1.3, "damping": 1.5, "thrust_gain": 0.9},
}


def _pool() -> Scenario:
    return Scenario(
        name="pool",
        version=1,
        description=(
            "The conditions the paper names for its pool test (Sec. V, Fig. 7, Tables IV "
            "and V): communication errors between microprocessor and pressure sensors "
            "(10 % stale and 5 % corrupted readings per sensor and step, 3 cm noise), a "
            "controller slow against the vehicle (5 Hz control, and one control period, "
            "0.2 s, from measurement to actuation) and a plant that its linear model misses "
            "(added mass x1.3, damping x1.5, thrusters at 90 % of the command)."
        ),
        env_kwargs=merge_kwargs(paper_env_kwargs(), POOL),
        paper_figures=copy.deepcopy(PAPER_POOL_FIGURES),
        paper_tables="Tables IV and V",
    )


#: Half-widths of the per-episode uniform factors of ``randomized``.
RANDOMIZE = {
    "added_mass": 0.3,
    "damping": 0.5,
    "buoyancy": 0.005,
    "center_of_buoyancy": 0.3,
    "thrust_gain": 0.15,
}


def _randomized() -> Scenario:
    return Scenario(
        name="randomized",
        version=1,
        description=(
            "Domain randomization for training robust agents: each episode draws the plant "
            "factors uniformly from added mass [0.7, 1.3], damping [0.5, 1.5], buoyancy "
            "[0.995, 1.005], metacentric height [0.7, 1.3] and thrust gain [0.85, 1.15] "
            "(from the env's np_random, so a seed fixes them), covering the mismatch and "
            "pool plants."
        ),
        env_kwargs=merge_kwargs(paper_env_kwargs(), {"randomize": RANDOMIZE}),
    )


_BUILDERS = {
    "paper": _paper,
    "noisy-sensor": _noisy_sensor,
    "current": _current,
    "mismatch": _mismatch,
    "pool": _pool,
    "randomized": _randomized,
}


class _Registry(Mapping):
    """The scenarios by name, each built on first use (``paper`` reads the baselines)."""

    def __init__(self) -> None:
        self._built: dict[str, Scenario] = {}

    def __getitem__(self, name: str) -> Scenario:
        if name not in _BUILDERS:
            raise UnknownScenarioError(
                f"unknown scenario {name!r}; known scenarios: {', '.join(_BUILDERS)}"
                f"; suites: {', '.join(SUITES)}"
            )
        if name not in self._built:
            self._built[name] = _BUILDERS[name]()
        return self._built[name]

    def __iter__(self) -> Iterator[str]:
        return iter(_BUILDERS)

    def __len__(self) -> int:
        return len(_BUILDERS)


#: Every scenario by name.
SCENARIOS: Mapping[str, Scenario] = _Registry()


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; an unknown name raises an error listing the known ones."""
    return SCENARIOS[name]


@dataclass(frozen=True)
class Suite:
    """A named list of scenarios and the number of seeds run on each by default."""

    name: str
    scenarios: tuple
    seeds: int
    description: str

    def available_scenarios(self) -> list[str]:
        """The suite's scenarios that the installed env accepts."""
        return [s for s in self.scenarios if SCENARIOS[s].available]


#: Named suites. ``default`` is what ``rov-leaderboard`` runs without arguments; it must
#: finish in under 3 minutes on a 2-core machine with every built-in agent.
SUITES: dict[str, Suite] = {
    "default": Suite(
        "default",
        ("paper", "noisy-sensor", "current", "mismatch", "pool"),
        10,
        "the paper's simulation test and the four robustness scenarios, 10 seeds each",
    ),
    "paper": Suite("paper", ("paper",), 10, "the paper's simulation test, 10 seeds"),
    "robustness": Suite(
        "robustness",
        ("noisy-sensor", "current", "mismatch", "pool"),
        10,
        "the four robustness scenarios, 10 seeds each",
    ),
    "all": Suite("all", tuple(_BUILDERS), 10, "every scenario (also randomized), 10 seeds each"),
}


def get_suite(name: str) -> Suite:
    """The suite called ``name``; an unknown name raises an error listing the known ones."""
    if name not in SUITES:
        raise UnknownScenarioError(f"unknown suite {name!r}; known suites: {', '.join(SUITES)}")
    return SUITES[name]


def resolve_scenarios(names: Sequence[str]) -> list[Scenario]:
    """Scenarios for a list of scenario and suite names, in order, without repeats.

    A suite name stands for its scenarios that the installed env accepts; a
    scenario named on its own is returned even if unavailable, so that running
    it gives the error that says which option is missing.
    """
    out: dict[str, Scenario] = {}
    for name in names:
        if name in _BUILDERS:
            out.setdefault(name, SCENARIOS[name])
        elif name in SUITES:
            for s in SUITES[name].available_scenarios():
                out.setdefault(s, SCENARIOS[s])
        else:
            raise UnknownScenarioError(
                f"unknown scenario {name!r}; known scenarios: {', '.join(_BUILDERS)}"
                f"; suites: {', '.join(SUITES)}"
            )
    return list(out.values())
