"""The default backend: a pool of local worker processes, one realization per process at a time.

Processes are started with the ``spawn`` method (a fresh interpreter: forking a process that
has Numba's threading layer or h5py loaded is fragile), each in its own process group so that
a terminal's Ctrl-C reaches only the coordinator, which forwards exactly one SIGINT (a second
one would abort the simulations' checkpointing). Each simulation is single-threaded.

A process that dies (killed, out of memory) breaks a :class:`~concurrent.futures.ProcessPoolExecutor`
as a whole: the pool terminates the others (SIGTERM, after which each writes a checkpoint and
exits) and fails every running future with ``BrokenProcessPool``. :class:`LocalPool` then
starts a new pool, and every realization that was running resumes from its checkpoint; only
the realization whose process died (found from the pid it noted and that process's exit
status) is charged an attempt: not one that had not started yet, nor one whose process the
teardown had to kill because it did not exit in time.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING, Iterable

if TYPE_CHECKING:
    from .task import RealizationResult, RealizationTask

__all__ = ["WorkerLost", "LocalPool", "usable_cores", "pool_initializer"]


class WorkerLost(Exception):
    """The process running a realization died; ``culprit`` if it was that realization's own
    process that died (rather than one torn down with a broken pool)."""

    def __init__(self, message: str, *, culprit: bool = True) -> None:
        super().__init__(message)
        self.culprit = culprit


def usable_cores() -> int:
    """Cores this process may run on (``os.sched_getaffinity``; ``os.cpu_count`` elsewhere)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


def pool_initializer() -> None:
    """Set up a pool process (runs before any task, before NumPy or Numba are imported):
    one BLAS/OpenMP/Numba thread, its own process group, default signal handlers."""
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                 "NUMBA_NUM_THREADS"):
        os.environ[name] = "1"
    try:
        os.setpgid(0, 0)
    except OSError:  # pragma: no cover
        pass
    from .._signals import defer_signals

    # the coordinator's forwarded SIGINT: a running simulation checkpoints and stops (its own
    # handler), one that is about to start stops at once, an idle process stays quiet
    defer_signals(("SIGINT",))
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # the pool's teardown: idle processes exit
    _exit_with_the_coordinator()


#: Seconds between looks, after the coordinator died, at whether the running realization has
#: written its checkpoint and returned.
ORPHAN_POLL = 0.1


def _exit_with_the_coordinator() -> None:
    """Start a daemon thread that ends this pool process when the coordinator dies.

    The process is in its own process group and holds the pool's queues itself, so a
    coordinator killed with SIGKILL (or OOM) would leave it behind: finishing its realization
    and then waiting forever. Instead: on the coordinator's death the thread sends this
    process a SIGTERM (a running simulation checkpoints and stops, as on ``kill``; an idle
    process exits), waits until the running realization has returned, and exits.
    """
    import multiprocessing
    import threading

    parent = multiprocessing.parent_process()
    if parent is None or getattr(parent, "sentinel", None) is None:
        return

    def watch() -> None:
        import time

        parent.join()
        from .task import realization_running

        os.kill(os.getpid(), signal.SIGTERM)
        while realization_running():
            time.sleep(ORPHAN_POLL)
        os._exit(128 + signal.SIGTERM)

    threading.Thread(target=watch, name="forcetopo-orphan-watch", daemon=True).start()


#: Exit statuses of pool processes that were torn down (not the cause of a broken pool):
#: SIGTERM by the pool, or the exit after a SIGTERM checkpoint.
_TORN_DOWN = {-signal.SIGTERM, 128 + signal.SIGTERM}


#: Seconds the processes of a broken pool get to checkpoint and exit before SIGKILL.
TEARDOWN_SECONDS = 60.0


def _signal_alive(proc, signum: int) -> bool:
    """Send ``signum`` to pool process ``proc`` if it is still running; whether it was sent."""
    if getattr(proc, "exitcode", 0) is not None or proc.pid is None:
        return False
    try:
        os.kill(proc.pid, signum)
    except OSError:
        return False
    return True


