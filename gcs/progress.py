"""Console progress for long work: a single updating line per stage on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ConsoleProgress:
    """Callable ``(stage, fraction)`` progress sink writing to ``stream`` (stderr by default).

    On a terminal the line is redrawn at most every 0.1 s; elsewhere (CI logs, pipes) one line is written
    when a stage starts and one when it ends, so logs stay short.
    """

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.stage = ""
        self.started = 0.0
        self.last_draw = 0.0

    def __call__(self, stage: str, fraction: float) -> None:
        now = time.perf_counter()
        if stage != self.stage:
            self._finish()
            self.stage, self.started = stage, now
            if not self.tty:
                self.stream.write(f"  {stage} ...\n")
        if self.tty and (now - self.last_draw > 0.1 or fraction >= 1.0):
            bar = "#" * int(30 * min(fraction, 1.0))
            self.stream.write(f"\r  {stage:<28} [{bar:<30}] {fraction:5.0%} {now - self.started:6.1f} s")
            self.last_draw = now
        self.stream.flush()

    def _finish(self) -> None:
        if not self.stage:
            return
        elapsed = time.perf_counter() - self.started
        self.stream.write("\n" if self.tty else f"  {self.stage} done in {elapsed:.1f} s\n")

    def close(self) -> None:
        self._finish()
        self.stage = ""
        self.stream.flush()
