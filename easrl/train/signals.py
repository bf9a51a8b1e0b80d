"""SIGINT and SIGTERM during training: stop at the next safe point, with a checkpoint.

:class:`StopSignals` turns the first SIGINT/SIGTERM into a request that the loop honours at
its next *restart point*, the next periodic checkpoint (or, with ``checkpoint_every=0``,
right after the current batch's update). Stopping there keeps a resumed run exactly equal
to an uninterrupted one: every checkpoint is a point where the uninterrupted run restarts
its collector too. A second signal stops at once; the last checkpoint stays the resume
point. Either way the run ends with :class:`~easrl.errors.RunStopped` (exit status 130 for
SIGINT, 143 for SIGTERM) after one line that says how to resume.

Examples:
    >>> import signal
    >>> with StopSignals() as stop:
    ...     signal.raise_signal(signal.SIGTERM)
    ...     print(stop.requested, stop.signal_name)
    True SIGTERM
"""

from __future__ import annotations

import signal
import sys
import threading
from types import FrameType
from typing import Any

from easrl.errors import RunStopped

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopSignals:
    """Catch SIGINT/SIGTERM while training; see the module docstring.

    Outside the main thread (where Python cannot install handlers) it does nothing.

    Attributes:
        signum: the first signal received (``None``: none yet).
        where: when the loop will stop (it updates this), printed when a signal arrives.
        resume_command: the command printed to resume (``scripts/train.py`` gives its own).

    Examples:
        >>> with StopSignals() as stop:
        ...     stop.requested
        False
    """

    def __init__(self, resume_command: str | None = None) -> None:
        self.signum: int | None = None
        self.where = "at the next checkpoint"
        self.resume_command = resume_command or (
            "rerun with the same config in the same run folder (it continues the checkpoint)"
        )
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    @property
    def requested(self) -> bool:
        """Whether a stop was asked for."""
        return self.signum is not None

    @property
    def signal_name(self) -> str | None:
        return signal.Signals(self.signum).name if self.signum is not None else None

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        if self.signum is not None:  # the second signal: stop now, keep the last checkpoint
            raise self._say(signum, f"stopped by a second {name}; the last checkpoint stays")
        self.signum = signum
        print(
            f"[easrl] {name}: stopping {self.where} so that the resumed run stays exact; "
            f"send {name} again to stop at once (the last checkpoint stays)",
            file=sys.stderr,
            flush=True,
        )

    def stop(self, env_steps: int, checkpoint: str) -> RunStopped:
        """The exception that ends the run; prints the one line with the resume command."""
        what = f"stopped by {self.signal_name} at env step {env_steps}, checkpoint {checkpoint}"
        return self._say(self.signum or signal.SIGTERM, what)

    def _say(self, signum: int, what: str) -> RunStopped:
        line = f"{what}; resume: {self.resume_command}"
        print(f"[easrl] {line}", file=sys.stderr, flush=True)
        return RunStopped(signum, line)
