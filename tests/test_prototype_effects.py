"""Each effect of the virtual prototype against its own small-signal transfer function.

The FMU is linearised at rest in Model Exchange (:mod:`mvp.cosim.linear`: no hold, no
co-simulation integrator), so each effect's frequency response is exact to rounding and
is compared with its analytic form: switched on alone, the prototype's response divided
by the response with every effect off must be that effect's transfer function. The
tolerances are those of the central differences (a few parts in 1e8 of the peak), not of
any physics.
"""
import numpy as np
import pytest

from mvp import model
from mvp.cosim.linear import linearise
from mvp.paths import built_fmu

OFF = dict(actuatorDynamics=0, legCompliance=0, jointBending=0, sensorEffects=0, acquisitionDynamics=0,
           manufacturingScatter=0)
FREQS_HZ = (20.0, 50.0, 80.0, 100.0)
RTOL = 1e-6


@pytest.fixture(scope="module")
def prototype():
    return model.load_platform(built_fmu("VirtualPrototype"))


@pytest.fixture(scope="module")
def off():
    return linearise("VirtualPrototype", **OFF)


def _alone(**params):
    return linearise("VirtualPrototype", **{**OFF, **params})


def _rigid_frf(p, f_hz, stiffness=None, damping=None, extra_stiffness=0.0):
    """6-DOF acceleration per leg force of eq. (1) with per-leg stiffness and damping (6x6)."""
    w = 2 * np.pi * f_hz
    J = model.jacobian(p)
    k = np.full(6, p.legStiffness) if stiffness is None else stiffness
    c = np.full(6, p.legDamping) if damping is None else damping
    Z = -w ** 2 * model.mass_matrix(p) + J.T @ np.diag(k + 1j * w * c) @ J + extra_stiffness
    return -w ** 2 * np.linalg.solve(Z, J.T)


def test_every_effect_off_is_the_simplified_plant(off):
    simplified = linearise("SimplifiedPlant")
    assert off.A.shape == (120, 120)        # 48 of the mechanics and the other effects, 6 per accelerometer channel
    for f in FREQS_HZ:
        np.testing.assert_allclose(off.frf(f), simplified.frf(f), rtol=0, atol=1e-7 * np.abs(simplified.frf(f)).max())


def test_actuator_lag_is_the_closed_current_loop(prototype, off):
    # back-EMF and force-constant deviations off: every leg's force is 1/(1 + s/(2 pi fc)) of its command
    lin = _alone(actuatorDynamics=1, backEmfScale=0, forceConstantTolerance=0)
    for f in FREQS_HZ:
        expected = 1 / (1 + 1j * f / prototype.currentLoopBandwidth)
        np.testing.assert_allclose(lin.platform_frf(f), expected * off.platform_frf(f), rtol=0,
                                   atol=RTOL * np.abs(off.platform_frf(f)).max())


def test_force_constant_deviation_scales_its_own_leg(prototype, off):
    deviation = np.array([0.08, -0.05, 0.03, 0.0, -0.1, 0.06])
    lin = _alone(actuatorDynamics=1, backEmfScale=0, forceConstantTolerance=0,
                 **{f"forceConstantDeviation[{i + 1}]": d for i, d in enumerate(deviation)})
    f = 80.0
    lag = 1 / (1 + 1j * f / prototype.currentLoopBandwidth)
    np.testing.assert_allclose(lin.platform_frf(f), off.platform_frf(f) * (lag * (1 + deviation))[None, :],
                               rtol=0, atol=RTOL * np.abs(off.platform_frf(f)).max())


