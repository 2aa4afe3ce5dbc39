"""One worker thread that runs calls in the order they were handed over, and keeps the
first failure for the caller.

Used by the recordings (:class:`auv_mj.outputs.recording.file.Recording` with ``background=True``): the
loop hands a finished block of rows over and steps on while the block is encoded and sent
(the compiled loop releases the GIL, so on a machine with two cores the two overlap), and
by the ``.npz`` writer (:class:`auv_mj.outputs.npz.BackgroundWriter`).

Why one thread and not a pool: the calls of one recording must reach Rerun in the order
the synchronous code would make them (styles before data, data before the footer), so the
file is the same as without the thread.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor


class WorkerThread:
    """Runs ``fn(*args)`` calls on one thread, in order.

    After a call fails, the later ones are skipped except those submitted with
    ``always=True`` (e.g. closing a file, so its footer is still written); the failure is
    raised in the caller's thread by the next :meth:`submit`, or by :meth:`raise_error`
    after :meth:`wait`. It is raised once.
    """

    def __init__(self, name: str) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)
        self._pending: list[Future] = []
        self._error: BaseException | None = None
        self._raised = False
        #: True when :meth:`wait` was interrupted by Ctrl-C (it kept waiting).
        self.interrupted = False

    def submit(self, fn: Callable[..., object], *args: object, always: bool = False,
               check: bool = True) -> None:
        """Run ``fn(*args)`` after every call submitted before it.

        ``check`` first raises a failure of an earlier call (once); ``always`` runs the
        call even after a failure.
        """
        if check:
            self.raise_error()
        self._pending = [f for f in self._pending if not f.done()]
        self._pending.append(self._pool.submit(self._run, fn, args, always))

    def _run(self, fn: Callable[..., object], args: tuple, always: bool) -> None:
        if self._error is not None and not always:
            return
        try:
            fn(*args)
        except BaseException as exc:  # noqa: BLE001 -- kept and raised in the caller's thread
            if self._error is None:
                self._error = exc

    def wait(self) -> None:
        """Wait for every call submitted so far (also through Ctrl-C: then
        :attr:`interrupted` is set and the wait goes on, so no file is left half written).
        Never raises."""
        for future in self._pending:
            while True:
                try:
                    future.exception()
                    break
                except KeyboardInterrupt:
                    self.interrupted = True
        self._pending.clear()

    def close(self) -> None:
        """Wait for every call and stop the thread; idempotent; never raises."""
        self.wait()
        self._pool.shutdown(wait=True)

    @property
    def error(self) -> BaseException | None:
        """The first failure of a call, or None."""
        return self._error

    def raise_error(self) -> None:
        """Raise the first failure of a call, if any and not raised yet."""
        if self._error is not None and not self._raised:
            self._raised = True
            raise self._error


def run_in_order(worker: WorkerThread | None, fn: Callable[..., object], *args: object) -> None:
    """``fn(*args)`` now, or on ``worker`` after every call handed over to it before."""
    if worker is None:
        fn(*args)
    else:
        worker.submit(fn, *args)
