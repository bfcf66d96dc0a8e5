"""Worker processes for leaderboard tasks: a worker that dies is reported, never waited for.

:func:`run_in_workers` runs :class:`~rov_gym.eval.tasks.Task` objects in ``n`` spawned
processes, one task at a time per process, each talking to the leaderboard through its
own pipe. The leaderboard waits on the pipes and on the processes themselves, so a worker
that dies (an agent calling ``os._exit``, a segfault in native code, an out-of-memory
kill) is seen at once: the episodes of the task it held fail with a one-line reason
naming the agent and the way it died, a fresh worker takes its place, and the other
tasks are scored. An agent that calls ``sys.exit`` or raises ``KeyboardInterrupt``
inside a worker only fails its own episodes (a worker ignores SIGINT: Ctrl-C is the
leaderboard's, which ends the workers).

Signals: while workers run, SIGTERM raises :class:`Terminated` (a ``KeyboardInterrupt``)
in the leaderboard (:func:`sigterm_raises`), so that the same clean-up as for Ctrl-C runs:
every worker is ended (terminate, then kill) and temporary folders are removed. On
Linux each worker also asks the kernel to end it when the leaderboard dies
(``PR_SET_PDEATHSIG``), so that even a SIGKILL leaves no worker behind.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from multiprocessing.connection import wait
from typing import Any

#: Seconds a worker gets to exit after being told to (then it is killed).
JOIN_S = 5.0


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised as an interrupt so that every ``except KeyboardInterrupt`` clean-up
    (workers ended, temporary folders removed, nothing written) runs for it too."""


class SignalState:
    """What :func:`sigterm_raises` saw: ``fired`` once SIGTERM arrived."""

    fired: bool = False


@contextmanager
def sigterm_raises() -> Iterator[SignalState]:
    """Within the block, SIGTERM raises :class:`Terminated` (in the main thread only;
    elsewhere the block runs unchanged). The previous handler is restored after; an
    enclosing block's handler is kept (the signal is raised once)."""
    state = SignalState()
    if threading.current_thread() is not threading.main_thread():
        yield state
        return
    if getattr(signal.getsignal(signal.SIGTERM), "raises_terminated", False):
        yield state  # an enclosing block handles it
        return

    def handler(signum: int, frame: Any) -> None:
        state.fired = True
        raise Terminated(f"signal {signal.Signals(signum).name}")

    handler.raises_terminated = True  # type: ignore[attr-defined]

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield state
    finally:
        signal.signal(signal.SIGTERM, previous)


def death_reason(exitcode: int | None) -> str:
    """How a worker process ended, in words (``exitcode`` as multiprocessing gives it)."""
    if exitcode is None:
        return "it stopped answering"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        what = {"SIGSEGV": "a crash in native code", "SIGKILL": "killed, e.g. out of memory",
                "SIGABRT": "aborted"}.get(name)  # fmt: skip
        return f"killed by {name}" + (f": {what}" if what else "")
    return f"it exited with status {exitcode} (os._exit or a crash)"


def failed_outcomes(task: Any, reason: str) -> list:
    """Every episode of ``task`` failed with ``reason`` (one line)."""
    from rov_gym.eval.tasks import EpisodeOutcome, short_error

    run = task.spec.path or task.spec.name
    return [
        EpisodeOutcome(task.agent, run, task.scenario.name, s, error=short_error(reason))
        for s in task.seeds
    ]


def _die_with_parent(parent: int) -> None:
    """Ask Linux to send SIGTERM to this process when its parent dies; exit if it has."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        os._exit(1)


def _worker_main(conn: Any, parent: int) -> None:
    """A worker: run the tasks received on ``conn`` until ``None`` (or the pipe closes)."""
    from rov_gym.eval import tasks as tasks_mod
    from rov_gym.eval.specs import single_thread

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the leaderboard's to handle
    _die_with_parent(parent)
    tasks_mod.AGENT_INTERRUPTS_FAIL = True  # no Ctrl-C reaches here: an agent raised it
    single_thread()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        index, task = msg
        try:
            outs = tasks_mod.run_task(task)
        except BaseException as e:  # noqa: BLE001 - the worker must answer, whatever ran
            outs = failed_outcomes(task, f"{type(e).__name__}: {e}")
        try:
            conn.send((index, outs))
        except (EOFError, OSError):
            return
        except Exception as e:  # an outcome that cannot be pickled
            conn.send((index, failed_outcomes(task, f"its results could not be sent: {e}")))


class _Worker:
    def __init__(self, ctx: Any) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(child, os.getpid()), daemon=True)
        self.process.start()
        child.close()
        self.task: tuple[int, Any] | None = None

    def end(self, wait_s: float = JOIN_S) -> None:
        """Tell the worker to stop; terminate it, then kill it, if it does not."""
        p = self.process
        if p.is_alive() and self.task is None:
            try:
                self.conn.send(None)
            except (OSError, ValueError):
                pass
            p.join(wait_s)
        if p.is_alive():
            p.terminate()
            p.join(wait_s)
        if p.is_alive():
            p.kill()
            p.join(wait_s)
        self.conn.close()


def run_in_workers(tasks: Sequence[Any], n: int, done: Callable[[list], None]) -> list:
    """Run ``tasks`` in ``n`` spawned worker processes; their outcomes, in any order.

    ``done(outcomes)`` is called as each task finishes. A task whose worker died is
    reported through its outcomes (:func:`failed_outcomes`); SIGTERM and Ctrl-C end every
    worker before they propagate."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    pending = deque(enumerate(tasks))
    results: list = []
    workers: list[_Worker] = []
    with sigterm_raises():
        try:
            workers = [_Worker(ctx) for _ in range(min(n, len(pending)))]
            while pending or any(w.task is not None for w in workers):
                for w in workers:
                    if w.task is None and pending:
                        w.task = pending.popleft()
                        w.conn.send(w.task)
                busy = [w for w in workers if w.task is not None]
                ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
                for w in busy:
                    if w.conn not in ready and w.process.sentinel not in ready:
                        continue
                    outs = _receive(w)
                    if outs is None:  # died: its task fails, a fresh worker replaces it
                        outs = failed_outcomes(
                            w.task[1],
                            f"WorkerDied: the worker process running agent {w.task[1].agent!r} "
                            f"on {w.task[1].scenario.name} died ({death_reason(_exitcode(w))}); "
                            "the other agents are scored",
                        )
                        w.task = None
                        w.end(0.1)
                        workers[workers.index(w)] = _Worker(ctx) if pending else w
                    else:
                        w.task = None
                    results.extend(outs)
                    done(outs)
        finally:
            for w in workers:
                w.end(JOIN_S if not w.task else 0.5)
    return results


def _receive(w: _Worker) -> list | None:
    """The outcomes a worker sent, or None if it died without sending them."""
    try:
        if w.conn.poll():
            index, outs = w.conn.recv()
            return outs
    except (EOFError, OSError):
        return None
    return None


def _exitcode(w: _Worker) -> int | None:
    w.process.join(1.0)
    return w.process.exitcode
