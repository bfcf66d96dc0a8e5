"""Helpers of the tests that try hostile values: a child Python under a memory limit.

Parameters whose failure would be to eat the machine's memory (substeps, episode lengths,
the batched env's num_envs, n_envs, buffer_size, episode counts) are tried in a child
process under an address-space limit (``RLIMIT_AS`` = 2 GiB), so that a regression fails
the test instead of taking the machine down; one child tries all of a group.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

#: The address-space limit of the children that try memory-heavy values.
AS_LIMIT = 2 << 30


def limited_python(code: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run ``python -c code`` in ``cwd`` with an address space of :data:`AS_LIMIT` bytes."""
    preamble = (
        f"import resource\nresource.setrlimit(resource.RLIMIT_AS, ({AS_LIMIT}, {AS_LIMIT}))\n"
    )
    return subprocess.run([sys.executable, "-c", preamble + textwrap.dedent(code)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, check=False)  # fmt: skip


def child_json(proc: subprocess.CompletedProcess) -> dict:
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def temporaries(parent: Path, name: str) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}.tmp-"))
