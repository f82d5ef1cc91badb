"""Shared fixtures: the compiled FMUs (``make fmus`` builds them before pytest)."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from mvp.paths import built_fmu  # noqa: E402


def pytest_configure(config):
    config.addinivalue_line("markers", "serial: timing- or signal-sensitive; `make test` runs these alone, after "
                                       "the rest has run on both cores (pytest-xdist)")


def _require(model: str) -> Path:
    path = built_fmu(model)
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make fmus` (make test does)")
    return path


@pytest.fixture(scope="session")
def simplified_fmu() -> Path:
    return _require("SimplifiedPlant")


@pytest.fixture(scope="session")
def prototype_fmu() -> Path:
    return _require("VirtualPrototype")


@pytest.fixture(scope="session")
def controller_fmu() -> Path:
    return _require("Controller")


@pytest.fixture(scope="session")
def adapter_fmu() -> Path:
    return _require("HardwareAdapter")


@pytest.fixture(scope="session")
def platform(simplified_fmu):
    """The platform as Modelica defines it (parameters read from the plant FMU)."""
    from mvp import model
    return model.load_platform(simplified_fmu)


@pytest.fixture(scope="session")
def sensor_to_dof(platform):
    """6-DOF acceleration per accelerometer signal: the inverse of the sensor matrix (6x6)."""
    import numpy as np
    from mvp import model
    return np.linalg.inv(model.sensor_matrix(platform))


@pytest.fixture(scope="session")
def trial2_at_once(tmp_path_factory) -> Path:
    """scenarios/trial2.toml without its noise check (the drive starts at t = 0), as a file: for
    the integration tests (composite, spacecraft, Basilisk) that run a fraction of a campaign."""
    from mvp.paths import SCENARIOS_DIR
    text = (SCENARIOS_DIR / "trial2.toml").read_text()
    lines = [ln for ln in text.splitlines() if not ln.startswith("noise_windows")]
    # the comment lines that continued the noise_windows comment are harmless TOML comments
    path = tmp_path_factory.mktemp("scenarios") / "trial2-at-once.toml"
    path.write_text("\n".join(lines).replace('name = "trial2"', 'name = "trial2-at-once"') + "\n")
    return path


@pytest.fixture(scope="session")
def identified_quick():
    """trial2-identified, short: 0.3 s ramps and settling, 0.1 s windows (4, 6 and 10 periods),
    a 2-window noise check, the six identification patterns, F0 and one update (5.9 s)."""
    import dataclasses
    from mvp import scenario
    s = scenario.load("trial2-identified").with_overrides(max_iterations=1)
    c = dataclasses.replace(s.controller, initial_ramp_s=0.3, ramp_s=0.3, settle_s=0.3, window_s=0.1,
                            noise_windows=2)
    s = dataclasses.replace(s, controller=c)
    return dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, stop_time_s=s.campaign_time_s()))
