"""Map a per-part function over many items on worker processes, results in input order.

>>> from midsurf_lib.parallel import Failure, map_items
>>> map_items(abs, [-2, 3], jobs=1)
[2, 3]
>>> out = map_items(int, ["7", "x"], jobs=1)
>>> out[0], isinstance(out[1], Failure), out[1].kind
(7, True, 'ValueError')

How it works
    ``jobs`` worker processes are *spawned* (OpenCASCADE, Embree and OpenMP are not
    fork-safe) and each is handed one item at a time over its own pipe, so the parent
    always knows which item a worker holds. An exception raised by the function on one
    item becomes a :class:`Failure` record in that item's place (the other items go
    on); so does a worker that dies on an item (a crash in native code): the item gets a
    ``WorkerDied`` failure and a fresh worker takes the remaining items. ``jobs=1`` runs
    everything in this process, with the same failure records. The pool is made of
    :class:`Worker` processes; one on its own serves calls while this process does
    other work (``midsurf pair`` loads its scorer in one while it reads the part).

Stopping
    Workers ignore SIGINT (Ctrl-C reaches the whole process group; the parent cleans
    up), and a SIGTERM of the parent during the map raises ``SystemExit(143)`` in it
    (with ``jobs=1`` too, so ``finally`` blocks and atomic writers clean up).
    Either way, and on any other exception in the parent, every worker is terminated
    (SIGKILL after a short grace) before the exception propagates. Each worker also asks
    the kernel for SIGKILL when its parent dies (Linux ``PR_SET_PDEATHSIG``; elsewhere a
    watchdog thread polls the parent id), so a SIGKILLed parent leaves no worker behind.

Threads
    Unless the caller's environment says otherwise, each worker gets
    ``OMP_NUM_THREADS`` (and MKL / OpenBLAS) ``= max(1, cores // jobs)``, so ``jobs``
    workers do not oversubscribe the cores, and ``OMP_WAIT_POLICY=PASSIVE`` (idle
    OpenMP threads sleep instead of spinning).
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

__all__ = ["Failure", "Worker", "default_jobs", "map_items"]

#: Environment variables that cap a worker's native thread pools.
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


@dataclass(frozen=True)
class Failure:
    """What one item raised instead of returning (or ``WorkerDied`` when its worker died).

    Attributes
    ----------
    index : int
        Position of the item in the input.
    kind : str
        Exception class name (``MidSurfError``, ``ValueError``, ... or ``WorkerDied``).
    error : str
        The exception's message on one line (for a dead worker, its exit status).
    seconds : float
        Time spent on the item before it failed (not compared by ``==``).
    """

    index: int
    kind: str
    error: str
    seconds: float = field(default=0.0, compare=False)

    def __str__(self) -> str:
        return self.error if self.kind == "MidSurfError" else f"{self.kind}: {self.error}"


def default_jobs() -> int:
    """The cores this process may run on (``os.sched_getaffinity`` where there is one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _call(fn: Callable, item: Any, index: int):
    """``fn(item)`` or the :class:`Failure` it raised (``Exception`` only: Ctrl-C propagates)."""
    t0 = time.perf_counter()
    try:
        return fn(item)
    except Exception as exc:  # noqa: BLE001 - any per-item error is that item's record
        return Failure(index, type(exc).__name__, _one_line(exc), time.perf_counter() - t0)


def map_items(
    fn: Callable[[Any], Any],
    items: Iterable,
    jobs: int | None = None,
    on_result: Callable[[int, Any], None] | None = None,
    initializer: Callable[[], None] | None = None,
    cost: Callable[[Any], float] | None = None,
) -> list:
    """``[fn(item) for item in items]`` on ``jobs`` processes, failures as records.

    Parameters
    ----------
    fn : callable
        A picklable function of one item (a module-level function, or a
        ``functools.partial`` of one); its return value must be picklable.
    items : iterable
        Picklable items.
    jobs : int, optional
        Worker processes (default :func:`default_jobs`); ``1`` (or a single item) runs
        in this process. Never more workers than items.
    on_result : callable, optional
        ``on_result(index, result)`` is called in this process as each item finishes
        (in completion order), e.g. to print a row or move a progress bar.
    initializer : callable, optional
        Run once in each worker (and once here when ``jobs=1``) before its first item.
    cost : callable, optional
        ``cost(item)``, an estimate of an item's work: the pool hands out the costliest
        items first, so a long one does not start last and finish alone (the results are
        still in input order). Ignored with ``jobs=1``.

    Returns
    -------
    list
        One entry per item, in input order: ``fn``'s return value, or a
        :class:`Failure` when it raised an ``Exception`` or its worker died.

    Raises
    ------
    MidSurfError
        ``jobs < 1``.
    KeyboardInterrupt, SystemExit
        Ctrl-C or SIGTERM during the map (the workers are stopped first).
    """
    items = list(items)
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        from midsurf_lib.errors import MidSurfError

        raise MidSurfError(f"jobs must be at least 1, got {jobs}")
    jobs = min(jobs, len(items))
    results: list = [None] * len(items)
    with _sigterm_exits():
        if jobs > 1:
            _Pool(fn, initializer, jobs).run(items, results, on_result, cost)
            return results
        if initializer is not None and items:
            initializer()
        for k, item in enumerate(items):
            results[k] = _call(fn, item, k)
            if on_result is not None:
                on_result(k, results[k])
    return results


class _sigterm_exits:
    """Within the block, SIGTERM raises ``SystemExit(143)`` (main thread only)."""

    def __enter__(self):
        self.previous = None
        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGTERM, _raise_exit)
        return self

    def __exit__(self, *exc):
        if self.previous is not None:
            signal.signal(signal.SIGTERM, self.previous)
        return False