def test_back_emf_is_a_small_leg_damping_behind_the_current_loop(prototype, off):
    # The back-EMF Ke x' is a voltage disturbance of the current loop: it adds the force
    # -Kf Ke s L / ((L s + R)(L s + Kp)) x', a complex leg damping c_e(w) (Ke = Kf, Kp = 2 pi fc L).
    p = prototype
    lin = _alone(actuatorDynamics=1, forceConstantTolerance=0)
    Kf, R, L = p.forceConstant, p.coilResistance, p.coilInductance
    Kp = 2 * np.pi * p.currentLoopBandwidth * L
    for f in FREQS_HZ:
        s = 2j * np.pi * f
        c_emf = Kf * Kf * s * L / ((L * s + R) * (L * s + Kp))
        lag = 1 / (1 + s / (Kp / L))
        expected = lag * _rigid_frf(p, f, damping=np.full(6, p.legDamping + c_emf))
        np.testing.assert_allclose(lin.platform_frf(f), expected, rtol=0, atol=RTOL * np.abs(expected).max())
        assert abs(c_emf) < 0.01 * p.legDamping        # rejected: under 1 % of the leg's own damping


def test_leg_mode_is_the_rod_on_the_series_stiffness(prototype, off):
    # Rod (mass m) on the leg spring k, c and on k_s, c_s to the upper joint:
    #   q = [-w^2 M' + Z J'J]^-1 J' (z_s / (z_r + z_s)) F,  Z = z_s z_r / (z_r + z_s),
    # z_r = k - w^2 m + j w c, z_s = k_s + j w c_s, M' = M without the rods' axial mass m J'J.
    lin = _alone(legCompliance=1)
    p = prototype
    J = model.jacobian(p)
    m, k, c = p.rodMass, p.legStiffness, p.legDamping
    k_s = p.legSeriesStiffness
    c_s = 2 * p.legSeriesDampingRatio * np.sqrt(k_s * m)
    for f in FREQS_HZ + (500.0, 790.0, 1200.0):
        w = 2 * np.pi * f
        z_r, z_s = k - w ** 2 * m + 1j * w * c, k_s + 1j * w * c_s
        M = model.mass_matrix(p) - m * J.T @ J
        q = np.linalg.solve(-w ** 2 * M + z_s * z_r / (z_r + z_s) * J.T @ J, J.T) * z_s / (z_r + z_s)
        expected = -w ** 2 * q
        np.testing.assert_allclose(lin.platform_frf(f), expected, rtol=0, atol=RTOL * np.abs(expected).max())
    # the mode itself, with the platform's modes far below: sqrt((k + k_s)/m)/(2 pi)
    f_modes = np.abs(np.linalg.eigvals(lin.A)) / (2 * np.pi)
    assert np.min(np.abs(f_modes - np.sqrt((k + k_s) / m) / (2 * np.pi))) < 20


def _flexure_bending_matrix(p, k_b):
    """k_b sum (A'A + B'B), A = skew(n)[E, -skew(r)]/L, B = A - (E - nn')[0, E]: written here again."""
    K = np.zeros((6, 6))
    for r, leg in zip(p.upper_joints, p.leg_vectors):
        L = np.linalg.norm(leg)
        n = leg / L
        A = model.skew(n) @ np.hstack([np.eye(3), -model.skew(r)]) / L
        B = A - np.hstack([np.zeros((3, 3)), np.eye(3) - np.outer(n, n)])
        K += k_b * (A.T @ A + B.T @ B)
    return K


def test_flexure_bending_adds_its_stiffness(prototype):
    lin = _alone(jointBending=1)
    K_b = _flexure_bending_matrix(prototype, prototype.flexureBendingStiffness)
    for f in FREQS_HZ + (5.0,):
        expected = _rigid_frf(prototype, f, extra_stiffness=K_b)
        np.testing.assert_allclose(lin.platform_frf(f), expected, rtol=0, atol=RTOL * np.abs(expected).max())
    # it stiffens the platform: every mode moves up
    base = np.sort(np.abs(np.linalg.eigvals(_alone().A)))
    assert np.all(np.sort(np.abs(np.linalg.eigvals(lin.A))) >= base - 1e-6)


