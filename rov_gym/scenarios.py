"""Named, documented and versioned configurations of PoseiBoT-Depth-v0, as plain data.

A :class:`Scenario` is a set of keyword arguments of the env with a name, a version and
a description. The version is raised whenever a scenario's arguments change (a test pins
each version to a hash of its arguments, :attr:`Scenario.kwargs_hash`), so that two
results name the same conditions only when they print the same version. Every scenario
starts from the ``paper`` scenario's arguments (the paper's simulation test) and changes
only what its description says. Nothing here depends on an optional extra: the calibrated
values of the paper protocol are numbers in this module
(:mod:`rov_gym.baselines.paper_protocol` re-derives them).

From Gymnasium::

    env = gym.make("PoseiBoT-Depth-v0", scenario="current")            # one env
    envs = gym.make_vec("PoseiBoT-Depth-v0", 64, scenario="current")   # the batched env
    env = gym.make("PoseiBoT-Depth-v0", scenario="pool", sensor={"dropout_rate": 0.2})

keyword arguments given beside ``scenario`` are merged over its arguments (mappings such
as ``sensor`` key by key). ``paper_figures`` holds, for the scenarios the paper reports
on, the paper's own numbers per controller (``"pd"`` for PD, ``"mpc-pd"`` for MPC+PD) in
the leaderboard's metric names: Tables II and III for ``paper`` (simulation), Tables IV
and V for ``pool`` (implementation).
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rov_gym.errors import ParameterError

#: The paper's Tables II (MSE z, m^2) and III (RMS T3-T4 about the trim, N), simulation.
PAPER_TABLES: dict[str, dict[str, float]] = {
    "PD": {"mse_z": 0.0066, "rms_t3_t4": 4.1139},
    "MPC+PD": {"mse_z": 0.0040, "rms_t3_t4": 0.9578},
}
#: The paper's figures for its simulation test in the leaderboard's names (Table III's
#: "T3-T4" RMS is of ``u = tau - tau0``: the leaderboard's ``rms_trim``).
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

#: Depth noise of each pressure sensor (m) that makes our PD reproduce the paper's PD row
#: (``python -m rov_gym.baselines.paper_protocol --calibrate``, docs/calibration.md).
PAPER_DEPTH_NOISE_STD = 0.0172
#: Keyword arguments of the ``paper`` scenario: the paper's simulation test. The LSPB is
#: written out so that later changes of the env's defaults do not move the scenario.
PAPER_ENV_KWARGS: dict[str, Any] = {
    "sensor": {"depth_noise_std": PAPER_DEPTH_NOISE_STD},
    "trajectory": {
        "start_depth": 0.5,
        "end_depth": 3.5,
        "start_time": 5.0,
        "duration": 40.0,
        "blend_time": 10.0,
    },
    "episode_duration": 60.0,
    "control_period": 0.1,
}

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
#: Water current of ``current``: 0.10 m/s north and 0.05 m/s down, plus a Gauss-Markov
#: gust of 0.05 m/s standard deviation and 20 s correlation time.
CURRENT = {"velocity": [0.10, 0.0, 0.05], "gauss_markov_std": 0.05, "gauss_markov_time": 20.0}
#: Plant factors of ``mismatch`` (the controllers keep the nominal model).
MISMATCH = {
    "added_mass": 1.3,
    "damping": 0.7,
    "buoyancy": 1.005,
    "center_of_buoyancy": 0.7,
    "thrust_gain": 0.85,
}
#: The pool conditions of the paper's implementation test (Sec. V, Tables IV and V).
POOL = {
    "sensor": {"depth_noise_std": 0.03, "dropout_rate": 0.10, "corrupt_rate": 0.05},
    "control_period": 0.2,
    "actuation_delay": 0.2,
    "mismatch": {"added_mass": 1.3, "damping": 1.5, "thrust_gain": 0.9},
}
#: Half-widths of the per-episode uniform factors of ``randomized``.
RANDOMIZE = {
    "added_mass": 0.3,
    "damping": 0.5,
    "buoyancy": 0.005,
    "center_of_buoyancy": 0.3,
    "thrust_gain": 0.15,
}
#: Per-episode ranges of the control loop of ``randomized-loop`` (s): the paper's 10 Hz to
#: 4 Hz, and no delay to 0.3 s (the pool's 5 Hz with 0.2 s lies inside).
RANDOMIZE_LOOP = {"control_period": [0.1, 0.25], "actuation_delay": [0.0, 0.3]}
#: Sensor faults of ``randomized-loop``: between the paper's noise and the pool's faults.
RANDOMIZED_SENSOR = {"depth_noise_std": 0.03, "dropout_rate": 0.05, "corrupt_rate": 0.02}
#: Current of ``randomized-loop``: a Gauss-Markov current of 0.1 m/s per component, drawn
#: from its stationary law at each reset (so each episode starts in another current).
RANDOMIZED_CURRENT = {"velocity": [0.0, 0.0, 0.0], "gauss_markov_std": 0.1,
                      "gauss_markov_time": 20.0}  # fmt: skip
#: ``randomized-tuning``: the conditions the classical agents were tuned on
#: (``rov_gym.baselines.tune.TUNING_SCENARIOS``), as ranges a learner trains on. Plant
#: factors as ``randomized`` (the tuning ascent's added mass 1.15, damping 0.85, buoyancy
#: 1.002 and thrust gain 0.92 inside); the loop of the tuning ascent, 5 Hz with 0.2 s of
#: delay, at the top of its ranges; the noisiest tuning instruments (4 cm depth noise, 1 cm
#: bias, 3 % stale and 1 % corrupted readings, 0.006 rad attitude noise); a Gauss-Markov
#: current of 0.05 m/s per component (the tuning current is 0.05 m/s north, 0.03 m/s up);
#: dives and ascents as fast as the heavy vehicle's (7 s). Not the heavy vehicle's mass:
#: the env draws no payload per episode.
RANDOMIZED_TUNING = {
    "randomize": RANDOMIZE,
    "random_dive": {
        "start_depth": [0.5, 4.0],
        "end_depth": [0.5, 4.0],
        "start_time": [2.0, 10.0],
        "duration": [7.0, 45.0],
        "blend_fraction": [0.2, 1.0],
    },
    "sensor": {
        "depth_noise_std": 0.04,
        "depth_bias": 0.01,
        "dropout_rate": 0.03,
        "corrupt_rate": 0.01,
        "attitude_noise_std": 0.006,
    },
    "current": {"velocity": [0.0, 0.0, 0.0], "gauss_markov_std": 0.05, "gauss_markov_time": 20.0},
    "randomize_loop": {"control_period": [0.1, 0.2], "actuation_delay": [0.0, 0.2]},
}
#: Ranges of the LSPB drawn at each reset by ``random-dive`` (the dives learners train on).
RANDOM_DIVE = {
    "start_depth": [0.5, 4.0],
    "end_depth": [0.5, 4.0],
    "start_time": [2.0, 10.0],
    "duration": [20.0, 45.0],
    "blend_fraction": [0.2, 1.0],
}
#: ``random-heavy``: the heavy vehicle the classical agents were tuned on
#: (``rov_gym.baselines.tune.TUNING_SCENARIOS["tune-heavy"]``: 12 kg of payload, mass 97 kg,
#: the task's thrust weight a tenth) on fast ascents drawn around the tuning's (3.8 m to
#: 0.8 m in 7 s): from 3-4 m to 0.5-1.5 m in 6-12 s, 25 s episodes. A learner gets it as a
#: share of its sub-envs (``rov-train --mix``): one env holds one vehicle.
#: ``heavy-payload`` (100 kg, 4.0 m to 0.5 m in 6 s) lies outside it, as it lies outside
#: the classical agents' tuning.
RANDOM_HEAVY = {
    "vehicle": {"mass": 97.0},
    "thrust_weight": 0.001,
    "episode_duration": 25.0,
    # random-dive's blend fractions, on the heavy ascents' depths and times
    "random_dive": {**RANDOM_DIVE, "start_depth": [3.0, 4.0], "end_depth": [0.5, 1.5],
                    "start_time": [2.0, 6.0], "duration": [6.0, 12.0]},
}  # fmt: skip
#: The dive of ``unseen-dive``: an ascent, the opposite of the standard dive.
UNSEEN_DIVE = {
    "start_depth": 4.0,
    "end_depth": 1.0,
    "start_time": 8.0,
    "duration": 30.0,
    "blend_time": 8.0,
}
#: ``heavy-payload``: 15 kg of payload (the vehicle's mass 85 -> 100 kg at the same
#: displaced volume, so it is 143 N heavy in water and the hover trim is 71.5 N per vertical
#: thruster, leaving 28.5 N of the 100 N limit upwards), and a fast ascent: 4.0 m to 0.5 m
#: in 6 s with 1.5 s blends (cruise 0.78 m/s), which needs more upward thrust than is left.
#: The task's thrust weight is a tenth of the others' (0.001 per N^2): the 71.5 N that
#: every controller must hold all episode would otherwise cost 102 a step, drown the rest
#: of the score and make surfacing early (100 a lost step) cheaper than staying.
HEAVY_PAYLOAD = {
    "vehicle": {"mass": 100.0},
    "thrust_weight": 0.001,
    "trajectory": {
        "start_depth": 4.0,
        "end_depth": 0.5,
        "start_time": 5.0,
        "duration": 6.0,
        "blend_time": 1.5,
    },
    "episode_duration": 30.0,
}


def merge_kwargs(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict:
    """Deep copy of ``base`` with ``changes`` applied; mapping values are merged key by key."""
    out = copy.deepcopy(dict(base))
    for key, value in changes.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_kwargs(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def canonical_json(value: Any) -> str:
    """``value`` as JSON with sorted keys and no spaces: the text two equal configurations share."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


