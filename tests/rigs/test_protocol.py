"""The rig protocol (``rutlab.rigs.protocol``): when the loop asks a rig for outputs, frames and
checkpoints, how a stop request ends it, and that a run stopped and continued from its
checkpoint takes the same steps as one that was not.

The rig here is a sphere falling freely in a DEM model; velocity Verlet is exact for a constant
acceleration, so every output row must equal z(t) = z0 - g t^2 / 2 (1e-12 m) whatever the
stops.
"""

from __future__ import annotations

import copy

import pytest

from rutlab.dem import Material, ModelBuilder, step, templates
from rutlab.rigs.protocol import Schedule, run_loop

G, Z0, DT = 9.81, 1.0, 5e-5


class FallingSphere:
    """A free-fall rig: rows (step, t, z), frames and checkpoints recorded by step."""

    def __init__(self, model):
        self.model = model
        self.rows, self.frames, self.checks, self.checkpoints = [], [], [], []
        self.saved = None

    def advance(self, state):
        step(self.model, state, DT)

    def output(self, state, k):
        self.rows.append((k, state.time, float(state.body_position[0, 2])))

    def frame(self, state):
        self.frames.append(state.step_count)

    def check(self, state):
        self.checks.append(state.step_count)

    def checkpoint(self, state):
        self.checkpoints.append(state.step_count)
        self.saved = copy.deepcopy(state)


def _build():
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.add_material(Material("m", young=1e8, poisson=0.3))
    b.add_particle(templates.sphere(0.01), "m", position=(0.0, 0.0, Z0))
    return b.build()


def test_schedule_rounds_intervals_to_whole_steps():
    s = Schedule.of(1e-3, 0.1, 0.0104, 0.0, 0.05)
    assert (s.n_steps, s.output_every, s.frame_every, s.checkpoint_every) == (100, 10, None, 50)
    assert Schedule.of(1e-3, 0.1, 1e-5, 0.02, 1.0).output_every == 1


def test_outputs_frames_and_checkpoints_at_their_intervals():
    model, state = _build()
    rig = FallingSphere(model)
    schedule = Schedule(n_steps=25, output_every=10, frame_every=7, checkpoint_every=12)
    assert run_loop(rig, state, schedule, lambda s, k: None) is None
    assert [r[0] for r in rig.rows] == [10, 20, 25]
    assert rig.frames == [7, 14, 21, 25]
    assert rig.checkpoints == rig.checks == [12, 24, 25]
    for k, t, z in rig.rows:
        assert t == pytest.approx(k * DT, rel=1e-12)
        assert z == pytest.approx(Z0 - 0.5 * G * t * t, abs=1e-12)


def test_stop_and_resume_take_the_same_steps():
    """A stop request at step 13 checkpoints that step and returns its reason; the loop
    continued from the checkpoint (state.step_count = 13) gives the rows of the uninterrupted
    run, and the last step is never a stop."""
    schedule = Schedule(n_steps=30, output_every=5, frame_every=None, checkpoint_every=100)
    model, state = _build()
    whole = FallingSphere(model)
    run_loop(whole, state, schedule, lambda s, k: None)
    model, state = _build()
    first = FallingSphere(model)
    assert run_loop(first, state, schedule, lambda s, k: "signal" if k == 13 else None) == "signal"
    assert first.checkpoints == [13] and state.step_count == 13
    second = FallingSphere(model)
    assert run_loop(second, first.saved, schedule, lambda s, k: "late" if k >= 30 else None) is None
    assert first.rows + second.rows == whole.rows
    assert second.checkpoints == [30] and second.frames == [30]
