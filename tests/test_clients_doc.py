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


def test_the_doc_has_snippets():
    assert len(BLOCKS) >= 7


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
