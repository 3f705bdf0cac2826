"""Telling the user why a first run is silent: numba compiling the kernels.

Every kernel is compiled on its first call and cached on disk next to its source
(``__pycache__``), so the first ``unison demo`` (or the first run after a source
change) spends most of a minute compiling before it prints anything. A
:class:`CompileNotice` listens to numba's ``numba:compile`` event, which fires only
on a real compilation (a kernel loaded from the cache does not fire it), prints one
line when the first compilation starts and, per stage of the command, how many
kernels that stage compiled and how long it took. A run whose kernels are all
cached prints nothing.
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from typing import TextIO

HEADER = "compiling kernels (first run only, ~1 min; cached next to the sources afterwards)..."


class CompileNotice:
    """Use as a context manager around a command; :meth:`stage` names its parts.

    Lines go to ``stream`` (default ``sys.stderr``, so a command's results on
    stdout stay parseable) and are flushed at once.
    """

    def __init__(self, stream: TextIO | None = None):
        self.stream = stream
        self.compiled = 0
        self.seconds = 0.0  # spent compiling (outermost compilations only)
        self.announced = False
        self._depth = 0
        self._t0 = 0.0
        self._listener = None

    def _print(self, text: str) -> None:
        stream = self.stream if self.stream is not None else sys.stderr
        print(text, file=stream, flush=True)

    def _on_start(self) -> None:
        # a kernel that calls another compiles it inside its own event: count the outer one
        self._depth += 1
        if self._depth == 1:
            self.compiled += 1
            if not self.announced:
                self.announced = True
                self._print(HEADER)
            self._t0 = time.perf_counter()

    def _on_end(self) -> None:
        self._depth = max(self._depth - 1, 0)
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._t0

    def __enter__(self) -> CompileNotice:
        from numba.core import event

        notice = self

        class _Listener(event.Listener):
            def on_start(self, ev):
                notice._on_start()

            def on_end(self, ev):
                notice._on_end()

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc) -> None:
        from numba.core import event

        if self._listener is not None:
            event.unregister("numba:compile", self._listener)
            self._listener = None

    @contextmanager
    def stage(self, name: str):
        """After the block, one line ``  name: N kernels compiled in T s`` (T the
        compiling time, not the block's) if it compiled any."""
        n0, s0 = self.compiled, self.seconds
        yield
        n = self.compiled - n0
        if n:
            self._print(f"  {name}: {n} kernel{'s' if n != 1 else ''} compiled in "
                        f"{self.seconds - s0:.1f} s")
