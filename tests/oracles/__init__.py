"""Test oracles: Python twins of product code in other languages, kept only to check it.

- :mod:`oracles.control_law`: the controller FMU's law (``modelica/MVP/Controller.mo``) in float64,
  sample by sample; the controller tests run the FMU beside it. No product module imports it.
"""
