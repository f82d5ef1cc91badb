"""Accelerometer calibration (mvp.calibration) and the layouts' measurement capability (mvp.sensors).

The numbers the product relies on: the class's prior is the covariance of the axes the virtual
prototype draws; the self-calibration's posterior predicts the errors it leaves (coverage); a
grossly wrong channel is named; the DOF uncertainties are the linear map's; the acquisition
chain's response is a delay times a Butterworth.
"""
import os

import numpy as np
import pytest
from scipy import signal

from mvp.cli import tools
from mvp import calibration as C
from mvp import model, scenario, sensors
from mvp.uncertainty import K_SYSTEMATIC

ONE_PCT = C.SensorClass(0.01, 0.01, 0.5)
SIGMA = 1e-5            # each phasor component of a channel, m/s2 (as the capability study assumes)


@pytest.fixture(scope="module")
def ring12():
    p = model.load_platform(nSensors=12)
    return p.sensor_positions.copy(), p.sensor_directions.copy()


@pytest.fixture(scope="module")
def targets():
    """trial2's three lines, A e^{j phi} (L x 6)."""
    lines = scenario.load("trial2").lines
    return np.array([np.asarray(ln.amplitude) * np.exp(1j * np.radians(ln.phase_deg)) for ln in lines])


def draw_axes(rng, directions, cls, size=None):
    """True axes as modelica/MVP/PrototypeEffects.mo (sensorAxes) draws them: g (d + t1 e1 + t2 e2),
    g - 1 uniform +-sensitivity, each across component transverse U(-1,1) + misalignment U(-1,1),
    times |d| (e1 unit, e2 = d x e1); ``size`` draws of all channels at once (size, n, 3)."""
    d = np.asarray(directions, float)
    e1 = np.stack([d[:, 1] * 0.8, d[:, 2] * 0.6 - d[:, 0] * 0.8, -d[:, 1] * 0.6], axis=1)
    near = np.sum(e1 ** 2, axis=1) < 0.25 * np.sum(d ** 2, axis=1)
    e1[near] = np.stack([-d[near, 2], np.zeros(near.sum()), d[near, 0]], axis=1)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(d, e1)
    u = rng.uniform(-1, 1, (1 if size is None else size, len(d), 5))
    mis = np.radians(cls.misalignment_deg)
    t1 = (cls.transverse_tolerance * u[..., 1] + mis * u[..., 3]) * np.linalg.norm(d, axis=1)
    t2 = cls.transverse_tolerance * u[..., 2] + mis * u[..., 4]
    out = (1 + cls.sensitivity_tolerance * u[..., 0])[..., None] * (d + t1[..., None] * e1 + t2[..., None] * e2)
    return out[0] if size is None else out


def rows(position, direction):
    return np.hstack([direction, np.cross(position, direction)])


def identification_records(rng, position, true_axes, x_targets, sigma=SIGMA):
    """The controller's identification (6 patterns per line, each a random common phase) as the
    true channels read it, with noise."""
    patterns = C.calibration_patterns(x_targets, 0.5)
    patterns = patterns * np.exp(2j * np.pi * rng.uniform(size=len(patterns)))[:, None]
    Y = patterns @ rows(position, true_axes).T
    return Y + sigma * (rng.normal(size=Y.shape) + 1j * rng.normal(size=Y.shape))


def true_errors(cal, position, true_axes, x):
    """The reconstruction's actual errors on the targets x (L x 6): amplitude (%) and relative phase
    (deg, line j DOF i minus line 1 Ax), the controller believing cal's axes on its channels in use."""
    use = np.array(cal.in_use) - 1
    T = np.linalg.pinv(rows(position[use], cal.direction[use]))
    ratio = (x @ (T @ rows(position[use], true_axes[use])).T) / x
    return 100 * (np.abs(ratio) - 1), np.degrees(np.angle(ratio) - np.angle(ratio[0, 0]))


# ---- the prior -----------------------------------------------------------------------------------

