"""The virtual prototype against the simplified plant (paper Table 3), and its nonlinearity.

Its finite motion alone (every effect of modelica/MVP/PrototypeEffects.mo switched off), so that
these show the kinematics; each effect is checked against its own transfer function in
tests/test_prototype_effects.py, and the per-effect Table 3 here."""
import numpy as np
import pytest

from mvp import characterise


@pytest.fixture(scope="module")
def micro():
    return characterise.compare(scale=1.0, **characterise.EFFECTS_OFF)


@pytest.fixture(scope="module")
def large():
    # 1000 x the sim-table4 targets: 10-60 m/s^2, up to 0.25 mm of motion
    return characterise.compare(scale=1000.0, **characterise.EFFECTS_OFF)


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


def test_per_effect_table_has_every_effect_and_the_paper_beside_it():
    result = characterise.effect_table()
    text = characterise.format_effect_table(result)
    print(text)
    rows = result["rows"]
    assert set(f"{name} alone" for name in characterise.EFFECTS) <= set(rows)
    # every effect off: the simplified plant to parts in 1e9 (linearised, no hold)
    for kind in ("true", "measured"):
        amp, ph = rows["every effect off"][kind]
        assert np.max(np.abs(amp)) < 1e-5 and np.max(np.abs(ph)) < 1e-5
    # the sensors and the acquisition change only what is measured, not the platform's motion
    for label in ("accelerometers alone", "acquisition (anti-alias, delay) alone"):
        amp, ph = rows[label]["true"]
        assert np.max(np.abs(amp)) < 1e-5 and np.max(np.abs(ph)) < 1e-5
    # the converter delay and the anti-alias filter: phase only, about 360 f (N T + sqrt(2)/(2 pi fa)) deg
    amp, ph = rows["acquisition (anti-alias, delay) alone"]["measured"]
    assert np.max(np.abs(amp)) < 1e-3
    assert 4 < np.max(np.abs(ph[0])) < 6 and 6 < np.max(np.abs(ph[1])) < 9
    assert "6 %" in text and "4.49 deg" in text
