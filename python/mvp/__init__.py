"""Control and co-simulation of a 6-DOF micro-vibration platform (6-MVP).

The platform's parameters live once, in the Modelica package under
``modelica/MVP``; this package reads them from the exported FMUs' model
descriptions (see :mod:`mvp.model`).
"""