def test_the_prior_is_the_covariance_of_the_drawn_axes(ring12):
    # The class's half-widths are uniform: variance half-width^2 / 3 along the axis and (transverse^2
    # + tilt^2) / 3 per across component, both times |d|^2. Channel 3 reads 5 % high (|d| = 1.05)
    # and channel 8 is tilted off the {P} axes, so the |d| scaling and the frame both count.
    _, d = ring12
    d = d.copy()
    d[2] *= 1.05
    d[7] = np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9])
    rng = np.random.default_rng(1)
    N = 40000
    draws = (draw_axes(rng, d, ONE_PCT, size=N) - d).reshape(N, -1)
    empirical = np.cov(draws, rowvar=False)
    prior = ONE_PCT.prior_covariance(d)
    # sampling error of a variance of uniforms: sqrt(0.8 / N) = 0.45 % relative; of a covariance of
    # uncorrelated ones: 1 / sqrt(N) = 0.5 % of the variances. 3 % is six of those; the draws'
    # second-order term (g times the across components) changes the across variance by s_a^2 = 3e-5
    scale = np.sqrt(np.outer(np.diag(prior), np.diag(prior)))
    assert np.max(np.abs(empirical - prior) / scale) < 0.03
    # block diagonal: channels independent
    assert np.all(prior[:3, 3:] == 0)
    # a perfect sensor has none, and a dead channel neither
    assert np.all(C.SensorClass(0, 0, 0).prior_covariance(d) == 0)
    assert np.all(ONE_PCT.axis_covariance(np.zeros(3)) == 0)


# ---- self-calibration ----------------------------------------------------------------------------

def test_self_calibration_lowers_the_translational_uncertainty(ring12, targets):
    r, d = ring12
    prior_amp, prior_phase = C.dof_uncertainty(C.Calibration.nominal(r, d, ONE_PCT), targets)
    patterns = C.calibration_patterns(targets, 0.5)
    post = C.posterior_covariance(r, d, ONE_PCT, patterns, SIGMA)
    post_amp, post_phase = C.dof_uncertainty(C.Calibration(r, d, post, ONE_PCT, "self"), targets)
    # Ax, Ay: the horizontal axis errors are seen by the rigid-body constraint (0.70 -> 0.43 %);
    # what stays is their common gain, which no rigid-body check can see (d -> c d, x -> x / c)
    assert np.all(post_amp[:, :2] < 0.7 * prior_amp[:, :2])
    assert np.all(post_phase[:, :2][1:] < 0.5 * prior_phase[:, :2][1:])
    # Az: its phase improves, but not its amplitude: on a coplanar ring a gain common to the vertical
    # channels scales az, alpha_x, alpha_y alone (a gauge but for the ring's 0.02 m height)
    assert np.all(post_phase[1:, 2] < 0.8 * prior_phase[1:, 2])
    assert np.all(post_amp[:, 2] <= prior_amp[:, 2] * (1 + 1e-9))
    assert np.all(post_amp <= prior_amp * (1 + 1e-9)) and np.all(post_phase <= prior_phase + 1e-12)
    # the posterior never exceeds the prior (data only add information)
    assert np.min(np.linalg.eigvalsh(ONE_PCT.prior_covariance(d) - post)) > -1e-15

    # the six-channel layout has no redundancy: the data cannot tell it anything
    p6 = model.load_platform()
    r6, d6 = p6.sensor_positions, p6.sensor_directions
    np.testing.assert_allclose(C.posterior_covariance(r6, d6, ONE_PCT, patterns, SIGMA),
                               ONE_PCT.prior_covariance(d6), rtol=0, atol=1e-9 * ONE_PCT.along_variance)
    # a non-coplanar layout (3 triaxial on 0.25 m, 1 above) sees the vertical gain too
    _, r3, d3 = sensors.CANDIDATES["3 triaxial + 1 above"](p6)
    none3 = sensors.capability(r3, d3, ONE_PCT, targets)
    self3 = sensors.capability(r3, d3, ONE_PCT, targets, calibration="self")
    assert self3["amplitude_pct"]["Az"] < 0.7 * none3["amplitude_pct"]["Az"]


