"""One updating progress line per step."""

from __future__ import annotations

import sys
import time


class ProgressLine:
    """One updating status line (\\r on a terminal, a line every 10 s otherwise)."""

    def __init__(self, step: str, stream=None):
        self.step, self.stream = step, stream or sys.stderr
        self.start = time.perf_counter()
        self.last = 0.0
        self.tty = hasattr(stream, "isatty") and stream.isatty()

    def __call__(self, done: int, total: int, label: str) -> None:
        now = time.perf_counter()
        if now - self.last < (0.2 if self.tty else 10.0) and done < total:
            return
        self.last = now
        text = f"[{self.step}] {label}: {done}/{total}  {now - self.start:.0f} s"
        if self.tty:
            print("\r" + text.ljust(120)[:160], end="", file=self.stream, flush=True)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=self.stream, flush=True)
