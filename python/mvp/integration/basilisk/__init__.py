"""Basilisk and the MVP: a test profile from a spacecraft simulation, and the MVP inside one.

``python -m mvp basilisk profile <config>`` and ``python -m mvp basilisk mount <config>`` (configs
under ``scenarios/basilisk/``; ``--help`` on each).

The package, read top-down:

- :mod:`~mvp.integration.basilisk.config`: the config file (``scenarios/basilisk/*.toml``);
- :mod:`~mvp.integration.basilisk.spacecraft`: the hub, its wheels and their harmonics in Basilisk;
- :mod:`~mvp.integration.basilisk.profile`: the test profile at the instrument's mounting point,
  written as an MVP scenario;
- :mod:`~mvp.integration.basilisk.mount`: the MVP inside Basilisk, and the linear reference of
  hub + hexapod + instrument it is checked against;
- :mod:`~mvp.integration.basilisk.plots` (figures) and :mod:`~mvp.integration.basilisk.cli`
  (the command line).

What the rest of the project uses is importable from the package itself.
"""
from mvp.integration.basilisk.config import (BASILISK_DIR, KINDS, LEVER_M, MOUNT_MODES, RESULTS_DIR, Config,
                                             Harmonic, MountSpec, ProfileSpec, SpacecraftSpec, Wheel, config_path,
                                             load)
from mvp.integration.basilisk.mount import (MountRun, hub_mass_matrix, linear_reference, mount, mount_platform,
                                            mount_summary, transport, wheel_phasors)
from mvp.integration.basilisk.profile import (CandidateLine, Profile, profile, profile_summary, profile_table,
                                              scenario_lines, scenario_text, to_toml, write_scenario)
from mvp.integration.basilisk.spacecraft import (SpacecraftRun, WheelGeometry, build, instantaneous_phasors, run,
                                                 sine_phase_deg, sinc_half, skew)

__all__ = ["BASILISK_DIR", "KINDS", "LEVER_M", "MOUNT_MODES", "RESULTS_DIR", "Config", "Harmonic", "MountSpec",
           "ProfileSpec", "SpacecraftSpec", "Wheel", "config_path", "load", "MountRun", "hub_mass_matrix",
           "linear_reference", "mount", "mount_platform", "mount_summary", "transport", "wheel_phasors",
           "CandidateLine", "Profile", "profile", "profile_summary", "profile_table", "scenario_lines",
           "scenario_text", "to_toml", "write_scenario", "SpacecraftRun", "WheelGeometry", "build",
           "instantaneous_phasors", "run", "sine_phase_deg", "sinc_half", "skew"]
