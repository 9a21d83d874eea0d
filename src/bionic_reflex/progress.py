"""Progress on stderr for work a person waits for: a compile notice, a bar or one-line updates.

:func:`compile_notice` says once, before the first run in a fresh install, that numba is
compiling the kernels (about half a minute, once: they are cached). :class:`Progress` shows the
progress of one long task: a tqdm bar when stderr is a terminal, else (a log, a CI job) a line
every few seconds. Either appears only once the task has taken ``delay_s`` (2 s), so quick work
stays quiet.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from bionic_reflex._numba_cache import uncached_kernels

COMPILE_NOTICE = "compiling the simulation kernels (first run only, about 30 s)..."
DELAY_S = 2.0  # work shorter than this shows no progress
LINE_EVERY_S = 5.0  # interval of the one-line updates when stderr is not a terminal

_noticed = False
# The pinch's own loop: a single-finger command never compiles it.
PINCH_KERNELS = ("bionic_reflex.sim.pinch_",)


def compile_notice(stream: TextIO | None = None, exclude: tuple[str, ...] = ()) -> bool:
    """Print :data:`COMPILE_NOTICE` once per process if a kernel has no cached machine code.

    Call it after the modules whose kernels a command runs are imported and before the first
    call; ``exclude`` names module prefixes whose kernels the command does not run. Returns
    whether the notice was printed.
    """
    global _noticed
    if _noticed or not uncached_kernels(exclude=exclude):
        return False
    _noticed = True
    stream = stream if stream is not None else sys.stderr
    print(f"bionic-reflex: {COMPILE_NOTICE}", file=stream, flush=True)
    return True


def _is_tty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # a closed or replaced stream
        return False


class Progress:
    """The progress of one task, from 0 to ``total`` (in ``unit``), on stderr.

    Parameters
    ----------
    label : str
        What is running, e.g. ``"slip-reflex (mujoco)"``.
    total : float
        The amount of work, e.g. the simulated duration (s).
    unit : str
        The unit of ``total``, printed after the numbers.
    stream : file, optional
        Default ``sys.stderr``.
    delay_s : float
        Nothing is shown before the task has run this long (s).

    Use it as a callable, ``progress(done, total)``: the signature of the progress hooks of the
    simulation loops.
    """

    def __init__(
        self,
        label: str,
        total: float,
        unit: str = "s simulated",
        stream: TextIO | None = None,
        delay_s: float = DELAY_S,
    ) -> None:
        self.label = label
        self.total = float(total)
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.delay_s = delay_s
        self._start = time.monotonic()
        self._last_line = -float("inf")
        self._shown = False
        self._bar: Any = None
        if _is_tty(self.stream):
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total,
                desc=label,
                unit=unit,
                file=self.stream,
                delay=delay_s,
                leave=False,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.3g}/{total:.3g} {unit} "
                "[{elapsed}<{remaining}]",
            )

    def __call__(self, done: float, total: float | None = None) -> None:
        """Record that ``done`` of the work is finished (``total`` updates the amount)."""
        if total is not None:
            self.total = float(total)
        if self._bar is not None:
            self._bar.total = self.total
            self._bar.update(float(done) - self._bar.n)
            return
        now = time.monotonic()
        if now - self._start < self.delay_s or now - self._last_line < LINE_EVERY_S:
            return
        self._last_line = now
        self._shown = True
        share = 100.0 * done / self.total if self.total > 0 else 100.0
        print(
            f"{self.label}: {share:.0f}% ({done:.3g} of {self.total:.3g} {self.unit})",
            file=self.stream,
            flush=True,
        )

    def close(self) -> None:
        """End the display (the bar disappears; the line updates say done if they began)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self._shown:
            elapsed = time.monotonic() - self._start
            print(f"{self.label}: done in {elapsed:.1f} s", file=self.stream, flush=True)
            self._shown = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["COMPILE_NOTICE", "PINCH_KERNELS", "Progress", "compile_notice"]
