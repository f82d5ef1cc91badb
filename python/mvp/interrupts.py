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

Signals inside C callbacks. Python runs a signal's handler at the next Python code, and while
an FMU's call is in C that is the FMU's log callback if it logs: a KeyboardInterrupt raised
there reaches only ctypes, which prints "Exception ignored on calling ctypes callback" and drops
it. So a function C calls back is marked with :meth:`Interrupts.callback`; a signal handled while
one runs is kept (:attr:`Interrupts.pending`) and :meth:`Interrupts.raise_pending`, called once
the FMI call has returned (``mvp.cosim.instance.Instance.check``, after each block of the
stepping core), raises its KeyboardInterrupt there. The status is decided where it always was: by
the code that catches that KeyboardInterrupt.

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
    #: that signal, when it was handled inside a C callback and its KeyboardInterrupt is still to come
    pending: int | None = None
    #: code objects of the functions C calls back (:meth:`callback`)
    _callbacks: set = set()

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
            if _inside_callback(frame):
                Interrupts.pending = signum           # ctypes would drop the exception: raised later
                return
            raise KeyboardInterrupt(signal.Signals(signum).name)

    @classmethod
    def callback(cls, function):
        """Mark ``function`` as one that C calls back (a decorator): a signal handled while it (or
        what it calls) runs is kept for :meth:`raise_pending`."""
        cls._callbacks.add(function.__code__)
        return function

    @staticmethod
    def raise_pending() -> None:
        """Raise the KeyboardInterrupt of a signal handled inside a C callback, once (nothing when
        there is none): for the code that called into C, after the call returned."""
        signum, Interrupts.pending = Interrupts.pending, None
        if signum is not None:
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


def _inside_callback(frame) -> bool:
    """Whether ``frame`` (where the handler runs) is in a function marked by Interrupts.callback."""
    while frame is not None:
        if frame.f_code in Interrupts._callbacks:
            return True
        frame = frame.f_back
    return False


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
