"""Redundant accelerometers and their health check (issue "trust the measurement").

With more than six channels the controller fits the six DOF by least squares and checks every
channel against the others at every window with the drive on (modelica/MVP/Controller.mo,
"The accelerometers"; its float64 twin :func:`mvp.control_law.sensor_check`). Here:

- the float64 law against linear plants whose *mounted* sensors differ from the controller's
  calibration (a 5 % sensitivity error, a 2 % one, a 1 deg tilt, a dead channel), with trial2's
  noise: which channel is blamed, when, and what the campaign reaches with it excluded;
- the false-alarm rate of the check on sound sensors;
- the noise-limited final error of trial2 with the recommended twelve channels against six:
  lower by the factor the layouts' noise amplification predicts (1/sqrt(2));
- the Controller FMU against its twin, and on saturated and non-finite channels.

Detection threshold (the FMU's defaults): a channel is inconsistent when its apparent error, the
relative error of that channel alone that explains its residual, exceeds sensorTolPct = 0.5 %
(above the noise, below a 1 deg tilt), and its residual power exceeds residualLimit^2 = 16
times what the noise check measured through the same fit. At trial2's noise (0.71e-3 m/s2 rms
per sample, 1 s windows) the residual noise of a channel is about 1e-5 m/s2 against signals of
0.02-0.06 m/s2: the noise gives apparent errors of 0.05-0.2 %, a 2 % sensitivity error shows as 2 %,
a 1 deg tilt as 0.6-4 % (1.7 % of the acceleration across the axis, over the one along it): both are
found at the first acquisition.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from oracles import control_law as law
from mvp import scenario_values
from mvp import model
from mvp.paths import built_fmu
from plant_variants import TS, _zoh
from test_controller_support import ControllerFMU, controller_parameters, run_loop

TRIAL2_NOISE_RMS = 7.1e-4     # m/s2 per sample: 1e-5 (m/s2)/sqrt(Hz) over 5 kHz (scenario trial2)
FREQS = np.array([40.0, 60.0, 100.0])
AMP = np.array([[0.02] * 6, [0.03] * 6, [0.05, 0.05, 0.03, 0.02, 0.03, 0.04]])
PHASE = np.array([[0, 10, 30, 45, 20, 10], [10, 20, 30, 45, 50, 60], [45] * 6], float)
PAYLOAD = dict(payloadMass=10.0, payloadInertia=np.array([0.0264, 0.0264, 0.050]), payloadComHeight=0.040)


def layout(platform: model.Platform, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions and directions of the first ``n`` channels of the Modelica defaults."""
    return (np.asarray(platform.values["sensorPosition"], float)[:n],
            np.asarray(platform.values["sensorDirection"], float)[:n])


def sensor_rows(positions: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """S: channel k reads d_k . (a + alpha x p_k) (d_k's length: its sensitivity)."""
    return np.hstack([directions, np.cross(positions, directions)])


def tilted(direction: np.ndarray, position: np.ndarray, deg: float) -> np.ndarray:
    """``direction`` rotated by ``deg`` about the channel's radial line (as the scenario's faults)."""
    u = np.array([position[0], position[1], 0.0])
    u /= np.linalg.norm(u)
    a = np.radians(deg)
    return direction * np.cos(a) + np.cross(u, direction) * np.sin(a) + u * (u @ direction) * (1 - np.cos(a))


class MountedPlant:
    """The linear trial2 plant read by its *mounted* sensors (``S_mounted``, n x 6) with white
    noise of ``rms`` on every channel; ``truth`` keeps the true 6-DOF acceleration of every tick."""

    def __init__(self, platform: model.Platform, S_mounted: np.ndarray, rms: float, seed: int):
        M, C, K = model.mass_matrix(platform), model.damping_matrix(platform), model.stiffness_matrix(platform)
        J = model.jacobian(platform)
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((6, 6)), np.eye(6)], [-Minv @ K, -Minv @ C]])
        B = np.vstack([np.zeros((6, 6)), Minv @ J.T])
        out = np.vstack([S_mounted, np.eye(6)])
        self.inner = _zoh(A, B, out @ A[6:, :], out @ B[6:, :], TS)
        self.n, self.rms = len(S_mounted), rms
        self.rng = np.random.default_rng(seed)
        self.truth: list[np.ndarray] = []

    def run(self, u: np.ndarray) -> np.ndarray:
        y = self.inner.run(u)
        self.truth.append(y[:, self.n:])
        return y[:, :self.n] + self.rms * self.rng.standard_normal((len(y), self.n))

    def step(self, u: np.ndarray) -> np.ndarray:
        """One tick: the inner plant's direct recursion (run's vectorised path costs a dozen filter
        calls for one row; the two agree to rounding), the same noise draws as :meth:`run`'s."""
        y = self.inner.step(np.asarray(u, float))
        self.truth.append(y[None, self.n:])
        return y[:self.n] + self.rms * self.rng.standard_normal(self.n)

    def true_accel(self) -> np.ndarray:
        """(ticks, 6), row k - 1 the true acceleration read at tick k."""
        return np.vstack(self.truth)


