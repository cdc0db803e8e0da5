"""Progress bars on stderr (tqdm) for the long commands: missions, campaigns, sweeps and
the bench.

``ProgressBar`` is a callback, ``bar(done, total, status)``: the bar is drawn from the
first call on (nothing before the work starts, so a command refused in validation
writes only its one error line), moved to ``done`` of ``total`` and labelled with
``status``. ``bar.close(complete=True)`` fills it: a mission that ends before its time
limit ends at 100 % (its total becomes the time it ended at), an interrupted one stays
where it stopped. On a terminal the bar redraws every 0.2 s; into a file or a pipe (a
log) every 10 s, so that a long run's log stays short.
"""

from __future__ import annotations

import sys

from tqdm import tqdm

__all__ = ["ProgressBar"]

# Redraw intervals, s: on a terminal, and into a file or pipe.
TERMINAL_INTERVAL_S = 0.2
LOG_INTERVAL_S = 10.0


class ProgressBar:
    """A tqdm bar on stderr, made at the first call. ``unit``: what ``done`` counts ("run",
    "case", "s"); ``bar_format``: tqdm's (None: its default, ``n/total unit``)."""

    def __init__(self, desc: str, *, unit: str = "it", bar_format: str | None = None, file=None):
        self._desc, self._unit, self._format = desc, unit, bar_format
        self._file = file
        self.bar: tqdm | None = None

    def __call__(self, done: float, total: float, status: str = "") -> None:
        if self.bar is None:
            stream = self._file if self._file is not None else sys.stderr
            terminal = hasattr(stream, "isatty") and stream.isatty()
            self.bar = tqdm(
                total=total,
                desc=self._desc,
                unit=self._unit,
                bar_format=self._format,
                file=stream,
                mininterval=TERMINAL_INTERVAL_S if terminal else LOG_INTERVAL_S,
                dynamic_ncols=terminal,
                leave=True,
            )
        if total != self.bar.total:
            self.bar.total = total
        if status:
            self.bar.set_postfix_str(status, refresh=False)
        self.bar.update(done - self.bar.n)

    def close(self, *, complete: bool = False) -> None:
        """Ends the bar (it stays on screen). ``complete``: the work is done, even if it ended
        short of its total (the total becomes what was done: 100 %)."""
        if self.bar is None:
            return
        if complete and 0 < self.bar.n < self.bar.total:
            self.bar.total = self.bar.n
        self.bar.close()  # draws the bar once more, as it ends
        self.bar = None

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
