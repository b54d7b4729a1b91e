"""The Dask backend: the same realizations submitted to a ``dask.distributed`` cluster.

Dask is optional (``pip install 'forcetopo[cluster]'``) and imported only here, only when a
scheduler address or a client is given; ``import forcetopo`` never loads it. The library does
not build clusters: the caller passes a :class:`distributed.Client` (the CLI makes one from
``--scheduler tcp://HOST:PORT``).

Workers write the run and measures files themselves, so every worker must see the ensemble
directory at the same path (a shared filesystem). Start workers with ``--nthreads 1`` (one
realization per process; each simulation is single-threaded) and as many processes as cores.
A worker that dies mid-realization is replaced by Dask, which runs the task again elsewhere:
the realization resumes from the checkpoint in its run file. A task Dask gives up on
(``KilledWorker``) counts as a failed attempt and is resubmitted up to the ``retries`` limit.
"""

from __future__ import annotations

import time
import uuid
from typing import TYPE_CHECKING, Any, Callable, Iterable

from ..errors import InputError
from .local import WorkerLost

if TYPE_CHECKING:
    from .task import RealizationResult, RealizationTask

__all__ = ["connect", "DaskBackend"]

#: Seconds to wait for a scheduler before giving up.
CONNECT_TIMEOUT = 10.0


def _client_class():
    try:
        from distributed import Client
    except ImportError:
        raise InputError(
            "--scheduler needs Dask's distributed scheduler, which is not installed: "
            "pip install 'forcetopo[cluster]'"
        ) from None
    return Client


def connect(address: str, *, timeout: float = CONNECT_TIMEOUT) -> Any:
    """A :class:`distributed.Client` connected to the scheduler at ``address``.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT`` (any Dask comm scheme: ``tls://``, ``ucx://``, ...).
    timeout : float
        Seconds to wait for the scheduler [s].

    Raises
    ------
    InputError
        Dask is not installed, the address is malformed, or no scheduler answers there.
    """
    Client = _client_class()
    if "://" not in address or not address.split("://", 1)[1]:
        raise InputError(
            f"--scheduler {address!r} is not a scheduler address; give tcp://HOST:PORT "
            "(printed by `dask scheduler`)"
        )
    _probe(address, timeout)
    try:
        return Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(
            f"cannot reach a Dask scheduler at {address} ({reason}); start one with "
            f"`dask scheduler` and workers with `dask worker {address} --nthreads 1` "
            "(docs/ensemble.md), or check the address"
        ) from None


def _probe(address: str, timeout: float) -> None:
    """Fail at once on a refused TCP connection (Dask itself retries until its timeout)."""
    import socket

    scheme, _, rest = address.partition("://")
    host, sep, port = rest.rpartition(":")
    if scheme != "tcp" or not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise InputError(
            f"cannot reach a Dask scheduler at {address} ({exc.strerror or exc}); start one "
            f"with `dask scheduler` and workers with `dask worker {address} --nthreads 1` "
            "(docs/ensemble.md), or check the address"
        ) from None


def _kill(host: str, pid: int, dask_worker: Any = None) -> bool:
    """Run by a worker's nanny (``Client.run(..., nanny=True)``, which passes the nanny as
    ``dask_worker``): SIGKILL its worker process if that is process ``pid`` on ``host``.
    Returns whether it did.

    The check makes the call safe to send to several nannies (or to one whose worker was
    replaced meanwhile): only the nanny of that very process acts."""
    import os
    import signal
    import socket

    if (dask_worker is None or getattr(dask_worker, "pid", None) != pid
            or socket.gethostname() != host):
        return False
    try:
        os.kill(pid, signal.SIGKILL)
    except OSError:
        return False
    return True