@pytest.fixture(scope="module")
def trial2_models(platform):
    """(the plant: trial2's 10 kg payload; the controller's model: the same, damping zero)."""
    return (model.Platform({**platform.values, **PAYLOAD}),
            model.Platform({**platform.values, **PAYLOAD, "legDamping": 0.0}))


def settings(controller_model: model.Platform, S_calibrated: np.ndarray, **overrides) -> law.LawSettings:
    """trial2's controller (scenarios/trial2.toml) with ``S_calibrated`` as its layout."""
    values = dict(sample_period_s=TS, line_freq_hz=FREQS, target_amp=AMP, target_phase_deg=PHASE,
                  force_per_accel=np.array([model.frf_force_per_accel(controller_model, f) for f in FREQS]),
                  sensor_matrix=S_calibrated, gain=1.0, max_iterations=3, amp_tol_pct=0.0, phase_tol_deg=0.0,
                  force_limit_n=20.0, initial_ramp_time_s=1.5, ramp_time_s=0.5, settle_time_s=1.0,
                  window_time_s=1.0, noise_windows=8)
    values.update(overrides)
    return law.LawSettings(**values)


def ticks_for(s: law.LawSettings) -> int:
    """Enough ticks for the noise check, F0 and every update at the longest windows."""
    windows = sum(min(2 ** j, s.window_max_factor) for j in range(1, s.max_iterations + 1)) + 1
    per_level = s.samples(s.ramp_time_s) + s.samples(s.settle_time_s) + 1
    patterns = 6 * (per_level + s.window_samples) if s.identification else 0
    return (s.check_windows * s.window_samples + 2 + s.samples(s.initial_ramp_time_s) + s.samples(s.settle_time_s)
            + windows * s.window_samples + s.max_iterations * per_level + patterns + 10)


def true_errors(run: law.LawRun, plant: MountedPlant, s: law.LawSettings, ev: law.Evaluation):
    """The true amplitude (%) and phase (deg) errors of the window evaluated by ``ev``."""
    n = s.window_samples * ev.window_factor
    ticks = np.arange(ev.tick - n, ev.tick)
    clock = law.phasors(plant.true_accel()[ticks - 1], law.line_phases(ticks, s.cycles, s.window_samples))
    measured = law.relative_phase(clock, s.target_phase_deg)
    amp = law.amplitude_errors_pct(np.abs(measured), s.target_amp)
    phase = law.phase_errors_deg(np.degrees(np.angle(measured)), s.target_phase_deg, s.target_amp)
    return float(np.abs(amp).max()), float(np.abs(phase).max())


def campaign(trial2_models, n_channels: int, seed: int, mount=None, **overrides):
    """trial2 in float64 with ``n_channels`` of the default layout; ``mount(k, d, p)`` gives the
    mounted direction of channel k (0-based) from its calibrated one. Returns (run, plant, settings)."""
    plant_model, controller_model = trial2_models
    positions, directions = layout(plant_model, n_channels)
    mounted = np.array([mount(k, d, p) if mount else d for k, (d, p) in enumerate(zip(directions, positions))])
    plant = MountedPlant(plant_model, sensor_rows(positions, mounted), TRIAL2_NOISE_RMS, seed)
    s = settings(controller_model, sensor_rows(positions, directions), **overrides)
    return law.simulate(s, plant, ticks_for(s)), plant, s


