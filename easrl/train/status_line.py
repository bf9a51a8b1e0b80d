"""One plain line of training progress per evaluation, for runs without a progress bar.

Sweep presets turn the tqdm bar off (``progress: false``: many jobs would interleave their
bars), and a bar written to a log file that is not a terminal is one long line of carriage
returns. A long background run then says nothing between its start and its summary.
:class:`StatusLine` prints, at each evaluation, where the run is, how it is doing and when
it should end, e.g.::

    [easrl.train] FetchPickAndPlace seed 894492: 120,022/200,000 env steps (60%), eval
    success 0.90, macros 4.1 env steps, 61,000 env steps/h, about 1 h 19 min left

(one line). The rate counts only this process's env steps and time, so a resumed run's
estimate is not skewed by the steps it restored.

Examples:
    >>> line = StatusLine("FetchReach", 0, total=4000, start_steps=0, start_time=0.0)
    >>> text = line.format(1000, {"success_rate": 0.5, "macro_length_mean": 3.0}, now=60.0)
    >>> for part in text.split(", "):
    ...     print(part)
    [easrl.train] FetchReach seed 0: 1,000/4,000 env steps (25%)
    eval success 0.50
    macros 3.0 env steps
    60,000 env steps/h
    about 3 min left
"""

from __future__ import annotations

import time
from collections.abc import Mapping


class StatusLine:
    """Formats and prints a run's one-line progress report (see the module docstring).

    Args:
        env: the task's name, as the line starts with it.
        seed: the run's seed.
        total: the run's budget in env steps.
        start_steps: env steps already done when this process started (a resumed run's).
        start_time: ``time.perf_counter()`` when this process started training.

    Examples:
        >>> line = StatusLine("FetchPush", 3, total=100, start_steps=50, start_time=0.0)
        >>> line.format(50, {"success_rate": 0.0}, now=10.0)
        '[easrl.train] FetchPush seed 3: 50/100 env steps (50%), eval success 0.00'
    """

    def __init__(
        self, env: str, seed: int, total: int, start_steps: int, start_time: float
    ) -> None:
        self.prefix = f"[easrl.train] {env} seed {seed}"
        self.total = int(total)
        self.start_steps = int(start_steps)
        self.start_time = float(start_time)

    def format(self, env_steps: int, result: Mapping[str, float], now: float) -> str:
        """The line at ``env_steps`` after an evaluation that returned ``result``."""
        share = 100.0 * env_steps / max(self.total, 1)
        parts = [f"{env_steps:,}/{self.total:,} env steps ({share:.0f}%)"]
        if "success_rate" in result:
            parts.append(f"eval success {result['success_rate']:.2f}")
        if "macro_length_mean" in result:
            parts.append(f"macros {result['macro_length_mean']:.1f} env steps")
        ran, elapsed = env_steps - self.start_steps, now - self.start_time
        if ran > 0 and elapsed > 0:
            per_hour = ran / elapsed * 3600.0
            parts.append(f"{per_hour:,.0f} env steps/h")
            parts.append(f"about {_duration(max(self.total - env_steps, 0) / per_hour)} left")
        return f"{self.prefix}: " + ", ".join(parts)

    def say(self, env_steps: int, result: Mapping[str, float]) -> None:
        """Print :meth:`format`'s line now (flushed, so a log file shows it at once)."""
        print(self.format(env_steps, result, time.perf_counter()), flush=True)


def _duration(hours: float) -> str:
    """``'1 h 19 min'``, ``'3 min'``: hours as a rounded human duration."""
    minutes = int(round(hours * 60.0))
    if minutes >= 60:
        return f"{minutes // 60} h {minutes % 60} min"
    return f"{minutes} min"
