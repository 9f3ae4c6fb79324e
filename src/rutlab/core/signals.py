"""Stop requests: SIGINT (Ctrl-C) and SIGTERM (``kill``, a batch system's time limit) become a
flag that a long run polls between steps, so that it can write a final checkpoint and stop
cleanly instead of dying mid-step.

    with StopRequests() as stop:
        for k in range(n):
            step(...)
            if stop.requested:
                save_checkpoint(...)
                break

A second signal while a stop is pending raises ``KeyboardInterrupt`` at once (the user insists;
the previous checkpoint is still intact, every write being atomic).  Handlers can only be
installed in the main thread of the main interpreter; elsewhere (a Dask worker's task thread)
the context manager installs nothing and ``requested`` stays False.
"""

from __future__ import annotations

import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequests:
    """Context manager turning SIGINT / SIGTERM into ``requested`` (see the module docstring)."""

    def __init__(self) -> None:
        self.signal_number: int | None = None
        self._previous: dict[int, object] = {}

    @property
    def requested(self) -> bool:
        return self.signal_number is not None

    @property
    def name(self) -> str:
        return signal.Signals(self.signal_number).name if self.requested else ""

    def _handler(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.signal_number = signum

    def __enter__(self) -> StopRequests:
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                self._previous[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous.clear()