def test_a_channel_5pct_off_is_named_at_the_first_acquisition_and_trial2_reaches_its_targets(trial2_models):
    """Channel 7 of the twelve reads 5 % high: the first window with the drive on (F0's) blames
    it and excludes it; the other channels are never blamed; the true acceleration is within
    3 % / 1 deg after trial2's three iterations (the exclusion costs 1/12 of the redundancy)."""
    run, plant, s = campaign(trial2_models, 12, seed=1, mount=lambda k, d, p: 1.05 * d if k == 6 else d)
    tick, first, excluded = run.sensor_checks[0]
    assert run.evaluations[0].tick == tick            # the first check is F0's window
    assert first.blamed == 7 and excluded
    # the apparent error of the faulty channel is its sensitivity error (to the noise and the 1 - h_kk
    # of an 11-channel fit: within 0.5 % of 5 %)
    assert first.apparent_pct[6] == pytest.approx(5.0, abs=0.5)
    assert run.sensor_warnings == 1 and run.suspect_channel == 7
    assert list(run.sensor_in_use) == [True] * 6 + [False] + [True] * 5
    assert run.final_state == law.FINISHED
    amp, phase = true_errors(run, plant, s, run.evaluations[-1])
    assert amp < 3.0 and phase < 1.0, (amp, phase)
    # with the check off (tolerance beyond 5 %), the same campaign keeps the channel and misses
    blind, blind_plant, s_blind = campaign(trial2_models, 12, seed=1, mount=lambda k, d, p: 1.05 * d if k == 6 else d,
                                           sensor_tol_pct=50.0)
    assert blind.sensor_warnings == 0
    amp_blind, _ = true_errors(blind, blind_plant, s_blind, blind.evaluations[-1])
    assert amp_blind > 2 * amp


@pytest.mark.parametrize("fault", ["sensitivity 2 %", "misalignment 1 deg", "dead"])
def test_each_channel_with_a_small_fault_is_found_at_trial2_noise(trial2_models, fault):
    """A 2 % sensitivity error or a 1 deg tilt of any one of the twelve channels (or a dead one,
    reading only noise) is blamed on that channel at F0's window (the drive's first
    acquisition), with trial2's noise."""
    def mount_for(bad):
        if fault.startswith("sensitivity"):
            return lambda k, d, p: 1.02 * d if k == bad else d
        if fault == "dead":
            return lambda k, d, p: 0.0 * d if k == bad else d
        return lambda k, d, p: tilted(d, p, 1.0) if k == bad else d
    found = []
    for bad in range(12):
        run, _, _ = campaign(trial2_models, 12, seed=10 + bad, mount=mount_for(bad), max_iterations=0,
                             noise_windows=4)
        found.append(run.sensor_checks[0][1].blamed)
    assert found == list(range(1, 13))


def test_sound_channels_are_not_blamed(trial2_models):
    """No fault, twelve channels, trial2's noise: over 6 campaigns (15 windows with the drive on
    each, 1080 channel-windows of 3 lines) no channel is blamed; the scores are noise sized (the
    largest below the limit of 16, their mean near 1)."""
    scores = []
    for seed in range(6):
        run, _, _ = campaign(trial2_models, 12, seed=100 + seed)
        assert run.sensor_warnings == 0
        scores += [c.score for _, c, _ in run.sensor_checks]
    scores = np.array(scores)
    print(f"\nsound channels: {scores.size} channel-windows, score mean {scores.mean():.3f}, largest {scores.max():.2f}")
    assert scores.max() < 16.0
    # each score is the residual power over its noise's: a chi-square of 2 x 3 degrees of freedom
    # over its mean, so the mean of 1080 is 1 within a few hundredths, but the noise estimate,
    # from 8 windows, is itself uncertain by about 1/sqrt(8 x 6) = 14 %, shared by a channel's scores
    # (and 12 channels only): 0.7 .. 1.3
    assert 0.7 < scores.mean() < 1.3


