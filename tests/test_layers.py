"""The package's layering: rov_gym < baselines < train < eval < bench, no cycles, one name."""

from __future__ import annotations

import ast
import builtins
import importlib
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Layers, lowest first, and the folders (installed as rov_gym.<name>) that make them;
#: ``bench/`` is a folder of scripts on top (not installed, its scripts import each other by
#: their bare names).
LAYERS = {"rov_gym": 0, "baselines": 1, "train": 2, "eval": 3, "bench": 4}
FOLDERS = {name: ROOT / name for name in LAYERS}


def module_layer(name: str) -> int | None:
    parts = name.split(".")
    if parts[0] == "bench":
        return LAYERS["bench"]
    if parts[0] != "rov_gym":
        return None
    return LAYERS.get(parts[1], 0) if len(parts) > 1 else 0


def _runtime_nodes(tree: ast.AST):
    """Every node except those under ``if TYPE_CHECKING:``: a type-only import is no edge."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test).endswith("TYPE_CHECKING"):
            yield from (n for child in node.orelse for n in ast.walk(child))
            continue
        yield node
        yield from _runtime_nodes(node)


def module_name(layer: str, path: Path) -> str:
    """The import name of ``path`` in ``layer``'s folder: a package is named by its folder
    (``baselines/sysid/__init__.py`` is ``rov_gym.baselines.sysid``), as an import names it."""
    rel = path.relative_to(FOLDERS[layer]).with_suffix("").parts
    if rel[-1] == "__init__":
        rel = rel[:-1]
    base = {"rov_gym": "rov_gym", "bench": "bench"}.get(layer, f"rov_gym.{layer}")
    return ".".join((base, *rel))


def imports_of(path: Path, type_only: bool = False) -> set[str]:
    """The modules ``path`` imports (anywhere in it): ``from P import x`` is an import of
    ``P.x`` where that is a module, else of ``P`` (a name its ``__init__`` defines); with
    ``type_only``, the imports under ``if TYPE_CHECKING:`` too."""
    tree = ast.parse(path.read_text())
    bench = (
        {p.stem for p in FOLDERS["bench"].glob("*.py")}
        if path.parent == FOLDERS["bench"]
        else set()
    )
    known = MODULES or {n for n, _, _ in modules()}

    def named(name: str) -> str:
        # a bench script imports another by its bare name (bench/ is on sys.path)
        return f"bench.{name}" if name.split(".")[0] in bench else name

    out = set()
    for node in ast.walk(tree) if type_only else _runtime_nodes(tree):
        if isinstance(node, ast.Import):
            out |= {named(a.name) for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            module = named(node.module)
            for a in node.names:
                sub = f"{module}.{a.name}"
                out.add(sub if sub in known else module)
    return out


def modules():
    """Every module of the layers, sub-packages included: (import name, layer, path)."""
    for layer, folder in FOLDERS.items():
        for path in sorted(folder.rglob("*.py")):
            yield module_name(layer, path), LAYERS[layer], path


#: The import names of every module of the layers.
MODULES: set[str] = set()
MODULES |= {n for n, _, _ in modules()}


def test_the_module_list_names_packages_as_imports_do():
    names = {n for n, _, _ in modules()}
    assert {"rov_gym", "rov_gym.baselines", "rov_gym.baselines.sysid",
            "rov_gym.baselines.sysid.cli", "rov_gym.train.sweep", "bench.run_all"} <= names  # fmt: skip
    assert not [n for n in names if n.endswith("__init__")]
    assert imports_of(FOLDERS["bench"] / "run_all.py") >= {"bench.env_speed"}
    # an import of a name a package defines is an edge to the package, of a submodule to it
    imports = imports_of(FOLDERS["baselines"] / "sysid" / "cli.py")
    assert {"rov_gym.baselines.identified", "rov_gym.outputs"} <= imports
    assert "rov_gym.baselines" not in imports
    assert "rov_gym.baselines" in imports_of(FOLDERS["eval"] / "specs.py")


def test_no_module_imports_from_a_layer_above_it():
    upward = []
    for name, layer, path in modules():
        for imp in imports_of(path):
            target = module_layer(imp)
            if target is not None and target > layer:
                upward.append(f"{name} imports {imp}")
    assert not upward, upward


def import_graph(type_only: bool = True) -> dict[str, set[str]]:
    """Each module's imports of other modules of the layers; a type-only import counts:
    two modules that name each other's types still cannot be read or moved apart."""
    names = {n for n, _, _ in modules()}
    return {name: {i for i in imports_of(path, type_only) if i in names and i != name}
            for name, _, path in modules()}  # fmt: skip


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (``[a, b, ..., a]``), or None."""
    seen: set[str] = set()
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        if n in stack:
            return stack[stack.index(n) :] + [n]
        if n in seen:
            return None
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if (cycle := visit(m)) is not None:
                return cycle
        stack.pop()
        seen.add(n)
        return None

    for n in sorted(graph):
        if (cycle := visit(n)) is not None:
            return cycle
    return None


def test_there_is_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, " -> ".join(cycle)


def test_a_type_only_import_closes_a_cycle(tmp_path):
    # two modules that import each other, one of them only for a type hint, are a cycle
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("from rov_gym.b import B\n")
    b.write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from rov_gym.a import A\n"
    )
    assert imports_of(b) == {"typing"}
    assert "rov_gym.a" in imports_of(b, type_only=True)
    graph = {"rov_gym.a": {"rov_gym.b"}, "rov_gym.b": {"rov_gym.a"}}
    assert find_cycle(graph) == ["rov_gym.a", "rov_gym.b", "rov_gym.a"]
    assert find_cycle({"rov_gym.a": {"rov_gym.b"}, "rov_gym.b": set()}) is None


#: The private attributes of the env classes (rov_gym.env, rov_gym.vector).
ENV_PRIVATE = {"_sim", "_action", "_ended", "_renderer", "_rngs", "_seeds", "_done",
               "_needs_reset", "_actions", "_renderers", "_kwargs"}  # fmt: skip


def test_no_module_outside_the_env_reads_its_private_state():
    offenders = []
    for name, layer, path in modules():
        if name in ("rov_gym.env", "rov_gym.vector") or layer == LAYERS["bench"]:
            continue  # bench/ measures the env's internals on purpose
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
    "randomized-loop": (1, "77cc2ea81e82"),
    "random-dive": (1, "750e7f22debf"),
    "randomized-tuning": (1, "31d6acdbc0b2"),
    "random-heavy": (1, "d7843008e44f"),
}


def pin_problems(scenarios: dict, pins: dict) -> list[str]:
    """What is wrong with ``pins`` (name -> (version, kwargs hash)) for ``scenarios``."""
    problems = [f"{name}: pinned but not a scenario" for name in sorted(set(pins) - set(scenarios))]
    for name, sc in scenarios.items():
        if name not in pins:
            problems.append(f"{name}: not pinned; pin ({sc.version}, {sc.kwargs_hash!r})")
        elif (sc.version, sc.kwargs_hash) != tuple(pins[name]):
            problems.append(
                f"{name}: its kwargs changed (hash {sc.kwargs_hash}); raise its version and pin both"
            )
    return problems


def test_each_scenario_version_is_pinned_to_its_kwargs():
    from rov_gym.scenarios import SCENARIOS

    assert pin_problems(SCENARIOS, PINNED_VERSIONS) == []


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
