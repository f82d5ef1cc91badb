"""Signals a command line handles like Ctrl-C, written once for every CLI.

``Interrupts().install()`` makes SIGINT, SIGTERM and SIGHUP (what ``timeout``, CI
and systemd send) raise KeyboardInterrupt once; later ones are ignored, so that
the clean-up (the rig's ramp-down and goodbye, shutting a cluster down, the final
summary) is not itself interrupted. ``signum`` is the first signal received;
``exit_code()`` is 128 + its number (130 for Ctrl-C, 143 for SIGTERM, 129 for
SIGHUP); ``restore()`` puts the previous handlers back. ``Interrupts.received`` is the
first signal any of them received in this process: ``python -m mvp`` installs one before
it imports anything (a Ctrl-C while the modules load), the commands install their own,
and what no command caught ends at the top with the signal's exit code.

``with deferred():`` holds those signals back for a block that must not be cut in the
middle (a Dask cluster's start: cut there, it leaves half-started processes and tracebacks
at exit) and delivers the first one to the handlers in place once the block is done.
"""
from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["Interrupts", "deferred"]


class Interrupts:
    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    #: the first signal any instance received in this process (None: none yet)
    received: int | None = None

    def __init__(self):
        self.signum: int | None = None
        self._previous: dict = {}

    def install(self) -> "Interrupts":
        for s in self.SIGNALS:
            self._previous[s] = signal.signal(s, self._handler)
        return self

    def restore(self) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)

    def _handler(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
            if Interrupts.received is None:
                Interrupts.received = signum
            raise KeyboardInterrupt(signal.Signals(signum).name)

    def _signal(self) -> int | None:
        """This instance's signal, else the one another instance received (an interruption that
        reached the top level through a command with handlers of its own)."""
        return self.signum or Interrupts.received

    def exit_code(self) -> int:
        return 128 + (self._signal() or signal.SIGINT)

    def describe(self) -> str:
        signum = self._signal()
        return "interrupted by " + (signal.Signals(signum).name if signum else "the user")


@contextlib.contextmanager
def deferred():
    """Hold SIGINT, SIGTERM and SIGHUP back during the block (in the main thread; elsewhere
    signals cannot be handled anyway), then re-raise the first received, so that the
    handlers that were in place see it as the block ends."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []

    def hold(signum, frame) -> None:
        received.append(signum)

    previous = {s: signal.signal(s, hold) for s in Interrupts.SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        if received:
            signal.raise_signal(received[0])