def test_twelve_channels_lower_the_noise_limited_error_by_the_predicted_factor(trial2_models):
    """trial2 with the rig identified first (identification = 1: the model error is gone, so the
    errors left are the noise's) and four iterations: the RMS of the true complex errors over the
    line-DOFs, the iterations after F0 and 8 seeds, with the recommended twelve channels against
    the default six. The layouts' noise amplification predicts 1/sqrt(2) = 0.707 on every DOF
    (python -m mvp sensors). Over 24 seeds (MVP_SENSOR_SEEDS=24) the ratio is 0.73 (modelica/README.md);
    resampling those 24 runs, 8 seeds give it with a standard deviation of about 0.06, so
    0.707 +- 0.18 (3 sigma)."""
    seeds = range(500, 500 + int(os.environ.get("MVP_SENSOR_SEEDS", "8")))
    mean_square = {}
    for n in (6, 12):
        squares = []
        for seed in seeds:
            run, plant, s = campaign(trial2_models, n, seed=seed, max_iterations=4, identification=1)
            assert run.sensor_warnings == 0
            for ev in run.evaluations[1:5]:
                ticks = np.arange(ev.tick - s.window_samples * ev.window_factor, ev.tick)
                clock = law.phasors(plant.true_accel()[ticks - 1], law.line_phases(ticks, s.cycles, s.window_samples))
                error = (law.relative_phase(clock, s.target_phase_deg) - s.target_phasors) / s.target_amp
                squares.append(np.mean(np.abs(error) ** 2))
        mean_square[n] = float(np.mean(squares))
    ratio = np.sqrt(mean_square[12] / mean_square[6])
    print(f"\nnoise-limited true error RMS: 6 channels {100 * np.sqrt(mean_square[6]):.3f} %, 12 channels "
          f"{100 * np.sqrt(mean_square[12]):.3f} %, ratio {ratio:.3f} (predicted {np.sqrt(0.5):.3f})")
    assert abs(ratio - np.sqrt(0.5)) < 0.18, (mean_square, ratio)


# ---- the Controller FMU ------------------------------------------------------------------------

#: sim-table4's lines (50 and 80 Hz: 5 and 8 periods a window) with short phases: a 2-window noise
#: check, F0 and two updates (2.2 s at most: the windows may double once noise sized)
FAST = dict(settleTime=0.2, windowTime=0.1, rampTime=0.2, initialRampTime=0.2, maxIterations=2, noiseWindows=2)
FAST_TICKS = int(round(2.3 / TS))


def fast_settings(S: np.ndarray, params: dict, platform: model.Platform) -> law.LawSettings:
    n = params["nLines"]
    freqs = np.asarray(params["lineFreq"][:n], float)
    return law.LawSettings(
        sample_period_s=TS, line_freq_hz=freqs, target_amp=np.asarray(params["targetAmp"][:6 * n]).reshape(n, 6),
        target_phase_deg=np.asarray(params["targetPhase"][:6 * n], float).reshape(n, 6),
        force_per_accel=np.array([model.frf_force_per_accel(platform, f) for f in freqs]), sensor_matrix=S,
        settle_time_s=params["settleTime"], window_time_s=params["windowTime"], ramp_time_s=params["rampTime"],
        initial_ramp_time_s=params["initialRampTime"], max_iterations=params["maxIterations"],
        amp_tol_pct=params["ampTolPct"], phase_tol_deg=params["phaseTolDeg"], noise_windows=params["noiseWindows"])