def test_mounted_resonance_is_second_order(prototype, off):
    lin = _alone(sensorEffects=1, sensitivityTolerance=0, transverseSensitivity=0, sensorMisalignment=0)
    fr, zr = prototype.sensorResonance, prototype.sensorResonanceDamping
    for f in FREQS_HZ + (2000.0, 10000.0):
        x = f / fr
        expected = 1 / (1 - x ** 2 + 2j * zr * x)
        np.testing.assert_allclose(lin.sensor_frf(f), expected * off.sensor_frf(f), rtol=0,
                                   atol=RTOL * np.abs(off.sensor_frf(f)).max())
    # the platform itself does not change
    np.testing.assert_allclose(lin.platform_frf(50.0), off.platform_frf(50.0), rtol=1e-9)


def test_sensor_errors_stay_within_their_tolerances(prototype, off):
    # sensitivity, transverse sensitivity and misalignment: each sensor's reading moves by at most
    # |sensitivity| + sqrt(2) (transverse + misalignment) of the signals the sensor could see
    lin = _alone(sensorEffects=1, sensorResonance=1e7)
    p = prototype
    bound = p.sensitivityTolerance + np.sqrt(2) * (p.transverseSensitivity + np.radians(p.sensorMisalignment))
    G = off.platform_frf(50.0)
    S = model.sensor_matrix(p)
    # the largest reading any unit axis at a sensor's place could give, per leg force
    reach = np.abs(G[:3]).sum(axis=0) + 0.11 * np.abs(G[3:]).sum(axis=0)
    change = np.abs(lin.sensor_frf(50.0)[:p.n_sensors] - S @ G)
    assert np.all(change <= 1.01 * bound * reach[None, :])
    assert change.max() > 0.1 * bound * reach.max()      # and they are there


#: the six-channel prototype's sensor axes as mounted (sensorAxis[1..6, 1..3], prototypeSeed = 1), read
#: from fmus/VirtualPrototype.fmu before issue 14 added channels 7-12
SIX_CHANNEL_AXES = np.array([
    [0.010261184007973548, 0.9999340696474974, -0.006051165097693566],
    [-0.0017631145681861753, -0.011122458335219807, 0.9912159255398001],
    [-0.8705285152300074, -0.4902117299350012, -0.0017690988706615695],
    [0.0012388992235985348, -0.008224970072470741, 1.005291935759851],
    [0.855029139609837, -0.5100445594777657, 0.006588173766666698],
    [0.00709675552614586, -0.003843321188711873, 0.9903426676851814]])
#: ... and its accelerometers' response to leg 1 at 50 Hz, every effect on (linearised), m/s^2 per N
SIX_CHANNEL_FRF_50HZ_LEG1 = np.array([
    0.07297885233134303 - 0.000318764274174646j, 0.24763568281072051 + 0.11408468488932844j,
    0.021112383965867162 + 0.006975857606645725j, -0.016284501321648562 - 0.01497073947436389j,
    0.008009886974560175 - 0.006749356905353866j, 0.03833646224992958 + 0.016642700828286797j])


def _sensor_axes(fmu, **params):
    from mvp.contract import start_values
    from mvp.cosim.openloop import Plant
    with Plant(fmu, **start_values(params)) as plant:
        return plant.instance.get_reals([f"sensorAxis[{i},{j}]" for i in range(1, 13) for j in (1, 2, 3)]).reshape(12, 3)


def test_channels_1_to_6_are_the_six_channel_prototypes(prototype_fmu):
    # Each channel's drawn errors depend on its number alone (uniformDraws' hash of (seed, quantity,
    # channel)), so channels 1-6 drew what the six-channel prototype drew: its axes to rounding
    # (the across-axis part now scales with |d|, 1 - 2e-16 for the unit axes of the defaults), and
    # its sensors' response to rounding and the central differences (1e-9 of the peak; measured 1e-11).
    np.testing.assert_allclose(_sensor_axes(prototype_fmu)[:6], SIX_CHANNEL_AXES, rtol=0, atol=1e-15)
    G = linearise("VirtualPrototype").sensor_frf(50.0)
    np.testing.assert_allclose(G[:6, 0], SIX_CHANNEL_FRF_50HZ_LEG1, rtol=0,
                               atol=1e-9 * np.abs(SIX_CHANNEL_FRF_50HZ_LEG1).max())
    assert not G[6:].any()                  # nSensors = 6: the other channels read 0