def _raise_exit(signum, frame):
    raise SystemExit(128 + signum)


class Worker:
    """One spawned process that answers ``fn(item)`` for one item at a time.

    :func:`map_items` runs a pool of these; on its own, a worker lets this process go on
    with other work while the worker imports and initialises (``initializer``), e.g.
    loading the scorer while the geometry is read. It starts at construction.

    Parameters
    ----------
    fn, initializer : callable
        As for :func:`map_items` (picklable; ``initializer`` runs in the worker first).
    threads : int, optional
        Native threads of the worker (``OMP_NUM_THREADS`` and friends, unless the
        environment sets them); default all cores.

    Examples
    --------
    >>> with Worker(abs) as w:                       # doctest: +SKIP
    ...     w.call(-3)
    3
    """

    def __init__(self, fn: Callable, initializer: Callable | None = None, threads: int | None = None, _blob: bytes | None = None):
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        _ignore_sigpipe()
        n = str(max(1, threads or default_jobs()))
        env = {k: os.environ.get(k, n) for k in THREAD_VARS}
        env["OMP_WAIT_POLICY"] = os.environ.get("OMP_WAIT_POLICY", "PASSIVE")  # idle threads sleep, see midsurf_lib
        blob = _blob if _blob is not None else pickle.dumps((fn, initializer))
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, blob, os.getpid(), env), daemon=True)
        self.proc.start()
        child.close()
        self.index: int | None = None  # the item it holds, None when idle
        self.t0 = 0.0
        self._stopped = False

    @property
    def pid(self) -> int:
        return self.proc.pid

    def send(self, item, index: int = 0) -> None:
        """Hand the worker one item (it must be idle); when the process is gone, the
        next :meth:`receive` gives the ``WorkerDied`` failure.

        Raises
        ------
        pickle.PicklingError, TypeError, AttributeError
            The item cannot be pickled (nothing was sent).
        """
        self.index, self.t0 = index, time.perf_counter()
        try:
            self.conn.send((index, item))
        except OSError:  # it died before taking the item (a broken pipe): receive reports it
            pass

    def receive(self):
        """Wait for the result of the item held: ``fn``'s value or a :class:`Failure`
        (``WorkerDied`` when the process died on it; the worker is then closed)."""
        k = self.index
        try:
            res = self.conn.recv()[1]
        except (EOFError, OSError):
            self.proc.join(1.0)
            code = self.proc.exitcode
            why = f"signal {-code}" if code is not None and code < 0 else f"exit status {code}"
            res = Failure(k, "WorkerDied", f"the worker process died on this item ({why})", time.perf_counter() - self.t0)
            self.kill()
        self.index = None
        return res

    def call(self, item):
        """:meth:`send` then :meth:`receive`."""
        self.send(item)
        return self.receive()

    def stop(self) -> None:
        """Ask the worker to exit once it is idle (no wait)."""
        if self._stopped or self.conn.closed:
            return
        self._stopped = True
        try:
            self.conn.send(None)
        except OSError:
            pass

    def kill(self, grace: float = 2.0) -> None:
        """Terminate the process (SIGKILL after ``grace`` seconds) and close the pipe."""
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(grace)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(1.0)
        if not self.conn.closed:
            self.conn.close()

    def close(self, timeout: float = 5.0) -> None:
        """Stop the worker politely, then :meth:`kill` it if it is still there after ``timeout``."""
        if not self.conn.closed:
            self.stop()
            self.proc.join(timeout)
            self.kill()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if exc[0] is None:
            self.close()
        else:
            self.kill()
        return False