def test_self_calibration_fits_and_its_posterior_covers_the_errors(ring12, targets):
    # THE coverage property: the true reconstruction errors of the targets, divided by the sigma
    # the calibration predicts, have an rms of 1, with the nominal axes (prior) and after the
    # self-calibration (posterior). 50 draws x 18 amplitudes (17 phases): an rms estimate from
    # pooled but correlated values; [0.7, 1.3] holds it at about 3 of its standard deviations
    # (1 / sqrt(2 x 50) = 0.1 for a single line-DOF).
    r, d = ring12
    rng = np.random.default_rng(2024)
    nominal = C.Calibration.nominal(r, d, ONE_PCT)
    sig_none = C.dof_uncertainty(nominal, targets)
    predicted = C.posterior_covariance(r, d, ONE_PCT, C.calibration_patterns(targets, 0.5), SIGMA)
    sig_pred = C.dof_uncertainty(C.Calibration(r, d, predicted, ONE_PCT, "self"), targets)
    z = {"none": ([], []), "self": ([], [])}
    with_exclusions = 0
    for _ in range(50):
        true = draw_axes(rng, d, ONE_PCT)
        cal = C.self_calibrate(r, d, ONE_PCT, identification_records(rng, r, true, targets), SIGMA)
        assert cal.method == "self" and cal.diagnostics["unobservable"] == 10
        # the fit explains the records to noise: chi2 per dof 1 +- sqrt(2 / 190) = 0.1 (300 draws:
        # mean 0.99, sd 0.11); 0.55..1.5 is 4 sd
        assert 0.55 < cal.diagnostics["residual_chi2_per_dof"] < 1.5
        with_exclusions += bool(cal.excluded)
        for key, c in (("none", nominal), ("self", cal)):
            amp_err, phase_err = true_errors(c, r, true, targets)
            amp_sig, phase_sig = C.dof_uncertainty(c, targets)
            z[key][0].append(amp_err / amp_sig)
            z[key][1].append((phase_err / np.where(phase_sig > 0, phase_sig, 1)).reshape(-1)[1:])
        if not cal.excluded:
            # the posterior at the estimate is the one predicted at the nominal axes (to the axes'
            # 1 % and the noise): the layout study may use the prediction
            amp_sig, phase_sig = C.dof_uncertainty(cal, targets)
            np.testing.assert_allclose(amp_sig, sig_pred[0], rtol=0.05)
    for key in ("none", "self"):
        for values in z[key]:
            rms = float(np.sqrt(np.mean(np.square(values))))
            assert 0.7 < rms < 1.3, (key, rms)
    # the self-calibration's errors are smaller than the nominal axes' on the horizontal translations
    assert np.all(sig_pred[0][:, :2] < 0.7 * sig_none[0][:, :2])
    # in-class channels are hardly ever excluded (a detection at 0.999 per channel: ~0.4 % of the
    # calibrations of this layout falsely drop one)
    assert with_exclusions <= 2


@pytest.mark.parametrize("bad", [3, 4])
def test_a_channel_five_percent_off_is_excluded(ring12, targets, bad):
    # channel 3 is tangential, 4 vertical; the others are drawn from the 1 % class. 5 % is 8.7
    # sigmas of the class's gain; part of it the data cannot attribute (the unobservable
    # directions spread it), what they can is beyond the 0.999 quantiles
    r, d = ring12
    rng = np.random.default_rng(bad)
    for _ in range(5):
        true = draw_axes(rng, d, ONE_PCT)
        true[bad - 1] = 1.05 * d[bad - 1] + (true[bad - 1] - d[bad - 1])
        cal = C.self_calibrate(r, d, ONE_PCT, identification_records(rng, r, true, targets), SIGMA)
        assert cal.excluded == (bad,), cal.diagnostics["exclusions"]
        assert cal.in_use == tuple(k for k in range(1, 13) if k != bad)
        assert f"channel {bad}:" in cal.diagnostics["exclusions"][0]
        # the excluded channel keeps its nominal axis and prior; the refit without it covers the rest
        np.testing.assert_array_equal(cal.direction[bad - 1], d[bad - 1])
        s = slice(3 * bad - 3, 3 * bad)
        np.testing.assert_array_equal(cal.covariance[s, s], ONE_PCT.axis_covariance(d[bad - 1]))
        amp_err, _ = true_errors(cal, r, true, targets)
        amp_sig, _ = C.dof_uncertainty(cal, targets)
        assert np.max(np.abs(amp_err / amp_sig)) < 4.5


