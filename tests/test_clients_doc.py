"""Every Python snippet of docs/clients.md runs as written.

A snippet that imports a library this machine lacks (the ``clients`` extra: TorchRL,
Tianshou, skrl) is skipped with that reason, and fails in CI (``CI`` set), where
``.ci/run`` installs them; ``tests/test_clients.py`` (slow) runs the full recipes.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest
from conftest import require_client

DOC = Path(__file__).resolve().parent.parent / "docs" / "clients.md"
BLOCKS = re.findall(r"```python\n(.*?)```", DOC.read_text("utf-8"), flags=re.S)


def _modules(code: str) -> list[str]:
    return sorted(set(re.findall(r"^(?:from|import) ([A-Za-z_]\w*)", code, flags=re.M)))


#: Each library section of the doc (its heading's start) and the module its snippet imports.
SECTIONS = {
    "TorchRL": "torchrl",
    "Tianshou": "tianshou",
    "skrl": "skrl",
    "A CleanRL-style loop": "gymnasium",
    "stable-baselines3": "stable_baselines3",
    "Gymnasium wrappers": "gymnasium",
}


def test_every_python_block_is_run_and_each_library_section_has_its_snippet():
    text = DOC.read_text("utf-8")
    # every fenced python block is extracted, so test_snippet_runs runs it (an unclosed
    # fence or a block the pattern misses would go untested)
    assert text.count("```python\n") == len(BLOCKS)
    sections = {s.partition("\n")[0]: s for s in re.split(r"^## ", text, flags=re.M)[1:]}
    for heading, module in SECTIONS.items():
        (body,) = [s for h, s in sections.items() if h.startswith(heading)]
        blocks = re.findall(r"```python\n(.*?)```", body, flags=re.S)
        assert any(module in _modules(b) for b in blocks), f"{heading}: no snippet imports {module}"


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_snippet_runs(index):
    code = BLOCKS[index]
    for module in _modules(code):
        if importlib.util.find_spec(module) is None:
            require_client(module)  # skipped here, a failure in CI
    torch = require_client("torch") if "torch" in code or "stable_baselines3" in code else None
    if torch is not None:
        torch.set_num_threads(1)
    namespace: dict = {"__name__": f"clients_doc_{index}"}
    exec(compile(code, f"docs/clients.md[{index}]", "exec"), namespace)  # the doc's own code
