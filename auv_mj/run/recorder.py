"""What the loop asks of a recorder: the two small protocols a recording satisfies.

:func:`auv_mj.run.loop.simulate` hands its rows to any number of recordings, yet ``run``
never imports ``outputs`` (the layers point down, docs/guide.md): a recording arrives as
an object with these methods. :class:`auv_mj.outputs.recording.file.Recording` and its
:class:`~auv_mj.outputs.recording.run_recorder.RunRecorder` satisfy them (tested), and so
may any other sink (a live viewer, a test double).

The loop's calls, in order::

    run = recording.add_run(label, arrays, model=..., u_min=..., u_max=..., reference_path=...)
    run.add_thrusters(layout)        # only for a vehicle with placed thrusters
    ... run.flush(n) every run.block steps (and at the early block ends) ...
    run.finish(status, reason)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    import mujoco
    import numpy as np

    from auv_mj.physics.thrusters import ThrusterLayout
    from auv_mj.run.results import RunArrays

__all__ = ["RecordingLike", "RunRecorderLike"]


@runtime_checkable
class RunRecorderLike(Protocol):
    """One run inside a recording: it takes the run's rows block by block."""

    #: Physics steps per block: the loop hands rows over every ``block`` steps.
    block: int

    def add_thrusters(self, layout: ThrusterLayout) -> None:
        """Also record each placed thruster's demanded and applied force (B != I)."""
        ...

    def flush(self, n: int | None = None) -> None:
        """Take rows ``[.., n)`` of the run's arrays; rows ``[0, n)`` no longer change."""
        ...

    def finish(self, status: str, reason: str = "") -> None:
        """The run ended with ``status`` (``"ok"``, ``"diverged"``, ``"interrupted"``) and
        ``reason``; the rows ``[0, arrays.n)`` are final."""
        ...


@runtime_checkable
class RecordingLike(Protocol):
    """A recording the loop adds its run to."""

    def add_run(
        self, root: str, arrays: RunArrays, *, model: mujoco.MjModel, u_min: np.ndarray,
        u_max: np.ndarray, reference_path: np.ndarray | None = None,
    ) -> RunRecorderLike:
        """Add a run under ``root`` whose rows the loop writes into ``arrays``.

        ``model`` is the vehicle's MuJoCo model, ``u_min``, ``u_max`` the (6,) saturation
        limits (N, N m) and ``reference_path`` the (M, 3) NED reference positions (m).
        """
        ...