def test_each_channel_draws_its_own_errors(prototype):
    # nSensors = 12: channels 7-12 get their own sensitivity, transverse and alignment errors, within
    # the tolerances' bound and not copies of channels 1-6's (each drawn across-axis error is
    # independent, so two equal error vectors would be a coincidence of 1e-16)
    p = prototype
    axes = _sensor_axes(built_fmu("VirtualPrototype"), nSensors=12)
    np.testing.assert_array_equal(axes[:6], _sensor_axes(built_fmu("VirtualPrototype"))[:6])
    errors = axes - p.sensorDirection
    bound = p.sensitivityTolerance + np.sqrt(2) * (p.transverseSensitivity + np.radians(p.sensorMisalignment))
    size = np.linalg.norm(errors, axis=1)
    assert np.all(size <= 1.01 * bound) and np.all(size > 0.05 * bound)
    gain = np.einsum("ij,ij->i", axes, p.sensorDirection)       # 1 + each channel's sensitivity error
    assert np.all(np.abs(gain - 1) <= p.sensitivityTolerance + 1e-4)
    assert len(set(np.round(gain, 12))) == 12
    across = errors - (gain - 1)[:, None] * p.sensorDirection
    for k in range(6, 12):
        assert np.min(np.linalg.norm(across[:6] - across[k], axis=1)) > 1e-3 * bound
    # a direction of length 1.05 (a channel reading 5 % high): the same draws on it, 5 % larger
    high = _sensor_axes(built_fmu("VirtualPrototype"), nSensors=12,
                        **{f"sensorDirection[9,{j + 1}]": 1.05 * p.sensorDirection[8, j] for j in range(3)})
    np.testing.assert_allclose(high[8], 1.05 * axes[8], rtol=1e-14)


def test_any_axis_gets_its_errors(prototype):
    # the across-axis errors are built on d x h; an axis along the helper h = (0.6, 0, 0.8), or
    # within 30 deg of it, takes another helper: finite, within the bound, and draws as usual
    p = prototype
    bound = p.sensitivityTolerance + np.sqrt(2) * (p.transverseSensitivity + np.radians(p.sensorMisalignment))
    for d in ([0.6, 0.0, 0.8], [0.5, 0.1, 0.86], [0.0, 1.0, 0.0]):
        d = np.array(d) / np.linalg.norm(d)
        axes = _sensor_axes(built_fmu("VirtualPrototype"), nSensors=7,
                            **{f"sensorDirection[7,{j + 1}]": v for j, v in enumerate(d)})
        assert np.isfinite(axes).all() and 0.05 * bound < np.linalg.norm(axes[6] - d) <= 1.01 * bound


def test_channels_beyond_nsensors_have_no_axis(prototype):
    axes = _sensor_axes(built_fmu("VirtualPrototype"), nSensors=9, sensorEffects=1)
    assert not axes[9:].any() and np.all(np.linalg.norm(axes[:9], axis=1) > 0.9)


def _pade(f_hz, delay_s):
    """The 2nd-order Pade all-pass of the converter delay (1 - a s + b s^2)/(1 + a s + b s^2)."""
    s, a, b = 2j * np.pi * f_hz, delay_s / 2, delay_s ** 2 / 12
    return (1 - a * s + b * s * s) / (1 + a * s + b * s * s)


def _butterworth(f_hz, fa_hz):
    x = 1j * f_hz / fa_hz
    return 1 / (1 + np.sqrt(2) * x + x ** 2)


