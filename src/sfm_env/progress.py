"""A small text progress bar on stderr (no dependency)."""
from __future__ import annotations

import sys
import time


class ProgressBar:
    """``[#####     ] 50% 10.0/20.0 s  ETA 3 s`` redrawn in place; silent when disabled."""

    def __init__(self, *, total: float, start: float = 0.0, enabled: bool = True, unit: str = "",
                 stream=None, width: int = 30):
        self.total, self.start, self.enabled, self.unit, self.width = total, start, enabled, unit, width
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.value = start
        self._last_draw = 0.0

    def update(self, value: float) -> None:
        self.value = value
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last_draw < 0.2 and value < self.total:
            return
        self._last_draw = now
        span = max(self.total - self.start, 1e-12)
        frac = min(max((value - self.start) / span, 0.0), 1.0)
        elapsed = now - self.t0
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        bar = "#" * int(frac * self.width)
        self.stream.write(f"\r[{bar:<{self.width}}] {100 * frac:5.1f}% {value:.4g}/{self.total:.4g} {self.unit}"
                          f"  elapsed {elapsed:.0f} s  ETA {eta:.0f} s ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.update(self.value)
            self.stream.write("\n")
            self.stream.flush()
