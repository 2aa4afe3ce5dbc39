"""Where independent runs execute: a pool of ``spawn`` worker processes, or a Ray cluster.

Both backends take a top-level (importable) function and a list of picklable payloads and
yield ``(index, result, failure)`` as runs complete, in completion order: ``failure`` is
``None`` for a run that returned, else the reason it did not (the function raised, its
worker process died — killed, or out of memory — or it ran past ``run_timeout``). A failed
run never takes another one down with it, and the caller decides what a failure means.

The process backend keeps one worker per slot and knows which payload each one holds, so a
worker that dies is attributed to its own run and replaced (a ``ProcessPoolExecutor``
breaks as a whole when one worker is killed, and cannot time out a single task). Workers
ignore SIGINT: Ctrl-C reaches the driver only, which stops them.

On Ray the same holds with one actor per slot (an actor is a worker process that keeps
its imports between runs). Ray is imported only by :class:`RayBackend`. Without an address
it starts a light local instance (no dashboard, workers' output not forwarded, its own
temporary directory) and shuts it down again; an instance already initialised in this
process is used as it is.
"""

from __future__ import annotations

import importlib
import logging
import multiprocessing as mp
import os
import shutil
import signal
import socket
import sys
import tempfile
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

#: Names of the backends, as the CLI's ``--backend`` takes them.
BACKENDS = ("process", "ray")
#: How long a plain ``HOST:PORT`` address may take to accept a TCP connection (s).
ADDRESS_PROBE_TIMEOUT = 3.0
#: Object store of a local Ray instance (bytes): runs return small summaries, and arrays
#: only with ``--npz``, which Ray spills to disk beyond this.
LOCAL_RAY_OBJECT_STORE = 256 * 2**20

Outcome = tuple[int, Any, str | None]


class BackendError(Exception):
    """A backend cannot be used: ``flag`` names the CLI flag at fault."""

    def __init__(self, flag: str, message: str) -> None:
        super().__init__(message)
        self.flag = flag


def describe_exception(exc: BaseException) -> str:
    """``"TypeName: message"`` (just the type name when the message is empty)."""
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def describe_exit(exitcode: int | None) -> str:
    """Why a worker process ended, from its exit code (negative = killed by a signal)."""
    if exitcode is None:
        return "worker process vanished"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        hint = " (out of memory, or killed from outside)" if -exitcode == signal.SIGKILL else ""
        return f"worker process killed by {name}{hint}"
    return f"worker process exited with status {exitcode}"


# ----------------------------------------------------------------------------- processes

def preload_modules(fn: Callable[[Any], Any]) -> tuple[str, ...]:
    """What a worker imports before it reports ready: ``fn``'s module and the modules
    ``fn.worker_imports`` names (what ``fn`` imports on its first call), so that neither is
    timed as part of a run and both happen while the driver still validates."""
    module = getattr(fn, "__module__", None)
    return tuple(m for m in (module, *getattr(fn, "worker_imports", ())) if m)


def _import_all(preload: str | Sequence[str] | None) -> None:
    for name in [preload] if isinstance(preload, str) else (preload or ()):
        importlib.import_module(name)


def _exit_now(conn: Connection) -> None:
    """End the worker without the interpreter's teardown: with the loop's modules loaded
    (numba, MuJoCo, Rerun) it takes 0.5-1 s, which the driver's :meth:`close` would wait
    for. A worker keeps nothing to flush but its standard streams (results go through
    ``conn``, the driver writes every file)."""
    conn.close()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(0)


