"""The leaderboard's episodes as Ray tasks: the same results, on one machine or a cluster.

``rov-leaderboard --backend ray`` hands each task of :mod:`rov_gym.eval.runner` (one
episode, or with ``--batched`` all the seeds of one agent and scenario) to a Ray task.
Without ``--address`` a local Ray starts with ``--workers`` CPUs and is shut down at the
end; ``--address auto`` or ``ray://HOST:PORT`` joins a running cluster.

- **Identical results.** An episode is a pure function of (agent, scenario, seed), every
  task runs PyTorch on one thread, and the outcomes are put back in task order, so the
  JSON equals the local run's, timing columns aside.
- **Agents travel as data.** An agent directory is read on the driver into bytes (its
  few JSON and safetensors files), put once into Ray's object store, and written into a
  temporary folder on the worker, where :func:`rov_gym.train.agent_io.load_agent` reads
  it: workers need no shared file system, and nothing is unpickled from the agent (Ray
  pickles only the project's own task objects and the bytes).
- **Faults.** A worker that dies (a killed process, a lost node) has its task retried,
  :data:`MAX_RETRIES` times (``max_retries`` set explicitly); an exception inside an
  episode is not a fault: it is reported as the episode's failure, as locally.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from rov_gym.ray_backend import ray_session, require_ray

__all__ = ["MAX_RETRIES", "execute_on_ray", "pack_agent", "require_ray", "unpack_agent"]

#: Retries of a task whose worker died.
MAX_RETRIES = 3
_AGENT_FILES = ("metadata.json", "normalization.json", "model.safetensors", "model.pt",
                "wrappers.json")  # fmt: skip


def pack_agent(path: str) -> dict[str, bytes]:
    """The files of an agent directory as bytes, by name (only the agent's own files)."""
    from rov_gym.train.agent_checks import MAX_JSON_BYTES, MAX_MODEL_BYTES, regular_file

    out = {}
    for name in _AGENT_FILES:
        f = Path(path) / name
        cap = MAX_JSON_BYTES if name.endswith(".json") else MAX_MODEL_BYTES
        if regular_file(f, cap, required=False) is not None:  # no links, size-capped
            out[name] = f.read_bytes()
    return out


_UNPACKED: dict[str, str] = {}  # digest of the packed files -> folder on this worker
#: Unpacked agents live in ``<tmp>/rov-gym-agent-<pid>-<random>``: removed when the worker
#: exits, and by the next worker on this machine if it was killed.
_UNPACK_PREFIX = "rov-gym-agent-"


def _remove_unpacked() -> None:
    for folder in _UNPACKED.values():
        shutil.rmtree(folder, ignore_errors=True)
    _UNPACKED.clear()


def _remove_stale_unpacked() -> None:
    from rov_gym.outputs import pid_alive

    for p in Path(tempfile.gettempdir()).glob(f"{_UNPACK_PREFIX}*-*"):
        pid = p.name[len(_UNPACK_PREFIX) :].partition("-")[0]
        if pid.isdigit() and not pid_alive(int(pid)):
            shutil.rmtree(p, ignore_errors=True)


def _digest(files: dict[str, bytes]) -> str:
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + len(files[name]).to_bytes(8, "little") + files[name])
    return h.hexdigest()


def unpack_agent(path: str, files: dict[str, bytes]) -> str:
    """Write ``files`` into a temporary folder on this worker (once per content); return it.

    The folder is keyed by the files' digest, not by ``path``: a worker that outlives one
    leaderboard (a Ray session used for several) never scores the agent it unpacked for
    an earlier run whose directory has since been rewritten at the same path.
    """
    key = _digest(files)
    if key not in _UNPACKED:
        for name in files:
            if name not in _AGENT_FILES:  # only the agent format's own files
                raise ValueError(f"unexpected file {name!r} in a packed agent")
        if not _UNPACKED:  # first agent of this worker: the folders of dead workers go
            _remove_stale_unpacked()
            atexit.register(_remove_unpacked)
        folder = Path(tempfile.mkdtemp(prefix=f"{_UNPACK_PREFIX}{os.getpid()}-"))
        for name, data in files.items():
            (folder / name).write_bytes(data)
        _UNPACKED[key] = str(folder)
    return _UNPACKED[key]


def _run_remote(task: Any, files: dict[str, bytes] | None) -> list:
    from rov_gym.eval.tasks import run_task

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    original = task.spec.path
    if files is not None and task.spec.kind == "dir":
        task = replace(task, spec=replace(task.spec, path=unpack_agent(original, files)))
    outcomes = run_task(task)
    for o in outcomes:
        o.run = original or o.run  # the driver's name for the run, as locally
    return outcomes


def execute_on_ray(
    tasks: Sequence[Any], *, workers: int = 1, address: str | None = None, progress: bool = True
) -> list:
    """Run the leaderboard's tasks as Ray tasks; the outcomes in task order."""
    from rov_gym.eval.tasks import order_outcomes, progress_bar

    with ray_session(workers, address) as ray:
        remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(
            _run_remote
        )
        packed: dict[str, Any] = {}
        refs = []
        for t in tasks:
            files = None
            if t.spec.kind == "dir":
                if t.spec.path not in packed:
                    packed[t.spec.path] = ray.put(pack_agent(t.spec.path))
                files = packed[t.spec.path]
            refs.append(remote.remote(t, files))
        bar = progress_bar(sum(len(t.seeds) for t in tasks), progress)
        results: list = []
        task_of = {ref: t for ref, t in zip(refs, tasks)}
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                try:
                    outs = ray.get(done[0])
                except ray.exceptions.RayError as e:
                    # the task's worker died MAX_RETRIES + 1 times (or its node was lost for
                    # good): its episodes fail, the rest of the leaderboard is still scored
                    outs = _failed(task_of[done[0]], e)
                results.extend(outs)
                bar.update(len(outs))
        finally:
            bar.close()
        return order_outcomes(tasks, results)


def _failed(task: Any, error: BaseException) -> list:
    """The outcomes of a task that Ray could not run, each with the error."""
    from rov_gym.eval.tasks import EpisodeOutcome

    first = str(error).strip().splitlines()[0] if str(error).strip() else ""
    text = f"{type(error).__name__} after {MAX_RETRIES} retries: {first}"
    run = task.spec.path or task.spec.name
    return [EpisodeOutcome(task.agent, run, task.scenario.name, s, error=text) for s in task.seeds]