def _launch_all_at_once(executor: ProcessPoolExecutor) -> None:
    """Make ``executor`` start all its processes before its manager thread first waits.

    With the ``spawn`` method (Python 3.10–3.13) the executor starts a process per submit
    *after* waking its manager thread, which may then wait on the sentinels of the processes
    started so far only: the death of the last one started goes unseen until some other
    event wakes it (measured: a SIGKILLed second process unseen for 20 s, its realization and
    the other one's left waiting). Starting every process at once, as the executor does for
    ``fork``, makes every death seen at once. The switch is a private attribute; an executor
    without it is left as it is.
    """
    if hasattr(executor, "_safe_to_dynamically_spawn_children"):
        executor._safe_to_dynamically_spawn_children = False


class LocalPool:
    """Run realizations in ``workers`` local processes.

    Parameters
    ----------
    workers : int
        Number of processes (default elsewhere: :func:`usable_cores`).
    runner : callable, optional
        What a process runs for each task (a module-level function taking a
        :class:`~.task.RealizationTask`); default :func:`~.task.run_realization`.
    """

    def __init__(self, workers: int, *, runner=None) -> None:
        self.workers = int(workers)
        self.runner = runner
        self._executor: ProcessPoolExecutor | None = None
        self._processes: dict[int, object] = {}
        self._tasks: dict[Future, tuple["RealizationTask", ProcessPoolExecutor]] = {}
        self._members: dict[ProcessPoolExecutor, set[int]] = {}  # the pids each started
        self._notes: dict[ProcessPoolExecutor, list[str]] = {}  # the notes of its tasks
        self._ended: set[int] = set()  # pids killed by a teardown that waited in vain
        self._culprits: set[int] = set()  # pids found to have broken their pool

    @property
    def capacity(self) -> int:
        """Realizations to keep in flight (one per process: all of them are running)."""
        return self.workers

    def describe(self) -> str:
        return f"{self.workers} local process" + ("" if self.workers == 1 else "es")

    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            import multiprocessing

            self._executor = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                initializer=pool_initializer,
            )
            _launch_all_at_once(self._executor)
        return self._executor

    def submit(self, task: "RealizationTask") -> Future:
        """Start ``task`` (it waits if every process is busy)."""
        from .task import run_realization

        task = dataclasses.replace(task, in_pool=True)
        runner = self.runner or run_realization
        pool = self._pool()
        try:
            future = pool.submit(runner, task)
        except BrokenProcessPool:  # broke since the last submit; its futures report it
            self._discard_pool(pool)
            pool = self._pool()
            future = pool.submit(runner, task)
        self._tasks[future] = (task, pool)
        started = getattr(pool, "_processes", None) or {}
        self._processes.update(started)
        self._members.setdefault(pool, set()).update(started)
        self._notes.setdefault(pool, []).append(task.worker_path)
        return future

    def wait(self, handles: Iterable[Future], timeout: float) -> set[Future]:
        """The handles that finished within ``timeout`` seconds."""
        handles = list(handles)
        if not handles:
            return set()
        return set(wait_futures(handles, timeout=timeout, return_when=FIRST_COMPLETED).done)

    def outcome(self, handle: Future) -> "RealizationResult":
        """The result of a finished handle, or :class:`WorkerLost` if its process died."""
        task, pool = self._tasks.pop(handle)
        try:
            return handle.result()
        except BrokenProcessPool:
            self._discard_pool(pool)
            raise self._lost(task, pool) from None

    def _exit_status(self, pid: int) -> int | None:
        """Exit status of pool process ``pid`` (None if unknown or still running)."""
        proc = self._processes.get(pid)
        if proc is None:
            return None
        proc.join(timeout=5)
        return proc.exitcode

    def _torn_down(self, pid: int | None, code: int) -> bool:
        """Whether pool process ``pid`` ended with status ``code`` because the pool was torn
        down: the pool's SIGTERM, its checkpoint-and-exit, or this pool's own SIGKILL after
        :data:`TEARDOWN_SECONDS` (a process still busy, e.g. compiling, when the pool broke)."""
        return code in _TORN_DOWN or (code == -signal.SIGKILL and pid in self._ended)

    def _broke(self, pid: int) -> bool:
        """Whether pool process ``pid`` died of a cause of its own (it broke its pool)."""
        if pid in self._culprits:
            return True
        code = self._exit_status(pid)
        return code is not None and code != 0 and not self._torn_down(pid, code)

    def _noted_pid(self, note: str) -> int | None:
        """The pid a worker note names (None if there is no readable note)."""
        try:
            return int(Path(note).read_text().split()[1])
        except (OSError, ValueError, IndexError):
            return None

    def _lost(self, task: "RealizationTask", pool: ProcessPoolExecutor) -> WorkerLost:
        """Why ``task`` was lost with its broken ``pool``, and whether it is the culprit.

        Its own process is found from the pid its worker note names; that process is the
        culprit unless it was torn down (:meth:`_torn_down`). A task without a note (not
        started yet) is charged only if no other task of the pool is known to have broken
        it: a process of the pool, named in another task's note, that died of a cause of
        its own.
        """
        noted = Path(task.worker_path).exists()
        pid = self._noted_pid(task.worker_path)
        code = self._exit_status(pid) if pid is not None else None
        members = self._members.get(pool, set())
        if code is not None:
            culprit = not self._torn_down(pid, code)
            if culprit:
                self._culprits.add(pid)
        else:
            others = {self._noted_pid(note) for note in self._notes.get(pool, ())
                      if note != task.worker_path}
            culprit = not any(self._broke(p) for p in others if p in members)
        if code is not None:
            why = f"its worker process died (exit status {code})"
        elif not noted:
            why = ("a worker process died before starting it (in a script that calls "
                   "run_ensemble, guard the top level with `if __name__ == \"__main__\":`)")
        else:
            why = "a worker process died"
        return WorkerLost(f"realization {task.index}: {why}", culprit=culprit)

    def _discard_pool(self, pool: ProcessPoolExecutor) -> None:
        """Shut a broken pool down; the next submit starts a new one.

        The executor tears a broken pool down with SIGTERM and then waits for every process;
        a stopped process (SIGSTOP, a debugger) would hold that signal, and the coordinator
        with it, for ever. So each process still there is continued (SIGCONT: it then
        checkpoints on its SIGTERM and exits), and one that has not exited within
        :data:`TEARDOWN_SECONDS` is killed (SIGKILL; its realization resumes from its last
        checkpoint).
        """
        processes = list((getattr(pool, "_processes", None) or {}).values())
        for proc in processes:
            _signal_alive(proc, signal.SIGCONT)
        pool.shutdown(wait=False, cancel_futures=True)
        deadline = time.monotonic() + TEARDOWN_SECONDS
        for proc in processes:
            proc.join(timeout=max(0.0, deadline - time.monotonic()))
            if _signal_alive(proc, signal.SIGKILL):
                self._ended.add(proc.pid)
                proc.join(timeout=5)
        if self._executor is pool:
            self._executor = None

    def end(self, handle: Future, note: str) -> bool:
        """End the (hung) process running ``handle``: SIGKILL, which also ends a stopped
        process. The pool breaks; its other processes checkpoint and the realizations are
        resubmitted (:meth:`outcome`). Returns whether the process was ended."""
        from .heartbeat import read_note

        found = read_note(note)
        if found is None or found[1] not in self._processes:
            return False
        try:
            os.kill(found[1], signal.SIGKILL)
        except OSError:
            return False
        return True

    def interrupt(self) -> None:
        """Forward one SIGINT to every pool process: each checkpoints and stops."""
        for pid, proc in list(self._processes.items()):
            if getattr(proc, "exitcode", 0) is None:
                try:
                    os.kill(pid, signal.SIGINT)
                except OSError:
                    pass

    def close(self, *, cancel: bool = False) -> None:
        """Shut the pool down (wait for its processes to exit)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=cancel)
            self._executor = None
        self._processes.clear()
        self._members.clear()
        self._ended.clear()
        self._notes.clear()
        self._culprits.clear()