def test_fmu_names_and_excludes_the_channel_like_its_twin(platform):
    """Twelve channels, channel 7 reading 5 % high, noise: the FMU blames channel 7 at F0's window,
    says so in its log (channel, position, apparent error, what it did), excludes it, and its
    apparent errors and measured errors follow the float64 law (single precision: 1e-3 of the
    faulty channel's 5 %; the measured errors to 0.01 % and 0.005 deg)."""
    positions, directions = layout(platform, 12)
    S = sensor_rows(positions, directions)
    mounted = directions.copy()
    mounted[6] *= 1.05
    params = controller_parameters(**FAST, nSensors=12)
    n = FAST_TICKS
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0, ctrl.messages
        _, acquisitions, state = run_loop(ctrl, MountedPlant(platform, sensor_rows(positions, mounted), 3e-4, 5), n)
        warnings, suspect = ctrl.integer("sensorWarnings"), ctrl.integer("suspectChannel")
        in_use, status = ctrl.reals("sensorInUse", 12), ctrl.reals("sensorStatus", 12)
        apparent = ctrl.reals("sensorErrPct", 12)
        messages = [m for _, _, m in ctrl.messages]
    run = law.simulate(fast_settings(S, params, platform), MountedPlant(platform, sensor_rows(positions, mounted),
                                                                        3e-4, 5), n)
    assert (warnings, suspect) == (1, 7) and run.suspect_channel == 7
    assert list(in_use) == [1.0] * 6 + [0.0] + [1.0] * 5 and status[6] == 2.0
    logged = [m for m in messages if m.startswith("sensor channel 7 ")]
    assert len(logged) == 1 and "excluded" in logged[0] and "apparent error 4." in logged[0], messages
    first = run.sensor_checks[0][1]
    assert run.sensor_checks[0][0] == run.evaluations[0].tick and first.blamed == 7
    assert apparent[6] == 0.0           # channel 7 is no longer checked: 0 after the exclusion
    assert len(acquisitions) >= 3 and state == law.FINISHED == run.final_state
    for acq, ev in zip(acquisitions[:3], run.evaluations[:3]):
        np.testing.assert_allclose(acq.amp_err_pct, ev.amp_err_pct, rtol=0, atol=0.01)
        np.testing.assert_allclose(acq.phase_err_deg, ev.phase_err_deg, rtol=0, atol=0.005)


class Dropout:
    """``inner`` whose channel ``channel`` (1-based) reads ``value`` from tick ``first`` on."""

    def __init__(self, inner, channel: int, first: int, value: float):
        self.inner, self.channel, self.first, self.value, self.k = inner, channel, first, value, 0

    def step(self, u):
        y = self.inner.step(u)
        self.k += 1
        if self.k >= self.first:
            y = y.copy()
            y[self.channel - 1] = self.value
        return y


@pytest.mark.parametrize("n_sensors, value", [(12, np.nan), (12, 1e6), (6, np.nan)])
def test_a_dead_channel_is_excluded_at_once_with_redundancy_and_stops_the_run_without(platform, n_sensors, value):
    """A channel that turns NaN (a drop-out) or reads beyond sensorRange (saturated) during F0's
    settling: with twelve channels it is excluded at that tick (status 3, the log names it) and the
    campaign goes on to its last iteration; with the six of the default layout nothing determines
    the six DOF any more: sensorProblem = 1 and the next evaluation stops (state 7)."""
    first = int(round((2 * 0.1 + 0.2 + 0.1) / TS))     # in the settling of F0
    positions, directions = layout(platform, n_sensors)
    plant = Dropout(MountedPlant(platform, sensor_rows(positions, directions), 3e-4, 6), 3, first, value)
    params = controller_parameters(**FAST, nSensors=n_sensors)
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0, ctrl.messages
        _, acquisitions, state = run_loop(ctrl, plant, FAST_TICKS)
        status, problem = ctrl.reals("sensorStatus", 12), ctrl.integer("sensorProblem")
        messages = [m for _, _, m in ctrl.messages]
    assert state == (law.FINISHED if n_sensors == 12 else law.STOPPED_OTHER), messages
    assert status[2] == 3.0
    assert any(m.startswith("sensor channel 3 read a sample beyond sensorRange") for m in messages), messages
    assert problem == (1 if n_sensors == 6 else 0)
    if n_sensors == 12:
        assert len(acquisitions) >= 3 and np.all(np.isfinite([a.max_amp_err_pct for a in acquisitions]))


# ---- the campaign: scenarios through the fmpy master, plant FMU and controller FMU --------------

def _true_max_errors(record, scenario):
    from mvp.report import record_errors
    return record_errors(record, np.array([ln.amplitude for ln in scenario.lines]),
                         np.array([ln.phase_deg for ln in scenario.lines]), "true")


