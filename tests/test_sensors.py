"""Accelerometer layouts (mvp.sensors): the numbers python/mvp/SENSORS_AND_FRF.md's layout study quotes."""
import numpy as np
import pytest

from mvp.cli import tools
from mvp import model, sensors


@pytest.fixture(scope="module")
def study(platform):
    return {r["layout"]: r for r in sensors.layout_study(platform)}


def test_the_default_layout_is_the_plants(platform):
    S = sensors.sensor_matrix(platform.sensor_positions, platform.sensor_directions)
    np.testing.assert_allclose(S, model.sensor_matrix(platform), rtol=0, atol=1e-15)   # unit axes
    assert 13.5 < np.linalg.cond(S) < 14.5          # SENSORS_AND_FRF.md: condition number about 14
    # six channels: least squares is the inverse, so the amplification is the rows' norms of S^-1
    np.testing.assert_allclose(sensors.noise_amplification(S), np.linalg.norm(np.linalg.inv(S), axis=1))


def test_the_layouts_are_read_from_the_platform(platform, study):
    # the default and the recommended layout are the plant's own channels (nSensors = 6 and 12 with
    # the defaults of PlatformData), the triaxial ones sit on the plant's ring
    twelve = model.load_platform(nSensors=12)
    for key, p in (("default", platform), ("recommended", twelve)):
        S = sensors.sensor_matrix(*sensors.LAYOUTS[key](platform)[1:])
        np.testing.assert_allclose(S, model.sensor_matrix(p), rtol=0, atol=1e-15)
        assert study[key]["channels"] == p.n_sensors
    assert sensors.ring(platform) == pytest.approx((0.10, 0.02))
    assert study["4 triaxial"]["radius_m"] == pytest.approx(0.10)
    assert study["4 triaxial, double radius"]["radius_m"] == pytest.approx(0.20)


def test_the_recommended_twelve_channels_divide_the_noise_by_sqrt2_on_every_dof(platform, study):
    # Channels 7-12 are channels 1-6 turned by 60 deg about z; a layout symmetric under 120 deg has
    # an S'S that every rotation about z leaves unchanged, so S'S doubles: the noise amplification
    # falls by sqrt(2) on every DOF exactly (to rounding), and the condition number stays.
    default, twelve = study["default"], study["recommended"]
    ratio = np.array([twelve["noise_amplification"][d] / default["noise_amplification"][d]
                      for d in default["noise_amplification"]])
    np.testing.assert_allclose(ratio, 2 ** -0.5, rtol=1e-12)
    assert twelve["condition"] == pytest.approx(default["condition"], rel=1e-12)
    # ... on the same ring, inside the upper joint circle
    assert twelve["radius_m"] == pytest.approx(default["radius_m"]) and twelve["radius_m"] < platform.upperRadius


def test_more_channels_on_a_wider_circle_amplify_less(study):
    default = study["default"]["noise_amplification"]
    wide = study["4 triaxial, double radius"]["noise_amplification"]
    for dof in ("Arx", "Ary", "Arz"):                 # rotations: about 2.3 times less noise
        assert wide[dof] < default[dof] / 2
    assert all(wide[d] <= default[d] for d in default)
    # the rotational amplification scales with 1/radius: the same four triaxials at twice the radius
    same = study["4 triaxial"]["noise_amplification"]
    for dof in ("Arx", "Ary", "Arz"):
        assert wide[dof] == pytest.approx(same[dof] / 2, rel=1e-12)


def test_a_triaxial_layout_measures_what_it_should(platform):
    pos, axes = sensors.triaxial_layout(4, 0.1, 0.02)
    S = sensors.sensor_matrix(pos, axes)
    x = np.array([0.01, -0.02, 0.03, 0.4, -0.5, 0.6])
    a, alpha = x[:3], x[3:]
    expected = [(a + np.cross(alpha, p)) @ d for p, d in zip(pos, axes)]
    np.testing.assert_allclose(S @ x, expected, rtol=1e-12)


def test_the_command_prints_the_study(capsys):
    assert tools.sensors_main([]) == 0
    out = capsys.readouterr().out
    assert "recommended (nSensors = 12)" in out and "upper joint circle: 0.12 m" in out
