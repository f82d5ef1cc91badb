"""``python -m mvp <verb>``: see :mod:`mvp.cli`.

The signal handlers come first, before the (slow) imports: a Ctrl-C or SIGTERM at any moment
ends with one line and 128 + the signal's number, never a traceback."""
import sys

from mvp.interrupts import Interrupts

_interrupts = Interrupts().install()
try:
    from mvp.cli import main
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