def test_trial2_sensor_fault_campaign_names_the_channel_and_reaches_3pct_1deg_true():
    """scenarios/trial2-sensor-fault.toml: SimplifiedPlant with twelve channels, channel 7 mounted
    5 % high ([[sensors.fault]]), the controller told the nominal layout. F0's acquisition already
    uses eleven channels (channel 7 excluded at that window), the outcome message and summary
    name it, and the true acceleration is within 3 % / 1 deg after the three iterations."""
    from mvp import scenario as sc
    from mvp.cosim.fmpy_master import run_closed_loop
    s = sc.load("trial2-sensor-fault")
    result = run_closed_loop(s)
    assert result.outcome.status == "max-iterations", result.outcome.message
    assert "accelerometer channel 7" in result.outcome.message
    sensors = result.run["controller_report"]["sensors"]
    assert sensors["suspect_channel"] == 7 and sensors["excluded"] == [7] and sensors["warnings"] == 1
    first = result.records[0]
    assert first.iteration == 0 and 7 not in first.sensors_in_use and len(first.sensors_in_use) == 11
    amp, phase = (np.abs(e).max() for e in _true_max_errors(result.records[-1], s))
    assert amp < 3.0 and phase < 1.0, (amp, phase)


# ---- the scenario's [sensors] table --------------------------------------------------------

def _with_sensors(tmp_path, table: str, extra: str = ""):
    from mvp import scenario as sc
    from mvp.paths import SCENARIOS_DIR
    text = (SCENARIOS_DIR / "trial2.toml").read_text().replace('name = "trial2"', 'name = "mine"')
    text = text.replace("[plant.parameters]\n", "[plant.parameters]\n" + extra) + "\n" + table
    path = tmp_path / "mine.toml"
    path.write_text(text)
    return lambda: sc.load(path)


@pytest.mark.parametrize("table, field", [
    ("[sensors]\nchannels = 13\n", "sensors.channels"),
    ("[sensors]\nchannels = 12\nexcluded = [1, 2, 3, 4, 5, 6, 7]\n", "sensors.excluded"),
    ("[sensors]\nchannels = 6\ndirection = [[0, 1, 0]]\n", "sensors.direction"),
    ("[sensors]\nchannels = 12\n[[sensors.fault]]\nchannel = 13\ngain = 1.05\n", "sensors.fault[1].channel"),
    ("[sensors]\nchannels = 12\n[[sensors.fault]]\nchannel = 7\ngain = -1\n", "sensors.fault[1].gain"),
    ("[sensors]\nchannels = 12\naction = \"ignore\"\n", "sensors.action"),
])
def test_a_bad_sensors_table_is_refused_naming_the_field(tmp_path, table, field):
    from mvp.scenario import ScenarioError
    load = _with_sensors(tmp_path, table)
    with pytest.raises(ScenarioError) as err:
        load()
    assert err.value.field == field and "mine.toml" in str(err.value)


def test_the_sensors_table_sets_both_fmus_and_the_faults_only_the_plant(tmp_path, platform):
    """channels -> nSensors of plant and controller; a fault's gain and tilt (about the channel's
    radial line) change the plant's direction only; excluded -> the controller's sensorEnabled."""
    from mvp import scenario as sc
    s = _with_sensors(tmp_path, "[sensors]\nchannels = 12\nexcluded = [3]\naction = \"warn\"\n"
                                "[[sensors.fault]]\nchannel = 8\ngain = 1.02\ntilt_deg = 1.0\n")()
    plant, ctrl = scenario_values.plant_start_values(s), scenario_values.controller_start_values(s)
    assert plant["nSensors"] == ctrl["nSensors"] == 12
    positions, directions = layout(platform, 12)
    mounted = 1.02 * tilted(directions[7], positions[7], 1.0)
    np.testing.assert_allclose([plant[f"sensorDirection[8,{j}]"] for j in (1, 2, 3)], mounted, rtol=0, atol=1e-15)
    assert not any(k.startswith("sensorDirection") for k in ctrl)
    assert ctrl["sensorEnabled[3]"] == 0.0 and ctrl["sensorEnabled[4]"] == 1.0 and ctrl["sensorAction"] == 0
    # the accelerometer parameters belong to the table when there is one
    clash = _with_sensors(tmp_path, "[sensors]\nchannels = 12\n", extra="nSensors = 12\n")
    with pytest.raises(sc.ScenarioError) as err:
        clash()
    assert err.value.field == "plant.parameters.nSensors"