class _Pool:
    """:class:`Worker` processes, each fed one item at a time (see the module docstring)."""

    def __init__(self, fn, initializer, jobs: int):
        self.blob = pickle.dumps((fn, initializer))
        self.jobs = jobs
        self.threads = max(1, default_jobs() // jobs)
        self.workers: list[Worker] = []

    def _start(self) -> Worker:
        w = Worker(None, threads=self.threads, _blob=self.blob)
        self.workers.append(w)
        return w

    def _feed(self, w: Worker, todo: deque) -> None:
        """Give ``w`` its next item, or tell it to stop when there is none."""
        while todo:
            k, item = todo.popleft()
            try:
                w.send(item, k)
                return
            except (pickle.PicklingError, TypeError, AttributeError) as exc:  # an item that cannot travel
                self._done(k, Failure(k, type(exc).__name__, f"item cannot be sent to a worker: {_one_line(exc)}"))
        w.stop()

    def _done(self, k: int, res) -> None:
        self.results[k] = res
        self.left -= 1
        if self.on_result is not None:
            self.on_result(k, res)

    def run(self, items: list, results: list, on_result, cost=None) -> None:
        from multiprocessing.connection import wait

        self.results, self.on_result, self.left = results, on_result, len(items)
        order = list(enumerate(items))
        if cost is not None:
            order.sort(key=lambda kv: -cost(kv[1]))  # stable: equal costs keep input order
        todo = deque(order)
        try:
            for _ in range(self.jobs):
                self._feed(self._start(), todo)
            while self.left:
                busy = [w for w in self.workers if w.index is not None]
                ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy]))
                for w in busy:
                    if w.conn in ready or w.proc.sentinel in ready:
                        k = w.index
                        self._done(k, w.receive())
                        if not w.conn.closed:
                            self._feed(w, todo)
                        else:  # it died on item k: a fresh worker for the rest
                            self.workers.remove(w)
                            if todo:
                                self._feed(self._start(), todo)
        except BaseException:
            for w in self.workers:
                if w.proc.is_alive():
                    w.proc.terminate()  # all at once, then wait for each
            for w in self.workers:
                w.kill()
            raise
        for w in self.workers:
            w.close()


def _ignore_sigpipe() -> None:
    """Put back Python's SIGPIPE setting (ignored: a write to a closed pipe raises
    ``BrokenPipeError``). gmsh's initialisation resets it to the default, which kills the
    process instead, so a worker that has just exited could take its parent along."""
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "SIGPIPE"):
        signal.signal(signal.SIGPIPE, signal.SIG_IGN)


def _worker_main(conn, blob: bytes, parent_pid: int, env: dict) -> None:
    """A worker: tie its life to the parent's, then answer items until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent_pid)
    os.environ.update(env)  # before fn's module (and torch / OpenMP) is imported below
    from midsurf_lib.errors import one_line_warnings

    one_line_warnings()
    fn, initializer = pickle.loads(blob)
    if initializer is not None:
        initializer()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        k, item = msg
        res = _call(fn, item, k)
        try:
            conn.send((k, res))
        except (pickle.PicklingError, TypeError, AttributeError) as exc:  # a result that cannot travel
            conn.send((k, Failure(k, type(exc).__name__, f"result cannot be sent back: {_one_line(exc)}")))


def _die_with_parent(parent_pid: int) -> None:
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before the request above took effect
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()