def test_the_fit_recovers_a_noise_free_truth(ring12, targets):
    # Noise-free records (a 1e-9 sigma: the data's information dwarfs the prior wherever there is
    # any): the fit reproduces them, and the fitted axes differ from the truth only along the
    # directions the records cannot see, where the posterior is the prior. The error normalised by
    # the posterior is then chi-square-like with those 10 directions' dof (seen: 5..10); 40 is
    # beyond its 0.9999 quantile (35.6). An error left in an observed direction would count by
    # 1e8 or more.
    r, d = ring12
    rng = np.random.default_rng(5)
    true = draw_axes(rng, d, ONE_PCT)
    Y = identification_records(rng, r, true, targets, sigma=0.0)
    cal = C.self_calibrate(r, d, ONE_PCT, Y, 1e-9, iterations=20)
    assert cal.excluded == () and cal.diagnostics["iterations"] < 20
    assert cal.diagnostics["residual_chi2"] < 1e-3 * cal.diagnostics["residual_dof"]
    err = (cal.direction - true).reshape(-1)
    assert err @ np.linalg.pinv(cal.covariance, hermitian=True, rtol=1e-12) @ err < 40


# ---- what a calibration leaves in the DOF --------------------------------------------------------

def test_dof_uncertainty_is_the_linear_map_of_the_axis_covariance(ring12, targets):
    # brute force: draw delta_d from N(0, Sigma), reconstruct with the believed axes, take the
    # linearised relative amplitude Re(dx / x) and relative phase Im(dx / x) - Im(dx_11 / x_11).
    # Channels 2..12 in use with unequal weights, Sigma a full posterior; 20000 draws: the sample
    # sigma within 1.5 % (2 x 0.5 %), 10 % asked
    r, d = ring12
    rng = np.random.default_rng(3)
    Sigma = C.posterior_covariance(r, d, ONE_PCT, C.calibration_patterns(targets, 0.5), SIGMA)
    cal = C.Calibration(r, d, Sigma, ONE_PCT, "self", excluded=(1,))
    weights = rng.uniform(0.5, 2.0, 12)
    x = targets.copy()
    x[1, 4] = 0                                  # a DOF the second line does not drive
    amp, phase = C.dof_uncertainty(cal, x, weights=weights)
    use = np.arange(1, 12)
    W = np.diag(weights[use])
    S = rows(r[use], d[use])
    T = np.linalg.solve(S.T @ W @ S, S.T @ W)
    delta = rng.multivariate_normal(np.zeros(36), Sigma, size=20000).reshape(-1, 12, 3)
    dS = rows(np.tile(r[use], (len(delta), 1)), delta[:, use].reshape(-1, 3)).reshape(len(delta), 11, 6)
    dx = np.einsum("ij,njk,lk->nli", T, dS, x)                     # delta_x = T delta_S x
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = dx / x
        mc_amp = 100 * np.std(rel.real, axis=0)
        mc_phase = np.degrees(np.std(rel.imag - rel.imag[:, :1, :1], axis=0))
    finite = np.isfinite(amp)
    assert np.all(np.isnan(amp[1, 4])) and np.isnan(phase[1, 4]) and finite.sum() == 17
    np.testing.assert_allclose(amp[finite], mc_amp[finite], rtol=0.1)
    ok = finite.copy()
    ok[0, 0] = False
    np.testing.assert_allclose(phase[ok], mc_phase[ok], rtol=0.1)
    assert phase[0, 0] == 0
    # the same with a boolean mask, and with the weights over the channels in use only
    mask = np.ones(12, bool)
    mask[0] = False
    again = C.dof_uncertainty(C.Calibration(r, d, Sigma, ONE_PCT, "self"), x, in_use=mask, weights=weights[use])
    np.testing.assert_allclose(again[0], amp, rtol=1e-12)
    # a common phase per line changes nothing
    turned = C.dof_uncertainty(cal, x * np.exp(1j * np.array([0.3, -1.0, 2.0]))[:, None], weights=weights)
    np.testing.assert_allclose(turned[0], amp, rtol=1e-10)


# ---- the acquisition chain -----------------------------------------------------------------------

