"""Shared fixtures: the compiled FMUs (``make fmus`` builds them before pytest)."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from mvp.paths import built_fmu  # noqa: E402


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
