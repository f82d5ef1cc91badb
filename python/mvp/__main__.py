"""``python -m mvp <verb>``: see :mod:`mvp.cli`.

The signal handlers come first, before the (slow) imports: a Ctrl-C or SIGTERM at any moment
ends with one line and 128 + the signal's number, never a traceback."""
import sys

from mvp.interrupts import Interrupts, deferred

_interrupts = Interrupts().install()
try:
    # The modules every campaign command needs are imported with the signals held (deferred
    # delivers the first one right after): CPython 3.11 can lose a KeyboardInterrupt raised
    # inside an import that runs through a module's __getattr__ (numpy's and scipy's lazy
    # submodules), and the command then ran to its end as if nothing had come (measured: a
    # SIGTERM 0.39 s into `simulate`, about 1 run in 40).
    with deferred():
        from mvp.cli import main
        import mvp.cosim.campaign  # noqa: F401
    code = main()
except KeyboardInterrupt:
    print(f"mvp: {_interrupts.describe()}", file=sys.stderr)
    code = _interrupts.exit_code()
if Interrupts.received is not None:
    # CPython 3.11 takes a KeyboardInterrupt that left a string run by exec() (scipy's imports
    # exec strings) as unhandled, even when it was caught further out, and would end the process
    # by SIGINT instead of this exit code; a string run to its end clears that.
    exec("pass")
sys.exit(code)
