"""A study survives the loss of multiprocessing's resource tracker.

The embedded Dask cluster's nannies make semaphores in the study's process, which
registers each with multiprocessing's resource tracker (a helper process). If that
process is killed mid-study, the next registration starts a new one with a warning, and
every semaphore released afterwards makes the new tracker print a KeyError traceback (it
never heard of them): a dozen tracebacks at exit for a study whose results are intact.

:func:`keep_resource_tracker` keeps the names this process has registered and hands them
to a relaunched tracker before anything else, and turns the warning into one line. It
works on CPython's ``ResourceTracker`` (``_send``, ``_pid``: 3.8 to 3.13); where those are
missing it does nothing and the tracebacks are only cosmetic.
"""
from __future__ import annotations

import sys
import threading
import warnings

__all__ = ["keep_resource_tracker"]

_INSTALLED = False


def keep_resource_tracker() -> None:
    """Install the bookkeeping on this process's resource tracker (once)."""
    global _INSTALLED
    if _INSTALLED:
        return
    try:
        from multiprocessing import resource_tracker
    except ImportError:
        return
    tracker = getattr(resource_tracker, "_resource_tracker", None)
    send = getattr(tracker, "_send", None)
    if send is None or not hasattr(tracker, "_pid"):
        return
    registered: set[tuple[str, str]] = set()
    guard = threading.Lock()

    def tracked_send(cmd: str, name: str, rtype: str) -> None:
        with guard:
            before = tracker._pid
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                tracker.ensure_running()
            if any("resource_tracker" in str(w.message) for w in caught):
                print("mvp study: warning: multiprocessing's resource tracker died; a new one took over its "
                      f"{len(registered)} semaphore(s)", file=sys.stderr)
            if before is not None and tracker._pid != before:        # relaunched: tell it what it tracks
                for n, t in sorted(registered):
                    send("REGISTER", n, t)
            send(cmd, name, rtype)
            if cmd == "REGISTER":
                registered.add((name, rtype))
            elif cmd == "UNREGISTER":
                registered.discard((name, rtype))

    tracker._send = tracked_send
    _INSTALLED = True