def test_chain_response_is_a_delay_times_a_butterworth():
    T, N = 1e-4, 2.0
    H = C.chain_response(4000.0, 0.0, T, 4000.0, 2)
    assert abs(H) == pytest.approx(2 ** -0.5, rel=1e-12)            # -3 dB at the cut-off
    assert np.angle(H) == pytest.approx(-np.pi / 2, abs=1e-12)       # order 2: -90 deg there
    f = np.array([1.0, 40.0, 60.0, 100.0, 1000.0])
    delay = C.chain_response(f, N, T, 0.0, 2)                       # no filter: the delay alone
    np.testing.assert_allclose(np.abs(delay), 1, rtol=1e-14)
    np.testing.assert_allclose(np.angle(delay), -2 * np.pi * f * N * T, rtol=1e-12)
    np.testing.assert_allclose(C.chain_response(f, N, T, 4000.0, 0), delay, rtol=1e-14)
    f = np.geomspace(10, 20000, 25)
    for order in (1, 2, 3, 4, 5):
        b, a = signal.butter(order, 2 * np.pi * 4000.0, analog=True)
        _, h = signal.freqs(b, a, worN=2 * np.pi * f)
        np.testing.assert_allclose(C.chain_response(f, 0.0, T, 4000.0, order), h, rtol=1e-10)
        np.testing.assert_allclose(C.chain_response(f, N, T, 4000.0, order), h * delay_at(f, N, T), rtol=1e-10)


def delay_at(f, N, T):
    return np.exp(-2j * np.pi * f * N * T)


def test_chain_uncertainty():
    f = np.array([40.0, 60.0, 100.0])
    T = 1e-4
    # a delay known to +-0.5 sample: no amplitude error, a relative phase sigma of
    # 360 (f_j - f_1) T 0.5 / sqrt(3) deg
    amp, phase = C.chain_uncertainty(f, 2.0, T, 4000.0, 2, 0.5, 0.0)
    np.testing.assert_allclose(amp, 0, atol=1e-9)
    np.testing.assert_allclose(phase, 360 * (f - f[0]) * T * 0.5 / np.sqrt(3), rtol=1e-6)
    # a cut-off known to +-5 %: against the brute-force spread of the true responses
    amp, phase = C.chain_uncertainty(f, 2.0, T, 4000.0, 2, 0.0, 5.0)
    fc = 4000.0 * np.linspace(0.95, 1.05, 2001)
    ratio = np.array([C.chain_response(f, 2.0, T, c, 2) for c in fc]) / C.chain_response(f, 2.0, T, 4000.0, 2)
    np.testing.assert_allclose(amp, 100 * np.std(np.abs(ratio), axis=0), rtol=0.02)
    rel = np.angle(ratio) - np.angle(ratio[:, :1])
    np.testing.assert_allclose(phase[1:], np.degrees(np.std(rel, axis=0))[1:], rtol=0.02)
    assert phase[0] == 0


# ---- the file ------------------------------------------------------------------------------------

def test_a_calibration_file_reads_back(tmp_path, ring12, targets):
    r, d = ring12
    rng = np.random.default_rng(9)
    true = draw_axes(rng, d, ONE_PCT)
    true[4] *= 1.05
    cal = C.self_calibrate(r, d, ONE_PCT, identification_records(rng, r, true, targets), SIGMA)
    assert cal.excluded == (5,)
    path = tmp_path / "calib.toml"
    C.write_calibration(cal, path)
    assert os.listdir(tmp_path) == ["calib.toml"]                  # the temporary file is gone
    back = C.read_calibration(path)
    for name in ("position_m", "direction", "covariance"):
        np.testing.assert_array_equal(getattr(back, name), getattr(cal, name))
    assert (back.method, back.excluded, back.sensor_class) == ("self", (5,), ONE_PCT)
    assert back.diagnostics == cal.diagnostics
    assert path.read_text().startswith("# 6-MVP accelerometer calibration")
    # a nominal one, rewritten in place
    C.write_calibration(C.Calibration.nominal(r, d, ONE_PCT), path)
    assert C.read_calibration(path).method == "none" and C.read_calibration(path).excluded == ()


