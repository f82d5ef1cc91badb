"""Test oracles: Python twins of product code in other languages, kept only to check it.

- :mod:`oracles.control_law`: the controller FMU's law (``modelica/MVP/Controller.mo``) in float64,
  sample by sample; the controller tests run the FMU beside it. No product module imports it.
- :mod:`oracles.python_loop`: the fmpy master's loop in Python, step by step through ctypes, the
  reference the compiled stepping core (``fmus/core``) is checked against bit for bit; plugged into
  the master through ``run_closed_loop(stepper=...)``.
- :mod:`oracles.sweep_clock`: the SweepController's clock (``modelica/MVP/SweepController.mo``: ramps,
  hold, frequency from the tick count, phase, blocks) in float64; the FMU's logged clock is checked
  against it.
- :mod:`oracles.rig_protocol`: the MVP6 frame codec (``fmus/adapter/frame.c``) in Python, its
  constants read from ``frame.h``; the tests speak it to the rig emulator and check the C codec with it.
"""