def test_anti_alias_filter_is_a_two_pole_butterworth(prototype, off):
    lin = _alone(acquisitionDynamics=1)
    fa, delay = prototype.antiAliasFrequency, prototype.converterDelaySamples * prototype.acquisitionSamplePeriod
    for f in FREQS_HZ + (1000.0, fa):
        expected = _butterworth(f, fa) * _pade(f, delay)
        np.testing.assert_allclose(lin.sensor_frf(f), expected * off.sensor_frf(f), rtol=0,
                                   atol=RTOL * np.abs(off.sensor_frf(f)).max())
    assert abs(abs(_butterworth(fa, fa)) - 2 ** -0.5) < 1e-12     # -3 dB at fa


def test_converter_delay_is_its_samples(prototype, off):
    # against e^{-j w N T} itself: unit gain, and the phase within the 2nd-order Pade's own error,
    # (w N T)^5 / 720 rad (4e-8 rad at 100 Hz for N = 2, 4e-6 rad for N = 5)
    fa, T = prototype.antiAliasFrequency, prototype.acquisitionSamplePeriod
    for samples in (prototype.converterDelaySamples, 5.0):
        lin = _alone(acquisitionDynamics=1, converterDelaySamples=samples)
        for f in FREQS_HZ:
            n = prototype.n_sensors                 # the channels in use (the others read 0)
            ratio = lin.sensor_frf(f)[:n] / (off.sensor_frf(f)[:n] * _butterworth(f, fa))
            big = np.abs(off.sensor_frf(f)[:n]) > 1e-3 * np.abs(off.sensor_frf(f)).max()
            np.testing.assert_allclose(np.abs(ratio[big]), 1.0, atol=1e-6)
            x = 2 * np.pi * f * samples * T
            np.testing.assert_allclose(np.angle(ratio[big]), -x, rtol=0, atol=1.05 * x ** 5 / 720 + 1e-8)


def test_manufacturing_scatter_given_explicitly(prototype):
    dk = np.array([0.03, -0.02, 0.01, 0.0, -0.03, 0.02])
    dc = np.array([-0.1, 0.05, 0.0, 0.1, -0.05, 0.02])
    lin = _alone(manufacturingScatter=1, legStiffnessTolerance=0, legDampingTolerance=0, legMassTolerance=0,
                 **{f"legStiffnessDeviation[{i + 1}]": d for i, d in enumerate(dk)},
                 **{f"legDampingDeviation[{i + 1}]": d for i, d in enumerate(dc)})
    p = prototype
    for f in FREQS_HZ + (8.0,):
        expected = _rigid_frf(p, f, stiffness=p.legStiffness * (1 + dk), damping=p.legDamping * (1 + dc))
        np.testing.assert_allclose(lin.platform_frf(f), expected, rtol=0, atol=RTOL * np.abs(expected).max())


def test_manufacturing_scatter_drawn_from_a_seed():
    a, b, c = (_alone(manufacturingScatter=1, prototypeSeed=s).platform_frf(20.0) for s in (1, 1, 2))
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3 * np.abs(a).max()
    # the mass deviation moves the modes by about half its size
    def modes(tolerance):
        lam = np.abs(np.linalg.eigvals(_alone(manufacturingScatter=1, legStiffnessTolerance=0,
                                              legDampingTolerance=0, legMassTolerance=tolerance).A))
        return np.sort(lam[lam > 1.0])      # the switched-off effects' states stay at rest (eigenvalue 0)
    modes = [modes(t) for t in (0.0, 0.01)]
    shift = np.abs(modes[1] / modes[0] - 1)
    assert 0 < shift.max() < 0.01


