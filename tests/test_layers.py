"""The package's layering: rov_gym < baselines < train < eval < bench, no cycles, one name."""

from __future__ import annotations

import ast
import builtins
import importlib
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Layers, lowest first, and the folders (installed as rov_gym.<name>) that make them.
LAYERS = {"rov_gym": 0, "baselines": 1, "train": 2, "eval": 3}
FOLDERS = {"rov_gym": ROOT / "rov_gym", "baselines": ROOT / "baselines",
           "train": ROOT / "train", "eval": ROOT / "eval"}  # fmt: skip


def module_layer(name: str) -> int | None:
    parts = name.split(".")
    if parts[0] != "rov_gym":
        return None
    return LAYERS.get(parts[1], 0) if len(parts) > 1 else 0


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def modules():
    for layer, folder in FOLDERS.items():
        for path in sorted(folder.glob("*.py")):
            name = "rov_gym" if layer == "rov_gym" else f"rov_gym.{layer}"
            yield f"{name}.{path.stem}", LAYERS[layer], path


def test_no_module_imports_from_a_layer_above_it():
    upward = []
    for name, layer, path in modules():
        for imp in imports_of(path):
            target = module_layer(imp)
            if target is not None and target > layer:
                upward.append(f"{name} imports {imp}")
    assert not upward, upward


def test_there_is_no_import_cycle():
    graph: dict[str, set[str]] = {}
    names = {n for n, _, _ in modules()}
    for name, _, path in modules():
        graph[name] = {i for i in imports_of(path) if i in names and i != name}
    seen, stack = set(), []

    def visit(n: str) -> None:
        if n in stack:
            raise AssertionError(" -> ".join(stack[stack.index(n) :] + [n]))
        if n in seen:
            return
        stack.append(n)
        for m in graph.get(n, ()):
            visit(m)
        stack.pop()
        seen.add(n)

    for n in graph:
        visit(n)


#: The private attributes of the env classes (rov_gym.env, rov_gym.vector).
ENV_PRIVATE = {"_sim", "_action", "_ended", "_renderer", "_rngs", "_seeds", "_done",
               "_needs_reset", "_actions", "_renderers", "_kwargs"}  # fmt: skip


def test_no_module_outside_the_env_reads_its_private_state():
    offenders = []
    for name, _, path in modules():
        if name in ("rov_gym.env", "rov_gym.vector"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Attribute)
                and node.attr in ENV_PRIVATE
                and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))
            ):
                offenders.append(f"{name}:{node.lineno} .{node.attr}")
    assert not offenders, offenders


def test_installed_distribution_adds_no_top_level_name_but_rov_gym():
    from importlib.metadata import distribution

    dist = distribution("rov-gym")
    top = (dist.read_text("top_level.txt") or "").split()
    assert top == ["rov_gym"]  # the import names the distribution installs


def test_scenarios_do_not_depend_on_the_extras(monkeypatch):
    """With only rov-gym[rl] installed there is no scipy: the paper scenario and
    rov-train --scenario paper still get the calibrated kwargs."""
    real_import = builtins.__import__

    def no_scipy(name, *args, **kwargs):
        if name == "scipy" or name.startswith("scipy.") or name.startswith("qpsolvers"):
            raise ImportError(f"No module named {name!r} (hidden by the test)")
        return real_import(name, *args, **kwargs)

    for mod in [m for m in sys.modules if m.startswith(("scipy", "qpsolvers", "rov_gym"))]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setattr(builtins, "__import__", no_scipy)
    scenarios = importlib.import_module("rov_gym.scenarios")
    paper = scenarios.get_scenario("paper")
    assert paper.env_kwargs["sensor"]["depth_noise_std"] == pytest.approx(0.0172)
    from rov_gym.train.cli import build_parser, config_from_args

    args = build_parser().parse_args(
        ["--algo", "ppo", "--out", "/tmp/never-written", "--scenario", "paper"]
    )
    config = config_from_args(args)[0]
    assert config.env_kwargs["sensor"]["depth_noise_std"] == pytest.approx(0.0172)


#: Each scenario's version and the hash of its kwargs: change one, change the other.
PINNED_VERSIONS = {
    "paper": (1, "92561c2e0fa8"),
    "noisy-sensor": (1, "7eb7f1f1a63b"),
    "current": (1, "a25032b1fab7"),
    "mismatch": (1, "a8e9acb52bbb"),
    "pool": (1, "a1aed5b5f4a7"),
    "unseen-dive": (1, "db657da08015"),
    "heavy-payload": (1, "c5d20619ad2d"),
    "randomized": (1, "c9121ea6a04e"),
    "random-dive": (1, "750e7f22debf"),
}


def test_each_scenario_version_is_pinned_to_its_kwargs():
    from rov_gym.scenarios import SCENARIOS

    assert set(SCENARIOS) == set(PINNED_VERSIONS)
    for name, sc in SCENARIOS.items():
        version, digest = PINNED_VERSIONS[name]
        assert (sc.version, sc.kwargs_hash) == (version, digest), (
            f"{name}: its kwargs changed (hash {sc.kwargs_hash}); raise its version and pin both"
        )


def test_the_env_package_imports_only_its_declared_dependencies():
    # every third-party module that rov_gym/*.py imports at module level (outside a
    # try, a function or a class: the unconditional imports) belongs to a core dependency
    # of rov-gym: numba was once imported this way without being declared
    import re
    from importlib import metadata

    def core(dist: str) -> set[str]:
        reqs = metadata.requires(dist) or []
        return {re.split(r"[ <>=!;\[~]", r, maxsplit=1)[0].lower().replace("_", "-")
                for r in reqs if "extra ==" not in r}  # fmt: skip

    declared = core("rov-gym")
    assert "numba" in declared
    owners = metadata.packages_distributions()
    stdlib = set(sys.stdlib_module_names)
    undeclared = {}
    for path in sorted((ROOT / "rov_gym").glob("*.py")):
        for node in ast.parse(path.read_text()).body:  # module level only
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in {n.split(".")[0] for n in names} - stdlib - {"rov_gym", "__future__"}:
                dists = {d.lower().replace("_", "-") for d in owners.get(name, [name])}
                if not dists & declared:
                    undeclared.setdefault(name, []).append(path.name)
    assert not undeclared, f"imported at module level but not a core dependency: {undeclared}"