class DaskBackend:
    """Run realizations as tasks on a Dask cluster.

    Parameters
    ----------
    client : distributed.Client
        Connected to the cluster (not closed by this backend unless ``own_client``).
    own_client : bool
        Close ``client`` in :meth:`close`.
    runner : callable, optional
        What a worker runs for each task (a module-level function taking a
        :class:`~.task.RealizationTask`, importable on the workers); default
        :func:`~.task.run_realization`.
    """

    def __init__(self, client: Any, *, own_client: bool = False,
                 runner: Callable[["RealizationTask"], "RealizationResult"] | None = None
                 ) -> None:
        if not (hasattr(client, "submit") and hasattr(client, "scheduler_info")):
            raise InputError(f"client={client!r} is not a dask.distributed Client")
        self.client = client
        self.own_client = own_client
        self.runner = runner
        self._live: dict[Any, "RealizationTask"] = {}

    @property
    def capacity(self) -> int:
        """All realizations are submitted at once: the scheduler places them."""
        return 1 << 30

    def describe(self) -> str:
        try:
            workers = self.client.scheduler_info().get("workers", {})
            threads = sum(int(w.get("nthreads", 1)) for w in workers.values())
            where = f"{len(workers)} workers, {threads} threads"
        except Exception:  # noqa: BLE001 - only for a message
            where = "?"
        return f"Dask scheduler {self.client.scheduler.address} ({where})"

    def submit(self, task: "RealizationTask") -> Any:
        from .task import run_realization

        key = f"forcetopo-r{task.index:04d}-{uuid.uuid4().hex[:12]}"
        future = self.client.submit(self.runner or run_realization, task, key=key, pure=False,
                                    retries=0)
        self._live[future] = task
        return future

    def wait(self, handles: Iterable[Any], timeout: float) -> set[Any]:
        handles = list(handles)
        deadline = time.monotonic() + timeout
        while True:
            done = {h for h in handles if h.done()}
            if done or time.monotonic() >= deadline:
                return done
            time.sleep(0.05)

    def outcome(self, handle: Any) -> "RealizationResult":
        from concurrent.futures import CancelledError

        from distributed import KilledWorker

        try:
            return handle.result()
        except KilledWorker as exc:
            raise WorkerLost(f"Dask gave up on it: {exc}", culprit=True) from None
        except CancelledError:
            raise WorkerLost("its Dask task was cancelled", culprit=False) from None
        finally:
            self._live.pop(handle, None)
            handle.release()

    def end(self, handle: Any, note: str) -> bool:
        """End the (hung) worker process running ``handle``: its nanny, on the same host,
        kills it with SIGKILL (which also ends a stopped process) and starts a new one; the
        task is cancelled, and resubmitted by the coordinator. Without a nanny the task is
        only cancelled: should the process wake up, its heartbeat finds it replaced and it
        stops without writing (:mod:`.heartbeat`). Returns whether the process was ended."""
        from .heartbeat import read_note

        found = read_note(note)
        ended = found is not None and self._kill_worker(handle, found[0], found[1])
        self.client.cancel([handle])
        return ended

    def _kill_worker(self, handle: Any, host: str, pid: int) -> bool:
        """Have the nanny of worker process ``pid`` on ``host`` kill it; returns whether one
        did.

        ``Client.run`` waits for the nannies' answers (a sync function cannot be run without
        waiting), so the process is gone before the task is cancelled and resubmitted: the
        new attempt cannot end up waiting behind the stopped one. The nannies asked are those of
        the workers the scheduler shows processing ``handle``, or all of them if it shows
        none; each acts only on its own process (:func:`_kill`)."""
        try:
            where = [w for w, keys in self.client.processing().items() if handle.key in keys]
            killed = self.client.run(_kill, host, pid, workers=where or None, nanny=True,
                                     on_error="ignore")
        except Exception:  # noqa: BLE001 - best effort: the task is cancelled anyway
            return False
        return any(bool(v) for v in (killed or {}).values())

    def interrupt(self) -> None:
        """Stop the submitted tasks: Dask cannot stop a task running in a worker thread, so
        each running one is asked through its heartbeat (:mod:`.heartbeat`) to checkpoint and
        return (within a few seconds); the others are cancelled (should one start anyway,
        its first beats find the same request)."""
        from .heartbeat import read_note, request_stop

        waiting = []
        for future, task in self._live.items():
            request_stop(task.worker_path, task.token, "stop")
            found = read_note(task.worker_path)
            if found is None or found[2] != task.token:
                waiting.append(future)
        if waiting:
            self.client.cancel(waiting)

    def close(self, *, cancel: bool = False) -> None:
        if cancel and self._live:
            self.client.cancel(list(self._live))
        if self.own_client:
            self.client.close()