def test_cosimulation_at_100_us_integrates_every_effect_exactly():
    # The FMU's Co-Simulation step (the exponential step: its linear part exact over the held
    # step) against the exact zero-order-hold discretisation of the linearised prototype, every
    # effect on, at the project's 100 us step: 0.15 s of 50 and 80 Hz lines on all legs, switched
    # on abruptly so that the 2 kHz current loop, the 790 Hz leg modes, the 4 kHz filter and the
    # 10 kHz mounted resonance are all excited. Agreement to 1e-5 of the peak (measured: 2.95e-6,
    # as Dormand-Prince gave at tolerances 1e-6 and 1e-9: the rest is this Model Exchange
    # linearisation's own central differences).
    from scipy.signal import cont2discrete
    from mvp.cosim.openloop import Plant
    h, n = 1e-4, 1500
    lin = linearise("VirtualPrototype")
    Ad, Bd, _, _, _ = cont2discrete((lin.A, lin.B, lin.C, lin.D), h, method="zoh")
    t = h * np.arange(n)
    rng = np.random.default_rng(3)
    # 10 mN: micro-vibration (nanometres), where the finite-motion terms are below 1e-7 of the lines
    F = 0.01 * (np.outer(np.sin(2 * np.pi * 50 * t), rng.normal(size=6))
                + np.outer(np.sin(2 * np.pi * 80 * t), rng.normal(size=6)))
    x = np.zeros(len(lin.A))
    expected = []
    for u in F:
        x = Ad @ x + Bd @ u
        expected.append(lin.C @ x + lin.D @ u)
    expected = np.array(expected)
    with Plant("VirtualPrototype") as plant:
        run = plant.run(F, h)
    n = 6 + model.load_platform(built_fmu("VirtualPrototype")).n_sensors     # the channels in use
    got = np.hstack([run.platform_accel, run.sensor_accel])
    err = np.abs(got - expected)[:, :n].max(axis=0) / np.abs(expected)[:, :n].max(axis=0)
    assert err.max() < 1e-5, err
    assert not got[:, n:].any() and not np.abs(expected[:, n:]).max() > 1e-12 * np.abs(expected).max()


def test_seismic_base_is_a_block_on_its_mounts(prototype, off):
    # Optional (off by default). Platform and block coupled through the legs (Z = k + j w c):
    #   [-w^2 M + Z J'J] q - Z J'Jb qb = J' F,  [-w^2 Mb + j w Cm + Km + Z Jb'Jb] qb - Z Jb'J q = -Jb' F,
    # Jb the legs' rates per base velocity, Mb about the {B} origin, Km = diag(Mb) w_m^2.
    assert off.frf(50.0).shape == _alone(baseCompliance=0).frf(50.0).shape
    lin = _alone(baseCompliance=1)
    p = prototype
    J = model.jacobian(p)
    Jb = np.array([np.concatenate([leg / np.linalg.norm(leg), np.cross(b + [0, 0, p.height], leg / np.linalg.norm(leg))])
                   for b, leg in zip(p.base_joints, p.leg_vectors)])
    c = np.array([0.0, 0.0, -p.baseComDepth])
    S = model.skew(c)
    Mb = np.block([[p.baseMass * np.eye(3), -p.baseMass * S],
                   [p.baseMass * S, np.diag(p.baseInertia) + p.baseMass * S.T @ S]])
    wm = 2 * np.pi * np.array([p.mountHorizontalFrequency] * 2 + [p.mountVerticalFrequency] * 3
                              + [p.mountHorizontalFrequency])
    Km, Cm = np.diag(np.diag(Mb) * wm ** 2), np.diag(2 * p.mountDampingRatio * np.diag(Mb) * wm)
    for f in FREQS_HZ + (2.0, 5.0):
        w = 2 * np.pi * f
        Z = p.legStiffness + 1j * w * p.legDamping
        top = np.hstack([-w ** 2 * model.mass_matrix(p) + Z * J.T @ J, -Z * J.T @ Jb])
        bottom = np.hstack([-Z * Jb.T @ J, -w ** 2 * Mb + 1j * w * Cm + Km + Z * Jb.T @ Jb])
        q = np.linalg.solve(np.vstack([top, bottom]), np.vstack([J.T, -Jb.T]))[:6]
        expected = -w ** 2 * q
        np.testing.assert_allclose(lin.platform_frf(f), expected, rtol=0, atol=RTOL * np.abs(expected).max())
    # above the mounts the block moves by about the mass ratio: the lines change by about 1 %
    change = np.abs(lin.platform_frf(50.0) - off.platform_frf(50.0)).max() / np.abs(off.platform_frf(50.0)).max()
    assert 1e-3 < change < 0.05
