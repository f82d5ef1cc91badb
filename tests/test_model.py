"""The Python model (python/mvp/model.py): its parameters come from Modelica, and it is self-consistent."""
import numpy as np
import pytest

from mvp import model


def test_parameters_are_read_from_the_exported_model_description(platform):
    # Table 1-2 values arrive through fmus/SimplifiedPlant.fmu, not typed in Python.
    assert platform.platformMass == pytest.approx(6.778)
    assert platform.legStiffness == pytest.approx(45221.5)
    assert platform.platformInertia == pytest.approx([4.111e-2, 4.111e-2, 8.484e-2])
    # the accelerometer layout too: 12 rows of positions and directions, the first nSensors = 6 in use
    assert platform.n_sensors == 6 and platform.sensorPosition.shape == platform.sensorDirection.shape == (12, 3)
    np.testing.assert_allclose(np.hypot(platform.sensorPosition[:, 0], platform.sensorPosition[:, 1]), 0.10)
    np.testing.assert_allclose(platform.sensorPosition[:, 2], 0.02)
    assert platform.sensor_positions.shape == (6, 3)


def _custom_layout(n: int, seed: int = 14) -> dict:
    """A layout of its own: ``n`` channels, every row's position and axis drawn anew, channel 4's
    sensitivity 5 % high (the plant's directions are the sensors as mounted)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(12, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[3] *= 1.05
    return {"nSensors": n, "sensorPosition": rng.uniform(-0.1, 0.1, (12, 3)), "sensorDirection": d}


CUSTOM_LAYOUT = _custom_layout(9)


@pytest.mark.parametrize("params", [{}, {"payloadMass": 10.0, "payloadInertia": [0.03, 0.03, 0.05],
                                         "payloadComHeight": 0.04, "massScale": 1.05, "inertiaScale": 1.05,
                                         "legStiffness": 40000.0, "legDamping": 0.0},
                                    {"nSensors": 12}, CUSTOM_LAYOUT])
def test_matrices_match_the_ones_modelica_computed(simplified_fmu, params):
    # The FMU reports J, M, K, C and the sensor matrix as calculated
    # parameters: the Python formulas must give the same numbers, also for
    # parameters set at initialization (rounding: 1e-12).
    from mvp.contract import start_values
    from mvp.cosim.openloop import Plant
    p = model.load_platform(**params)
    fmu_params = {k: v for k, v in params.items() if k not in ("sensorPosition", "sensorDirection")}
    for name in ("sensorPosition", "sensorDirection"):       # a matrix, as the FMU names its elements
        if name in params:
            fmu_params.update({f"{name}[{i + 1},{j + 1}]": v for (i, j), v in np.ndenumerate(params[name])})
    with Plant(simplified_fmu, **start_values(fmu_params)) as plant:
        S = np.zeros((12, 6))
        S[:p.n_sensors] = model.sensor_matrix(p)             # the FMU's rows beyond nSensors are 0
        for name, ours in (("jacobian", model.jacobian(p)), ("massMatrix", model.mass_matrix(p)),
                           ("stiffnessMatrix", model.stiffness_matrix(p)),
                           ("dampingMatrix", model.damping_matrix(p)), ("sensorMatrix", S)):
            vrs = list(plant.instance.refs([f"{name}[{i},{j}]" for i in range(1, len(ours) + 1) for j in range(1, 7)]))
            theirs = np.array(plant.fmu.getReal(vrs)).reshape(ours.shape)
            np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12 * max(np.abs(theirs).max(), 1e-300),
                                       err_msg=name)


def test_mass_matrix_is_symmetric_positive_definite(platform):
    M = model.mass_matrix(platform)
    np.testing.assert_allclose(M, M.T, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_sensor_layout_is_well_conditioned(platform):
    # Rows mix m/s^2 and rad/s^2 through lever arms of 0.02-0.1 m; a condition
    # number below 100 keeps sensor noise amplification modest.
    assert np.linalg.cond(model.sensor_matrix(platform)) < 100


def test_sensor_matrix_has_the_channels_in_use_and_is_inverted_by_least_squares(platform):
    six = model.sensor_matrix(platform)
    twelve = model.load_platform(nSensors=12)
    S = model.sensor_matrix(twelve)
    assert six.shape == (6, 6) and S.shape == (12, 6)
    np.testing.assert_array_equal(S[:6], six)                    # channels 1-6 are the default six
    # six channels: the inverse itself; more: the least-squares pseudo-inverse, a left inverse
    np.testing.assert_array_equal(model.sensor_to_dof(platform), np.linalg.inv(six))
    np.testing.assert_allclose(model.sensor_to_dof(twelve) @ S, np.eye(6), atol=1e-12)
    np.testing.assert_allclose(model.sensor_to_dof(twelve), np.linalg.solve(S.T @ S, S.T), atol=1e-12)
    # a direction's length is the channel's sensitivity: channel 2 reads 5 % more
    high = model.load_platform(**{f"sensorDirection[2,{j}]": 1.05 * platform.sensorDirection[1, j - 1]
                                  for j in (1, 2, 3)})
    np.testing.assert_allclose(model.sensor_matrix(high)[1], 1.05 * six[1], rtol=1e-15)
    np.testing.assert_array_equal(np.delete(model.sensor_matrix(high), 1, 0), np.delete(six, 1, 0))
    # six channels that do not determine the six DOF (all vertical) are refused by name
    flat = model.load_platform(sensorDirection=np.tile([0.0, 0.0, 1.0], (12, 1)))
    with pytest.raises(np.linalg.LinAlgError, match="do not determine"):
        model.sensor_to_dof(flat)


def test_layout_overrides_are_checked(platform):
    with pytest.raises(ValueError, match="nSensors must be an integer 6..12"):
        model.load_platform(nSensors=13)
    with pytest.raises(ValueError, match="nSensors must be an integer"):
        model.load_platform(nSensors=7.5)
    with pytest.raises(ValueError, match=r"expected the shape \(12, 3\)"):
        model.load_platform(sensorPosition=np.zeros((6, 3)))
    with pytest.raises(KeyError, match="1-based"):
        model.load_platform(**{"sensorPosition[13,1]": 0.0})
    # an element override changes that element only, in a copy of the array it overrides
    layout = np.array(platform.sensorPosition)
    moved = model.load_platform(sensorPosition=layout, **{"sensorPosition[1,1]": 0.5})
    assert moved.sensorPosition[0, 0] == 0.5 and layout[0, 0] == pytest.approx(0.1)
    np.testing.assert_array_equal(np.delete(moved.sensorPosition.ravel(), 0), np.delete(layout.ravel(), 0))
    assert model.load_platform().sensorPosition[0, 0] == pytest.approx(0.1)


def test_frf_inverts_the_equation_of_motion(platform):
    # H(w) A = J^-T (K + jwC - w^2 M) q with A = -w^2 q (eqs. 8-11).
    f = 60.0
    w = 2 * np.pi * f
    q = np.array([1e-7, -2e-7, 3e-7, 1e-6, -1e-6, 2e-6]) * (1 + 0.5j)
    A = -w**2 * q
    F = np.linalg.solve(model.jacobian(platform).T,
                        (model.stiffness_matrix(platform) + 1j * w * model.damping_matrix(platform)
                         - w**2 * model.mass_matrix(platform)) @ q)
    np.testing.assert_allclose(model.frf_force_per_accel(platform, f) @ A, F, rtol=1e-10)


def test_state_space_frequency_response_is_the_inverse_frf(platform):
    sys = model.state_space(platform)
    for f in (40.0, 100.0):
        G = sys(2j * np.pi * f)[:6, :]
        np.testing.assert_allclose(G @ model.frf_force_per_accel(platform, f), np.eye(6), atol=1e-9)
    # outputs: the six accelerations, then the channels in use
    assert model.state_space(platform).noutputs == 12
    assert model.state_space(model.load_platform(nSensors=12)).noutputs == 18


def test_modal_frequencies_are_where_the_readme_lists_them(platform):
    # modelica/README.md (modal frequencies): about 6.9, 6.9, 10.0, 23.2, 23.8, 23.8 Hz with this
    # geometry convention; all below the 40-100 Hz lines.
    np.testing.assert_allclose(model.modal_frequencies_hz(platform), [6.9, 6.9, 10.0, 23.2, 23.8, 23.8], atol=0.05)


def test_overrides_change_the_model_and_unknown_names_are_refused(platform):
    heavy = model.load_platform(massScale=1.05, payloadMass=10.0)
    assert heavy.body_mass == pytest.approx(1.05 * (6.778 + 10.0))
    with pytest.raises(KeyError, match="payloadMas"):
        model.load_platform(payloadMas=1.0)