def _worker_main(conn: Connection, preload: str | Sequence[str] | None) -> None:
    """Body of a worker process: import ``preload`` (:func:`preload_modules`), then run
    ``(fn, payload)`` from ``conn`` until it sends ``None``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver handles Ctrl-C
    _import_all(preload)
    conn.send(("ready", None))
    while True:
        try:
            message = conn.recv()
        except EOFError:  # the driver is gone
            _exit_now(conn)
        if message is None:
            _exit_now(conn)
        fn, payload = message
        try:
            result = fn(payload)
        except BaseException as exc:  # noqa: BLE001 - a run's failure is data, not a crash
            conn.send(("error", describe_exception(exc)))
        else:
            conn.send(("ok", result))


@dataclass
class _Worker:
    process: Any
    conn: Connection
    ready: bool = False
    job: int | None = None
    started: float = 0.0


@dataclass
class ProcessBackend:
    """``workers`` spawn processes on this machine, each running one payload at a time.

    The workers are started on demand and kept (with their imports) from one :meth:`run`
    to the next until :meth:`close`. ``run_timeout`` (s, wall clock, counted from the
    moment the worker takes the run; a fresh worker's imports are not counted) kills the
    worker of a run that takes longer.
    """

    workers: int = 1
    run_timeout: float | None = None
    name: str = field(default="process", init=False)
    _pool: list[_Worker] = field(default_factory=list, init=False, repr=False)

    def prestart(self, fn: Callable[[Any], Any], count: int) -> None:
        """Start up to ``count`` (at most :attr:`workers`) workers for ``fn`` now, so that
        their start-up (a fresh interpreter importing the loop: 1-3 s) overlaps the
        driver's own work before :meth:`run`; :meth:`run` takes them as they are."""
        while len(self._pool) < max(1, min(self.workers, count)):
            self._start(preload_modules(fn))

    def _start(self, preload: str | Sequence[str] | None) -> _Worker:
        ctx = mp.get_context("spawn")
        mine, theirs = ctx.Pipe(duplex=True)
        proc = ctx.Process(target=_worker_main, args=(theirs, preload), daemon=True)
        proc.start()
        theirs.close()
        worker = _Worker(proc, mine)
        self._pool.append(worker)
        return worker

    def _retire(self, w: _Worker) -> None:
        self._pool.remove(w)
        if w.process.is_alive():
            w.process.kill()
        w.process.join()
        w.conn.close()

    def run(self, fn: Callable[[Any], Any], payloads: Sequence[Any]) -> Iterator[Outcome]:
        """Yield ``(index, result, failure)`` for every payload, in completion order.

        Closing the iterator early (e.g. on Ctrl-C) kills the workers of unfinished runs.
        """
        todo = deque(range(len(payloads)))
        pool = self._pool
        n_slots = max(1, min(self.workers, len(payloads)))

        def give(w: _Worker) -> None:
            w.job = todo.popleft()
            w.started = time.monotonic()
            try:
                w.conn.send((fn, payloads[w.job]))
            except OSError:  # it died since: the next wait() sees it, its run is failed
                pass

        def hand_out() -> None:
            for w in pool:  # hand out work to idle, ready workers
                if w.ready and w.job is None and todo:
                    give(w)

        try:
            while todo or any(w.job is not None for w in pool):
                while len(pool) < n_slots and len(pool) < len(todo) + sum(
                        w.job is not None for w in pool):
                    self._start(preload_modules(fn))
                hand_out()
                timeout = None
                if self.run_timeout is not None:
                    deadlines = [w.started + self.run_timeout for w in pool if w.job is not None]
                    if deadlines:
                        timeout = max(0.0, min(deadlines) - time.monotonic())
                ready = set(wait([w.conn for w in pool] + [w.process.sentinel for w in pool],
                                 timeout))
                for w in list(pool):
                    if w.conn in ready:
                        try:
                            kind, value = w.conn.recv()
                        except (EOFError, OSError):
                            kind, value = "died", None
                        if kind == "ready":
                            w.ready = True
                            continue
                        if kind in ("ok", "error"):
                            job, w.job = w.job, None
                            if todo:  # its next run first: the caller's handling of
                                give(w)  # this result (a JSON file, the bar) overlaps it
                            if job is not None:
                                yield (job, value, None) if kind == "ok" else (job, None, value)
                            continue
                    if w.process.sentinel in ready or not w.process.is_alive():
                        w.process.join()
                        job = w.job
                        reason = describe_exit(w.process.exitcode)
                        self._retire(w)
                        if job is not None:
                            yield job, None, reason
                        elif not w.ready and todo:  # died starting: do not loop forever
                            yield todo.popleft(), None, f"{reason} while starting"
                        continue
                    if (self.run_timeout is not None and w.job is not None
                            and time.monotonic() - w.started > self.run_timeout):
                        job = w.job
                        self._retire(w)
                        yield job, None, (f"exceeded --run-timeout {self.run_timeout:g} s "
                                          "(worker process killed)")
        finally:
            for w in [w for w in pool if w.job is not None]:  # runs nobody will collect
                self._retire(w)

    def close(self) -> None:
        """Stop every worker: idle ones are asked to exit, the others killed (a worker
        still starting, e.g. one :meth:`prestart` began before the input was refused, is
        not waited for)."""
        asked = []
        for w in self._pool:
            if w.ready and w.job is None:
                try:
                    w.conn.send(None)
                    asked.append(w)
                except OSError:
                    pass
        for w in list(self._pool):
            if w in asked:
                w.process.join(timeout=5)
            self._retire(w)


# ----------------------------------------------------------------------------- Ray

def _probe_address(address: str) -> None:
    """Fail fast on a ``HOST:PORT`` (or ``ray://HOST:PORT``) nobody listens on."""
    bare = address.removeprefix("ray://")
    host, sep, port = bare.rpartition(":")
    if not sep or not port.isdigit():
        if address != "auto":
            raise BackendError("--address", f"expected HOST:PORT, ray://HOST:PORT or auto, "
                                            f"got {address!r}")
        return
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)),
                                      timeout=ADDRESS_PROBE_TIMEOUT):
            pass
    except OSError as exc:
        raise BackendError("--address", f"cannot reach a Ray cluster at {address}: "
                                        f"{exc.strerror or exc}") from None


