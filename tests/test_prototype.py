"""The virtual prototype against the simplified plant (paper Table 3), and its nonlinearity."""
import numpy as np
import pytest

from mvp import characterise


@pytest.fixture(scope="module")
def micro():
    return characterise.compare(scale=1.0)


@pytest.fixture(scope="module")
def large():
    # 1000 x the sim-table4 targets: 10-60 m/s^2, up to 0.25 mm of motion
    return characterise.compare(scale=1000.0)


def test_prototype_agrees_with_simplified_plant_at_micro_vibration_levels(micro):
    # At 0.01-0.06 m/s^2 the motion is below a micrometre: the finite
    # kinematics change the lines by parts in 1e9. Bound at 1e-4 % and
    # 1e-4 deg, far below the 0.1 %/0.02 deg the controller works to.
    print(characterise.format_table(micro))
    assert np.max(np.abs(micro["amplitude_difference_pct"])) < 1e-4
    assert np.max(np.abs(micro["phase_difference_deg"])) < 1e-4


def test_prototype_departs_at_large_amplitude(micro, large):
    print(characterise.format_table(large))
    # The fundamental's deviation is second order in the amplitude ...
    assert np.max(np.abs(large["amplitude_difference_pct"])) > 5e-3
    growth = np.max(np.abs(large["amplitude_difference_pct"])) / np.max(np.abs(micro["amplitude_difference_pct"]))
    assert 1e5 < growth < 1e7
    # ... and the prototype makes harmonics in proportion to it; the linear plant makes none.
    assert large["VirtualPrototype"].harmonic_ratio > 5e-3
    assert large["VirtualPrototype"].harmonic_ratio / micro["VirtualPrototype"].harmonic_ratio == pytest.approx(1000, rel=0.2)
    assert large["SimplifiedPlant"].harmonic_ratio < 1e-9