@pytest.mark.parametrize("change, field, expected", [
    (lambda t: t.replace("direction = [\n  [0.0, 1.0, 0.0],", "direction = [\n  [0.0, 1.0],"),
     "direction", "12 rows of 3 finite numbers"),
    (lambda t: t.replace('method = "none"', 'method = "guess"'), "method", '"none" or "self" or "file"'),
    (lambda t: t.replace("excluded = []", "excluded = [13]"), "excluded", "1-based channels 1..12"),
    (lambda t: t.replace("sensitivity_tolerance = 0.01", "sensitivity_tolerance = -0.01"),
     "sensor_class.sensitivity_tolerance", "a finite number >= 0"),
    (lambda t: t.replace("covariance = [\n  [", "covariance = [\n  [nan, "), "covariance", "36 rows of 36"),
    (lambda t: t.replace("position_m =", "positions ="), "position_m", "present"),
    (lambda t: t + "[broken\n", None, "not a valid TOML file"),
])
def test_a_malformed_file_names_itself_and_the_field(tmp_path, ring12, change, field, expected):
    r, d = ring12
    path = tmp_path / "calib.toml"
    C.write_calibration(C.Calibration.nominal(r, d, ONE_PCT), path)
    text = path.read_text()
    changed = change(text)
    assert changed != text
    path.write_text(changed)
    with pytest.raises(ValueError) as info:
        C.read_calibration(path)
    message = str(info.value)
    assert message.startswith(f"{path}: " + (f"{field}: " if field else ""))
    assert expected in message and (field is None or "got" in message)


# ---- the layouts' capability ---------------------------------------------------------------------

def test_the_capability_study(targets):
    platform = model.load_platform()
    rows_ = sensors.capability_study(platform, ONE_PCT, targets)
    assert [r["layout"] for r in rows_] == list(sensors.CANDIDATES)
    assert all(r["channels"] <= 12 for r in rows_)
    by = {r["layout"]: r for r in rows_}
    # no redundancy, nothing to self-calibrate
    assert by["default"]["self"]["amplitude_pct"] == pytest.approx(by["default"]["none"]["amplitude_pct"], rel=1e-9)
    # K_SYSTEMATIC sigma (a campaign's coverage factor of a systematic term), the max over the lines
    r12 = by["recommended"]
    p12 = model.load_platform(nSensors=12)
    amp, _ = C.dof_uncertainty(C.Calibration.nominal(p12.sensor_positions, p12.sensor_directions, ONE_PCT), targets)
    assert r12["none"]["amplitude_pct"]["Ax"] == pytest.approx(K_SYSTEMATIC * amp[:, 0].max(), rel=1e-12)
    # a wider circle verifies the rotations better; self-calibration the horizontal translations
    wide, narrow = by["4 triaxial, 0.30 m"]["none"], by["4 triaxial"]["none"]
    assert wide["amplitude_pct"]["Arx"] < narrow["amplitude_pct"]["Arx"] / 2
    for r in rows_[1:]:
        assert r["self"]["amplitude_pct"]["Ax"] < r["none"]["amplitude_pct"]["Ax"]
    text = sensors.format_capability(rows_, tolerance=(1.0, 1.0))
    assert "recommended (nSensors = 12)" in text and "*: not verifiable at +-1 % / +-1 deg" in text
    # the default layout cannot verify any DOF to 1 % / 1 deg with 1 % sensors (Ax: 2.6 %, the
    # rotations tens of percent); with 0.2 % sensors its translations it can, its rotations not
    default_line = next(line for line in text.splitlines() if line.startswith("default"))
    assert default_line.count("*") == 6
    fine = sensors.format_capability(sensors.capability_study(platform, C.SensorClass(0.002, 0.002, 0.1), targets))
    cells = next(line for line in fine.splitlines() if line.startswith("default")).split()[-6:]
    assert [c.endswith("*") for c in cells] == [False] * 3 + [True] * 3


def test_the_command_prints_the_capability(capsys):
    assert tools.sensors_main(["--class", "0.002", "0.002", "0.1", "--scenario", "trial2", "--tolerance", "1", "1"]) == 0
    out = capsys.readouterr().out
    assert "capability with the targets of trial2" in out and "sensitivity +-0.2 %" in out
