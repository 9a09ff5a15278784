"""The campaign's progress line: runs done / total, rate and ETA (split from campaign.py)."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import IO


class ProgressBar:
    """runs done / total, rate and ETA on a stream; redrawn in place on a terminal, a line
    every ``every_s`` otherwise (logs)."""

    def __init__(self, total: int, done: int, stream: IO[str] | None = None,
                 clock: Callable[[], float] = time.monotonic, every_s: float = 10.0) -> None:
        self.total, self.done, self.start_done = total, done, done
        self.stream = sys.stderr if stream is None else stream
        self.clock = clock
        self.t0 = clock()
        self.every_s = every_s
        self.last = -math.inf
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def line(self) -> str:
        elapsed = self.clock() - self.t0
        new = self.done - self.start_done
        rate = new / elapsed if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = "-" if rate <= 0 else time.strftime("%H:%M:%S", time.gmtime(left / rate))
        width = 30
        fill = int(width * self.done / self.total) if self.total else width
        return (f"[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} runs, "
                f"{rate * 60.0:.1f} runs/min, ETA {eta}")

    def update(self, done: int) -> None:
        self.done = done
        now = self.clock()
        final = done >= self.total
        if self.tty:
            self.stream.write("\r" + self.line() + ("\n" if final else ""))
        elif final or now - self.last >= self.every_s:
            self.stream.write(self.line() + "\n")
            self.last = now
        self.stream.flush()


__all__ = ["ProgressBar"]
