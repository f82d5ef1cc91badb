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


def _names(name, *shape):
    if len(shape) == 1:
        return [f"{name}[{i}]" for i in range(1, shape[0] + 1)]
    return [f"{name}[{i},{j}]" for i in range(1, shape[0] + 1) for j in range(1, shape[1] + 1)]


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def test_the_mechanics_at_a_moved_pose_are_eqs_3_and_4_summed_leg_by_leg(prototype_fmu):
    # VirtualPrototype.mo writes the legs' inertia in closed form (T E, skew(w), tr(Q) E - Q and
    # J' diag(mA - mT) J; the centripetal term leg by leg as v_i and r_i x v_i) because the
    # generated C of the summing functions was most of a step's cost. Here, at a pose moved by
    # millimetres and 10-20 mrad and turning at 0.3-0.8 rad/s (so that every term counts), its
    # mass matrix and velocity terms against eqs. (3)-(4) summed leg by leg (as
    # PrototypeEffects.legMassMatrixPerLeg writes the mass at q = 0): the same physics in another
    # order of arithmetic, so to rounding (1e-12 of the largest entry).
    from mvp.cosim.openloop import Plant
    pose = dict(position=[1e-3, -2e-3, 1.5e-3], angles=[0.01, -0.02, 0.015], omega=[0.5, -0.3, 0.8])
    with Plant(prototype_fmu, **pose) as plant:
        get = plant.instance.get_reals
        arm, base = get(_names("arm", 6, 3)).reshape(6, 3), get(_names("base", 6, 3)).reshape(6, 3)
        com, inertia_com = get(_names("com", 3)), get(_names("inertiaCom", 3, 3)).reshape(3, 3)
        inertia_o, omega = get(_names("inertiaO", 3, 3)).reshape(3, 3), get(_names("omega", 3))
        deviation, mass_fmu = get(_names("mDeviation", 6)), get(_names("massCurrent", 6, 6)).reshape(6, 6)
        velocity_terms = get(_names("velocityTerms", 6))
        (body_mass, rod_mass, actuator_mass, rod_centre, actuator_centre, rod_inertia, actuator_inertia,
         axial_share) = get(["bodyMass", "rodMass", "actuatorMass", "rodCentreDistance", "actuatorCentreDistance",
                             "rodInertia", "actuatorInertia", "rodAxialShare"])
    assert np.abs(omega - pose["omega"]).max() == 0 and np.abs(deviation).max() > 0    # the pose took; scatter on

    def leg_mass(l, scale, axial):         # eq. (3)'s effective mass of one leg at its upper joint
        length = np.linalg.norm(l)
        nn = np.outer(l, l) / length ** 2
        transverse = scale * (rod_mass * ((length - rod_centre) / length) ** 2
                              + actuator_mass * (actuator_centre / length) ** 2
                              + (rod_inertia + actuator_inertia) / length ** 2)
        return axial * nn + transverse * (np.eye(3) - nn)

    S = _skew(com)
    mass = np.block([[body_mass * np.eye(3), -body_mass * S], [body_mass * S, inertia_com + body_mass * S.T @ S]])
    legs_centripetal = np.zeros(6)
    for r, b, d in zip(arm, base, deviation):
        jq = np.hstack([np.eye(3), -_skew(r)])
        mass += jq.T @ leg_mass(r - b, 1 + d, axial_share * (1 + d) * rod_mass) @ jq
        legs_centripetal += jq.T @ leg_mass(r - b, 1.0, rod_mass) @ np.cross(omega, np.cross(omega, r))
    expected_terms = np.concatenate([body_mass * np.cross(omega, np.cross(omega, com)),
                                     np.cross(omega, inertia_o @ omega)]) + legs_centripetal
    np.testing.assert_allclose(mass_fmu, mass, rtol=0, atol=1e-12 * np.abs(mass).max())
    np.testing.assert_allclose(velocity_terms, expected_terms, rtol=0, atol=1e-12 * np.abs(expected_terms).max())
    assert np.abs(legs_centripetal).max() > 1e-6 * np.abs(expected_terms).max()     # the legs' part counts