def import_ray() -> Any:
    """The ``ray`` module, or :class:`BackendError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise BackendError("--backend", "the ray backend needs Ray, which is not installed; "
                                        "install it with: pip install 'auv-mj[ray]'") from None
    return ray


class RunActor:
    """A Ray actor holding one worker process: imports paid once, one run at a time."""

    def __init__(self, preload: str | Sequence[str] | None = None) -> None:
        _import_all(preload)  # :func:`preload_modules`, so that its imports are not timed

    def ready(self) -> bool:
        return True

    def run(self, fn: Callable[[Any], Any], payload: Any) -> Any:
        return fn(payload)


@dataclass
class _Actor:
    handle: Any
    ref: Any = None
    """The call in flight: ``ready`` while starting, then ``run``."""
    ready: bool = False
    job: int | None = None
    started: float = 0.0


@dataclass
class RayBackend:
    """Runs on Ray actors, one CPU each, one run at a time, never retried (a failure is
    reported, not hidden); an actor that dies or times out is replaced, the others are
    kept from one :meth:`run` to the next until :meth:`close`.

    ``address`` joins an existing cluster (one actor per CPU of it); without it a local
    instance with ``workers`` CPUs is started (and stopped by :meth:`close`).
    ``run_timeout`` (s) counts from the moment a started actor takes the run (its start-up
    is not counted), like :class:`ProcessBackend`, and kills the actor.
    """

    workers: int = 1
    run_timeout: float | None = None
    address: str | None = None
    name: str = field(default="ray", init=False)

    def __post_init__(self) -> None:
        self._ray = import_ray()
        self._actors: list[_Actor] = []
        self._actor_class: Any = None
        self._started = False
        self._temp_dir: str | None = None
        ray = self._ray
        if self.address is not None:
            _probe_address(self.address)
        if ray.is_initialized():
            return
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                  "logging_level": logging.WARNING}
        if self.address is None:
            # a short path: Ray's unix sockets live under it (108-byte limit)
            self._temp_dir = tempfile.mkdtemp(prefix="auvmj-ray-")
            kwargs.update(num_cpus=self.workers, _temp_dir=self._temp_dir,
                          object_store_memory=LOCAL_RAY_OBJECT_STORE)
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        try:
            ray.init(address=self.address, **kwargs)
        except Exception as exc:  # noqa: BLE001 - Ray raises bare Exception on a start-up timeout
            try:
                ray.shutdown()  # whatever part of a local instance did start
            except Exception:  # noqa: BLE001
                pass
            self._cleanup_temp()
            flag = "--address" if self.address else "--backend"
            raise BackendError(flag, f"cannot start Ray: {describe_exception(exc)}") from None
        self._started = True

    def _slots(self) -> int:
        """Actors to keep: ``workers`` on a local instance, the cluster's CPUs on a cluster."""
        if self.address is None and self._started:
            return max(1, self.workers)
        try:
            return max(1, int(self._ray.cluster_resources().get("CPU", 1)))
        except Exception:  # noqa: BLE001 - a best guess is enough for pacing
            return max(1, self.workers)

    def _failure(self, exc: BaseException) -> tuple[str, bool]:
        """The reason of a failed call and whether its actor is gone."""
        exc_mod = self._ray.exceptions
        if isinstance(exc, exc_mod.RayTaskError):  # the run raised; the actor lives on
            cause = getattr(exc, "cause", None)
            return (describe_exception(cause) if cause is not None
                    else str(exc).splitlines()[0]), False
        text = " ".join(str(exc).split())
        oom = ("low on memory", "memory monitor")  # Ray's own OOM kills, not its guesses
        if isinstance(exc, exc_mod.OutOfMemoryError) or any(m in text.lower() for m in oom):
            return "worker killed by Ray's memory monitor (out of memory)", True
        if isinstance(exc, exc_mod.RayActorError):
            return "worker process died (killed, or out of memory)", True
        return f"{type(exc).__name__}: {text[:300]}", True

    def run(self, fn: Callable[[Any], Any], payloads: Sequence[Any]) -> Iterator[Outcome]:
        """Yield ``(index, result, failure)`` for every payload, in completion order."""
        ray = self._ray
        if self._actor_class is None:
            self._actor_class = ray.remote(num_cpus=1, max_restarts=0,
                                           max_task_retries=0)(RunActor)
        todo = deque(range(len(payloads)))
        slots = max(1, min(self._slots(), len(payloads)))
        actors = self._actors

        def start() -> _Actor:
            handle = self._actor_class.remote(preload_modules(fn))
            actors.append(_Actor(handle, handle.ready.remote()))
            return actors[-1]

        def retire(a: _Actor) -> None:
            actors.remove(a)
            ray.kill(a.handle, no_restart=True)

        def give(a: _Actor) -> None:
            a.job = todo.popleft()
            a.started = time.monotonic()
            a.ref = a.handle.run.remote(fn, payloads[a.job])

        try:
            while todo or any(a.job is not None for a in actors):
                while len(actors) < slots and len(actors) < len(todo) + sum(
                        a.job is not None for a in actors):
                    start()
                for a in actors:
                    if a.ref is None and a.job is None and todo and a.ready:
                        give(a)
                timeout = None
                if self.run_timeout is not None:
                    deadlines = [a.started + self.run_timeout for a in actors if a.job is not None]
                    if deadlines:
                        timeout = max(0.0, min(deadlines) - time.monotonic())
                refs = [a.ref for a in actors if a.ref is not None]
                done, _ = ray.wait(refs, num_returns=1, timeout=timeout)
                for a in list(actors):
                    if a.ref is not None and a.ref in done:
                        ref, a.ref = a.ref, None
                        if a.job is None:  # the actor's start-up call
                            try:
                                ray.get(ref)
                                a.ready = True
                            except ray.exceptions.RayError as exc:
                                reason, _ = self._failure(exc)
                                retire(a)
                                if todo:  # do not loop forever on actors that cannot start
                                    yield todo.popleft(), None, f"{reason} while starting"
                            continue
                        job, a.job = a.job, None
                        try:
                            result = ray.get(ref)
                        except ray.exceptions.RayError as exc:
                            reason, gone = self._failure(exc)
                            if gone:
                                retire(a)
                            yield job, None, reason
                        else:
                            if todo:  # its next run first: the caller's handling of this
                                give(a)  # result overlaps it
                            yield job, result, None
                    elif (self.run_timeout is not None and a.job is not None
                          and time.monotonic() - a.started > self.run_timeout):
                        job = a.job
                        retire(a)
                        yield job, None, (f"exceeded --run-timeout {self.run_timeout:g} s "
                                          "(worker killed)")
        finally:
            for a in [a for a in actors if a.job is not None]:  # runs nobody will collect
                try:
                    retire(a)
                except Exception:  # noqa: BLE001 - best effort on the way out
                    pass

    def _cleanup_temp(self) -> None:
        if self._temp_dir is not None:
            shutil.rmtree(self._temp_dir, ignore_errors=True)
            self._temp_dir = None

    def close(self) -> None:
        """Stop the actors; shut down the Ray instance this backend started (one that was
        initialised before stays)."""
        for a in self._actors:
            try:
                self._ray.kill(a.handle, no_restart=True)
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
        self._actors.clear()
        if self._started:
            self._ray.shutdown()
            self._started = False
        self._cleanup_temp()


def make_backend(name: str, workers: int, run_timeout: float | None = None,
                 address: str | None = None) -> ProcessBackend | RayBackend:
    """The backend called ``name`` (see :data:`BACKENDS`); :class:`BackendError` if unusable."""
    if name == "ray":
        return RayBackend(workers=workers, run_timeout=run_timeout, address=address)
    if address is not None:
        raise BackendError("--address", "--address is for --backend ray")
    return ProcessBackend(workers=workers, run_timeout=run_timeout)