class UnknownScenarioError(ParameterError, KeyError):
    """A scenario or suite name that is not defined; the message lists the known ones.

    A :class:`~rov_gym.errors.ParameterError` (``ValueError``) like every other bad
    argument, and still a ``KeyError`` for code that catches that."""

    def __str__(self) -> str:  # KeyError would print the message quoted
        return str(self.args[0])


@dataclass(frozen=True)
class Scenario:
    """One named, versioned configuration of ``PoseiBoT-Depth-v0``.

    Attributes
    ----------
    name : str
        The name the command lines take (``--scenarios``, ``--scenario``).
    version : int
        Raised whenever ``env_kwargs`` change.
    description : str
        What the scenario models and why its values were chosen.
    env_kwargs : dict
        Keyword arguments of :class:`rov_gym.PoseiBoTDepthEnv` (plain JSON values).
    paper_figures : dict or None
        The paper's figures per controller (``"pd"``, ``"mpc-pd"``) and metric name.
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

    @property
    def kwargs_hash(self) -> str:
        """The first 12 hex digits of the SHA-256 of the canonical JSON of ``env_kwargs``."""
        return hashlib.sha256(canonical_json(self.env_kwargs).encode()).hexdigest()[:12]

    def make_env(self, **overrides: Any) -> Any:
        """A fresh :class:`rov_gym.PoseiBoTDepthEnv` of this scenario, ``overrides`` merged.

        Built through Gymnasium's registry (and unwrapped), so that this data module does
        not import the env.
        """
        import gymnasium as gym

        env = gym.make("PoseiBoT-Depth-v0", disable_env_checker=True,
                       **merge_kwargs(self.env_kwargs, overrides))  # fmt: skip
        return env.unwrapped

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


def _scenario(name: str, version: int, description: str, changes: Mapping | None = None,
              **extra: Any) -> Scenario:  # fmt: skip
    kwargs = merge_kwargs(PAPER_ENV_KWARGS, changes or {})
    return Scenario(name, version, description, kwargs, **extra)


#: Every scenario by name.
SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        _scenario(
            "paper",
            1,
            "The paper's simulation test (Sec. V, Figs. 5-6, Tables II and III): the LSPB "
            "depth reference from 0.5 m to 3.5 m, the nominal plant, 10 Hz control, and the "
            "pressure-sensor noise that rov_gym.baselines.paper_protocol calibrates so that "
            "the PD reproduces the paper's PD row.",
            paper_figures=copy.deepcopy(PAPER_SIMULATION_FIGURES),
            paper_tables="Tables II and III",
        ),
        _scenario(
            "noisy-sensor",
            1,
            "The paper test with degraded instruments: pressure noise 5 cm per sensor (about "
            "3x the paper scenario's), 2 cm depth bias, 5 % stale and 2 % corrupted pressure "
            "readings per sensor and step (the median-of-four fusion rejects one bad sensor, "
            "not two), 0.5 deg attitude noise and a 0.5 deg pitch bias.",
            {"sensor": NOISY_SENSOR},
        ),
        _scenario(
            "current",
            1,
            "The paper test in moving water: a constant current of 0.10 m/s north and "
            "0.05 m/s down (earth frame) with a first-order Gauss-Markov variation of "
            "0.05 m/s standard deviation and 20 s correlation time. A vertical current is "
            "what a depth controller must reject; a horizontal one drags the vehicle and "
            "couples into pitch through the quadratic damping.",
            {"current": CURRENT},
        ),
        _scenario(
            "mismatch",
            1,
            "The paper test on a plant that differs from the model the controllers were "
            "designed on: added mass x1.3 (the spheroid approximation the paper blames), "
            "damping x0.7, buoyancy x1.005 (about 4 N more lift), metacentric height x0.7 "
            "(weaker pitch restoring moment) and thrusters delivering 85 % of the command.",
            {"mismatch": MISMATCH},
        ),
        _scenario(
            "pool",
            1,
            "The conditions the paper names for its pool test (Sec. V, Fig. 7, Tables IV "
            "and V): communication errors between microprocessor and pressure sensors "
            "(10 % stale and 5 % corrupted readings per sensor and step, 3 cm noise), a "
            "controller slow against the vehicle (5 Hz control, and one control period, "
            "0.2 s, from measurement to actuation) and a plant that its linear model misses "
            "(added mass x1.3, damping x1.5, thrusters at 90 % of the command).",
            POOL,
            paper_figures=copy.deepcopy(PAPER_POOL_FIGURES),
            paper_tables="Tables IV and V",
        ),
        _scenario(
            "unseen-dive",
            1,
            "The paper test along another LSPB: an ascent from 4.0 m to 1.0 m between 8 s "
            "and 38 s with 8 s blends (0.136 m/s at cruise), the opposite direction of the "
            "standard dive. No training episode of the shipped agents follows it: the "
            "nominal ones are trained on dives drawn from continuous ranges (random-dive).",
            {"trajectory": UNSEEN_DIVE},
        ),
        _scenario(
            "heavy-payload",
            1,
            "Constraints that bind: the vehicle carries 15 kg of payload (mass 100 kg, "
            "143 N heavy in water; the agents' nominal model knows it, so the hover trim is "
            "71.5 N per vertical thruster and 28.5 N of the 100 N limit is left upwards) and "
            "ascends fast, 4.0 m to 0.5 m in 6 s with 1.5 s blends (cruise 0.78 m/s), which "
            "asks for more upward thrust than the thrusters have; 30 s episodes; the task's "
            "thrust weight is 0.001 per N^2 (a tenth), so that the weight held all episode "
            "does not drown the score nor make an early surfacing cheaper than staying. The thrust "
            "limits bind for every agent that tries to follow: it tells a constrained MPC "
            "from a regulator that is clipped by its actuators.",
            HEAVY_PAYLOAD,
        ),
        _scenario(
            "randomized",
            1,
            "Domain randomization for training robust agents: each episode draws the plant "
            "factors uniformly from added mass [0.7, 1.3], damping [0.5, 1.5], buoyancy "
            "[0.995, 1.005], metacentric height [0.7, 1.3] and thrust gain [0.85, 1.15] "
            "(from the env's np_random, so a seed fixes them), covering the mismatch and "
            "pool plants.",
            {"randomize": RANDOMIZE},
        ),
        _scenario(
            "randomized-loop",
            1,
            "Training conditions for robust agents: randomized's plant factors, random "
            "dives, sensor noise 3 cm with 5 % stale and 2 % corrupted readings, a "
            "Gauss-Markov current of 0.1 m/s per component (20 s), and the control loop "
            "drawn per episode: period uniform in [0.1, 0.25] s, actuation delay uniform "
            "in [0, 0.3] s rounded to whole periods (rov_gym.loop_randomization). The "
            "plants of mismatch and pool and the loop of pool lie inside these ranges.",
            {
                "randomize": RANDOMIZE,
                "random_dive": RANDOM_DIVE,
                "sensor": RANDOMIZED_SENSOR,
                "current": RANDOMIZED_CURRENT,
                "randomize_loop": RANDOMIZE_LOOP,
            },
        ),
        _scenario(
            "randomized-tuning",
            1,
            "Training conditions that are the classical agents' tuning distribution as "
            "ranges (rov_gym.baselines.tune): randomized's plant factors, random dives and "
            "ascents of 7-45 s, sensor noise 4 cm with a 1 cm bias, 3 % stale and 1 % "
            "corrupted readings and 0.006 rad attitude noise, a Gauss-Markov current of "
            "0.05 m/s per component (20 s), and the control loop drawn per episode: period "
            "uniform in [0.1, 0.2] s, delay uniform in [0, 0.2] s. The heavy vehicle's "
            "payload is not drawn (one mass per env).",
            RANDOMIZED_TUNING,
        ),
        _scenario(
            "random-heavy",
            1,
            "The heavy vehicle of the classical agents' tuning (12 kg of payload, mass 97 kg, "
            "the task's thrust weight 0.001 per N^2) on fast ascents drawn around the "
            "tuning's: from 3-4 m to 0.5-1.5 m in 6-12 s (start 2-6 s, blends 20-100 %), "
            "25 s episodes. What a learner mixes into its training (rov-train --mix "
            "random-heavy:0.25), since one env holds one vehicle. heavy-payload (100 kg, "
            "4.0 m to 0.5 m in 6 s) lies outside it.",
            RANDOM_HEAVY,
        ),
        _scenario(
            "random-dive",
            1,
            "The paper test with the dive drawn at each reset (from the env's np_random): "
            "start and end depths in [0.5, 4.0] m (dives and ascents), start in [2, 10] s, "
            "duration in [20, 45] s, blends of 20-100 % of half the duration. What the "
            "shipped learners train on, so that they track any such LSPB rather than "
            "memorise one.",
            {"random_dive": RANDOM_DIVE},
        ),
    )
}


@dataclass(frozen=True)
class Suite:
    """A named list of scenarios and the number of seeds run on each by default."""

    name: str
    scenarios: tuple
    seeds: int
    description: str


#: Named suites. ``default`` is what ``rov-leaderboard`` runs without arguments; it must
#: finish in under 3 minutes on a 2-core machine with every built-in agent.
SUITES: dict[str, Suite] = {
    s.name: s
    for s in (
        Suite(
            "default",
            (
                "paper",
                "noisy-sensor",
                "current",
                "mismatch",
                "pool",
                "unseen-dive",
                "heavy-payload",
            ),
            10,
            "the paper's simulation test, the four robustness scenarios, an unseen dive and "
            "the heavy payload where the thrust limits bind, 10 seeds each",
        ),
        Suite("paper", ("paper",), 10, "the paper's simulation test, 10 seeds"),
        Suite(
            "robustness",
            ("noisy-sensor", "current", "mismatch", "pool"),
            10,
            "the four robustness scenarios, 10 seeds each",
        ),
        Suite("all", tuple(SCENARIOS), 10, "every scenario, 10 seeds each"),
    )
}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; an unknown name raises an error listing the known ones."""
    if name not in SCENARIOS:
        raise UnknownScenarioError(
            f"unknown scenario {name!r}; known scenarios: {', '.join(SCENARIOS)}"
            f"; suites: {', '.join(SUITES)}"
        )
    return SCENARIOS[name]


def get_suite(name: str) -> Suite:
    """The suite called ``name``; an unknown name raises an error listing the known ones."""
    if name not in SUITES:
        raise UnknownScenarioError(f"unknown suite {name!r}; known suites: {', '.join(SUITES)}")
    return SUITES[name]


def resolve_scenarios(names: Sequence[str]) -> list[Scenario]:
    """Scenarios for a list of scenario and suite names, in order, without repeats."""
    out: dict[str, Scenario] = {}
    for name in names:
        if name in SCENARIOS:
            out.setdefault(name, SCENARIOS[name])
        elif name in SUITES:
            for s in SUITES[name].scenarios:
                out.setdefault(s, SCENARIOS[s])
        else:
            raise UnknownScenarioError(
                f"unknown scenario {name!r}; known scenarios: {', '.join(SCENARIOS)}"
                f"; suites: {', '.join(SUITES)}"
            )
    return list(out.values())


def scenario_kwargs(name: str, **overrides: Any) -> dict:
    """The env keyword arguments of scenario ``name`` with ``overrides`` merged over them."""
    return merge_kwargs(get_scenario(name).env_kwargs, overrides)
