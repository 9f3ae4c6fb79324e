"""The rig protocol: the one checkpointed time loop a test rig runs, and what the rig supplies.

A rig (the soil-bin tire test, a plate-sinkage or shear-box test, a single-wheel rig with its
own tire) is built once into a model and a state; the loop then advances it step by step and
asks the rig, at the intervals of a :class:`Schedule`, for its outputs, its frames and its
checkpoints:

    for step k = state.step_count + 1 ... n_steps:
        rig.advance(state)                       one step, with the rig's loads and dampers
        k % output_every == 0 or last:           rig.output(state, k)      (a history row)
        k % frame_every == 0 or last:            rig.frame(state)          (ParaView)
        reason = halt(state, k)                  a stop request (signal, stop time) or None
        k % checkpoint_every == 0, last, reason: rig.check(state); rig.checkpoint(state)
        reason:                                  return reason

A run resumed from a checkpoint continues at ``state.step_count + 1`` and takes the same steps
and the same outputs as one that never stopped.  The rig owns what its outputs mean and where
they go (files, progress); the loop owns when they happen.  A new rig is a module with an
object of the :class:`Rig` methods and a build function, not a copy of this loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Protocol


class Rig(Protocol):
    """What a rig supplies to :func:`run_loop` (``rutlab.rigs.soil_bin.run`` is one)."""

    def advance(self, state) -> None:
        """One step of the rig's model, with the rig's own loads (dampers, drives) applied."""

    def output(self, state, step: int) -> None:
        """One output row at step ``step`` (history, progress)."""

    def frame(self, state) -> None:
        """One visualisation frame."""

    def check(self, state) -> None:
        """Raise if ``state`` must not be checkpointed (a health check)."""

    def checkpoint(self, state) -> None:
        """Write the checkpoint a resumed run continues from."""


class InMemoryRig:
    """The :class:`Rig` methods a rig that keeps its results in memory and writes no files leaves
    empty (frame, check, checkpoint): the calibration tests, runs of minutes."""

    def output(self, state, step: int) -> None:
        pass

    def frame(self, state) -> None:
        pass

    def check(self, state) -> None:
        pass

    def checkpoint(self, state) -> None:
        pass


@dataclass(frozen=True)
class Schedule:
    """Steps of a run and the intervals (in steps) of its outputs; ``frame_every`` None: no
    frames but the last."""

    n_steps: int
    output_every: int
    frame_every: int | None
    checkpoint_every: int

    @staticmethod
    def of(dt: float, end_time: float, output_interval: float, frame_interval: float,
           checkpoint_interval: float) -> "Schedule":
        """The schedule of a run to ``end_time`` at step ``dt``, intervals in simulated seconds
        (rounded to whole steps, at least one; ``frame_interval`` 0: no frames but the last)."""
        def every(interval: float) -> int:
            return max(1, int(round(interval / dt)))

        return Schedule(int(math.ceil(end_time / dt - 1e-9)), every(output_interval),
                        every(frame_interval) if frame_interval > 0 else None, every(checkpoint_interval))


def run_loop(rig: Rig, state, schedule: Schedule, halt: Callable[[object, int], str | None]) -> str | None:
    """Advance ``rig`` from ``state.step_count + 1`` to ``schedule.n_steps`` (module docstring).

    ``halt(state, k)`` is asked after every step but the last; a reason ends the loop after the
    checkpoint of that step and is returned.  None: the run reached its end (last step output,
    framed and checkpointed)."""
    n = schedule.n_steps
    for k in range(state.step_count + 1, n + 1):
        rig.advance(state)
        last = k == n
        if k % schedule.output_every == 0 or last:
            rig.output(state, k)
        if (schedule.frame_every and k % schedule.frame_every == 0) or last:
            rig.frame(state)
        reason = None if last else halt(state, k)
        if k % schedule.checkpoint_every == 0 or last or reason:
            rig.check(state)
            rig.checkpoint(state)
        if reason:
            return reason
    return None
