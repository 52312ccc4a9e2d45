"""Progress reporters for ``progress=True``: tqdm if it is installed, else plain lines on
stderr. Any object with the same four methods may be passed as ``progress=`` instead."""

from __future__ import annotations

import sys
import time


class Lines:
    """One line per stage on stderr, and one every few seconds while it runs."""

    def __init__(self, stream=None, every: float = 2.0) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.every = every
        self._what = ""
        self._unit = ""
        self._total = 0
        self._last = 0.0

    def start(self, what: str, unit: str, total: int) -> None:
        self._what, self._unit, self._total = what, unit, total
        self._last = time.monotonic()
        print(f"{what}: 0/{total} {unit}", file=self.stream, flush=True)

    def advance(self, done: int, message: str) -> None:
        now = time.monotonic()
        if now - self._last >= self.every:
            self._last = now
            tail = f" ({message})" if message else ""
            print(f"{self._what}: {done}/{self._total} {self._unit}{tail}", file=self.stream, flush=True)

    def finish(self) -> None:
        if self._what:
            print(f"{self._what}: done", file=self.stream, flush=True)
        self._what = ""

    def note(self, line: str) -> None:
        print(line, file=self.stream, flush=True)


class Tqdm:
    """A tqdm bar per stage."""

    def __init__(self, tqdm) -> None:
        self._tqdm = tqdm
        self._bar = None

    def start(self, what: str, unit: str, total: int) -> None:
        self.finish()
        self._bar = self._tqdm(total=total, desc=what, unit=f" {unit}", unit_scale=True, leave=False)

    def advance(self, done: int, message: str) -> None:
        if self._bar is not None:
            self._bar.update(done - self._bar.n)
            if message:
                self._bar.set_postfix_str(message, refresh=False)

    def finish(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def note(self, line: str) -> None:
        self._tqdm.write(line, file=sys.stderr)


def default():
    """tqdm's bars if tqdm is installed, else :class:`Lines`."""
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return Lines()
    return Tqdm(tqdm)
