"""The closed-loop swept sine (issue 25): the [sweep] format, the SweepController FMU's single-precision
sweep clock against the float64 oracle (tests/oracles/sweep_clock.py), the H table from an FRF, and short
sweeps through the modes via the real command line (the fmpy master, the SweepController and
SimplifiedPlant FMUs)."""
import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from mvp import scenario as scen
from mvp import sweep_values
from mvp.cosim import campaign, swept
from mvp.cosim.instance import Instance
from mvp.paths import SCENARIOS_DIR, built_fmu
from oracles import sweep_clock
from test_scenario import _dumps

SWEEP = SCENARIOS_DIR / "sweep-2oct.toml"


@pytest.fixture(scope="module")
def sweep_fmu() -> Path:
    path = built_fmu("SweepController")
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make fmus` (make test does)")
    return path


def _short_sweep(tmp_path: Path, name: str = "short-sweep", **sweep) -> Path:
    """sweep-2oct from 14 to 24 Hz at 8 oct/min (5.8 s, across the modes at 16.7-19.8 Hz), H from the
    controller's model with the plant's damping (the simplified plant's own H: no pretest FRF to
    measure, so the test stays short), ``sweep`` replacing [sweep] fields."""
    data = tomllib.loads(SWEEP.read_text())
    data["name"] = name
    data["sweep"].update({"start_Hz": 14.0, "stop_Hz": 24.0, "rate_oct_per_min": 8.0, "h_source": "model", **sweep})
    data["controller"]["model"]["legDamping"] = 300.0
    data["simulation"]["stop_time_s"] = 8.0
    path = tmp_path / f"{name}.toml"
    path.write_text(_dumps(data))
    return path


def test_a_short_sweep_through_the_modes_meets_its_bands_through_the_command_line(tmp_path, simplified_fmu,
                                                                                   sweep_fmu):
    path, out = _short_sweep(tmp_path), tmp_path / "results"
    r = subprocess.run([sys.executable, "-m", "mvp", "simulate", str(path), "--out", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    run = out / "short-sweep" / "latest"
    assert {p.name for p in run.iterdir()} >= {"summary.json", "table.txt", "series.npz", "sweep_profile.png"}
    s = json.loads((run / "summary.json").read_text())
    sw, spec = s["sweep"], scen.load(path).sweep
    # the sweep's own ending (the SweepController's state table, not the Controller's), exit code 0
    assert s["status"] in ("completed", "completed-with-warnings") and "controller state completed" in s["message"]
    assert (sw["start_Hz"], sw["stop_Hz"], sw["rate_oct_per_min"]) == (14.0, 24.0, 8.0)
    # the acceptance (5 % / 3 deg) on the plant's true motion, and no block beyond the abort band
    assert sw["true_max_amplitude_error_pct"] < spec.amplitude_tolerance_pct
    assert sw["true_max_phase_error_deg"] < spec.phase_tolerance_deg
    assert sw["max_amplitude_error_pct"] < spec.abort_amplitude_pct[0] and sw["blocks_beyond_abort"] == 0
    assert s["verdict"]["true"]["met"]
    # the blocks: periods of the drive lasting >= block_s, centre frequencies across the sweep, judged
    # from a tenth of an octave in; the maxima are those of the series' errors
    with np.load(run / "series.npz") as z:
        f, true_amp_err = z["frequency_Hz"], z["true_amplitude_error_pct"]
        assert z["measured_phase_error_deg"].shape == (len(f), 6)
    assert np.all(np.diff(f) > 0) and f[0] < 14.2 and f[-1] > 23.5
    assert sw["blocks"] == len(f) and 60 < len(f) < 120          # 5.8 s of blocks of 0.05 to 0.07 s
    judged = f >= 14.0 * 2 ** 0.1
    assert sw["true_max_amplitude_error_pct"] == pytest.approx(np.abs(true_amp_err[judged]).max())
    assert "true: 5 % / 3 deg MET" in (run / "table.txt").read_text()


def test_a_sweeps_endings_are_read_from_its_own_model(sweep_fmu):
    """SweepController.mo's state table gives a sweep's endings (4, 5: completed; both good endings),
    the Controller's its own; a plan takes the table of its controller FMU's modelName."""
    from mvp import contract
    t = contract.SWEEP_STATES
    assert t.terminal == {4: "completed", 5: "completed-with-warnings", 6: "force-limit", 7: "stopped",
                          11: "aborted"}
    assert t.states[3].name == "sweeping" and t.states[8].name == "disabled" and 8 not in t.terminal
    assert contract.CONTROLLER_STATES.terminal[4] == "converged"
    assert {"completed", "completed-with-warnings"} <= set(campaign.GOOD_ENDINGS)
    assert "aborted" not in campaign.GOOD_ENDINGS
    assert campaign.plan(scen.load(SWEEP)).states is t
    assert campaign.plan(scen.load(SCENARIOS_DIR / "trial2.toml")).states is contract.CONTROLLER_STATES
    with pytest.raises(ValueError, match="MVP_SimplifiedPlant"):
        contract.controller_states("MVP_SimplifiedPlant")


def test_a_sweep_beyond_its_abort_band_ramps_down_and_ends_aborted(tmp_path, simplified_fmu, sweep_fmu):
    """Bands far inside the noise: the first block of the sweep aborts it and the drive ramps down
    over ramp_s before the run ends (the master's own loop, in this process)."""
    from mvp import swept_report
    from mvp.cosim import fmpy_master
    sc = scen.load(_short_sweep(tmp_path, "abort-sweep", warning_amplitude_pct=0.01, abort_amplitude_pct=0.01))
    p = campaign.plan(sc)
    result = fmpy_master.run_closed_loop(sc, p.plant, plan=p)
    assert result.outcome.status == "aborted"
    sweep_starts = sc.controller.initial_ramp_s + sc.controller.settle_s
    assert sweep_starts < result.outcome.simulated_time_s < sweep_starts + 0.2 + sc.controller.ramp_s
    force = np.abs(result.series.leg_force_N)
    ramp = int(round(sc.controller.ramp_s / p.step_s))
    peak = force[-ramp - 2000:-ramp].max()
    assert force[-1].max() == 0.0 and force[-ramp // 20:].max() < 0.01 * peak      # ramped to zero
    entry = swept_report.sweep_entry(sc, swept.analyse(p, result.series))
    assert entry["first_beyond_abort"]["frequency_Hz"] < 14.1 and entry["blocks_beyond_abort"] >= 1
    # the FMU's clock as the master logged it (row n: tick n), against the float64 oracle up to the
    # aborting block's last tick (the FMU's clock stops there; the oracle's sweeps on)
    z = result.series.sweep_clock
    ck = sweep_clock.clock(p, len(z))
    judged = np.flatnonzero(z[:, 3] > 0.5)
    assert len(judged) == entry["blocks"] == 1 and entry["blocks_beyond_abort"] == 1    # the first judged aborts
    n = judged[-1] + 1
    np.testing.assert_allclose(z[:n, 0], ck.frequency_Hz[:n], rtol=1e-6)
    assert np.abs(np.angle(np.exp(1j * (z[:n, 1] - ck.phase[:n])))).max() < 2e-3
    # blocks: a float32 wrap may fall a tick from the float64 one, never more
    assert np.abs(z[:n, 2] - ck.block[:n]).max() <= 1 and np.mean(z[:n, 2] != ck.block[:n]) < 1e-3
    # the judged block: the drive fully up on its every tick, the sweep running at its end
    last = z[:n, 2] == z[n - 1, 2]
    assert ck.full[:n][last].all() and ck.sweeping[n - 1]


def test_the_fmus_single_precision_clock_follows_the_masters_float64_one(sweep_fmu, tmp_path):
    """The FMU's frequency (from the tick count) and phase (accumulated, wrapped) against the float64
    oracle, over a whole 10-200 Hz sweep at 60 oct/min (4.3 s): the frequency to
    1e-6 of itself, the phase to 2e-3 rad (float's rounding of theta + dtheta, accumulated)."""
    data = tomllib.loads(SWEEP.read_text())
    data["name"] = "clock-sweep"
    # no plant: the response reads 0, so bands and gain keep the sweep going (nothing to correct)
    data["sweep"].update({"rate_oct_per_min": 60.0, "h_source": "model", "gain": 1e-9,
                          "abort_amplitude_pct": 1e5, "warning_amplitude_pct": 1e5, "abort_phase_deg": 1e5,
                          "warning_phase_deg": 1e5})
    data["simulation"]["stop_time_s"] = 7.0
    path = tmp_path / "clock-sweep.toml"
    path.write_text(_dumps(data))
    p = campaign.plan(scen.load(path))
    n_rows = int(round(6.5 / p.step_s))
    ck = sweep_clock.clock(p, n_rows)
    reads = np.arange(500, n_rows, 500)          # every 50 ms
    f_fmu, theta_fmu, states = [], [], []
    with Instance("controller", p.controller_fmu, p.controller_values) as inst:
        t = 0.0
        for k in reads:
            inst.step(t, k * p.step_s - t)
            t = k * p.step_s
            f_fmu.append(inst.get_reals(["sweepFreq"])[0])
            theta_fmu.append(inst.get_reals(["sweepPhase"])[0])
            states.append(inst.get_integers(["state"])[0])
    assert 3 in states and p.states.terminal[states[-1]] == "completed"      # it swept and completed
    np.testing.assert_allclose(f_fmu, ck.frequency_Hz[reads], rtol=1e-6)
    dphase = np.angle(np.exp(1j * (np.array(theta_fmu) - ck.phase[reads])))
    assert np.abs(dphase).max() < 2e-3, np.abs(dphase).max()


def test_the_fmus_tracking_filter_measures_a_known_response(sweep_fmu, tmp_path):
    """The FMU's single-precision block fit and errors on accelerometer signals made in float64 from
    a known 6-DOF response on the master's clock: the profile with Ay 2 % high and Az 1.5 deg late,
    at 10 Hz while the drive is held there (the blocks are evaluated, the bands not yet applied)."""
    from mvp import model
    p = campaign.plan(scen.load(_short_sweep(tmp_path, "fit-sweep", start_Hz=10.0, stop_Hz=12.0)))
    ticks = int(round(1.2 / p.step_s))
    ck = sweep_clock.clock(p, ticks + 1)
    layout = {k: v for k, v in p.controller_values.items() if k.startswith(("sensorPosition[", "sensorDirection["))}
    S = model.sensor_matrix(model.load_platform(p.controller_fmu, **layout))
    amp, phase = p.scenario.sweep.profile(10.0)
    injected = amp * np.array([1, 1.02, 1, 1, 1, 1]) * np.exp(1j * np.radians(phase - np.array([0, 0, 1.5, 0, 0, 0])))
    names = [f"sensorAccel[{k + 1}]" for k in range(len(S))]
    with Instance("controller", p.controller_fmu, p.controller_values) as inst:
        for n in range(1, ticks + 1):           # the tick at t_n reads the sample of t_n
            a = (injected * np.exp(1j * ck.phase[n])).imag
            inst.set_reals(dict(zip(names, S @ a)))
            inst.step((n - 1) * p.step_s, p.step_s)
        measured = inst.get_reals([f"measAmp[{d + 1}]" for d in range(6)])
        amp_err = inst.get_reals([f"ampErrPct[{d + 1}]" for d in range(6)])
        phase_err = inst.get_reals([f"phaseErrDeg[{d + 1}]" for d in range(6)])
        assert inst.get_integers(["blocks"])[0] >= 6 and inst.get_reals(["blockFreq"])[0] == 10.0
    # single precision over 1000-sample blocks: 4e-6 of the amplitude, 2e-4 deg measured; 5x that allowed
    np.testing.assert_allclose(measured, np.abs(injected), rtol=2e-5)
    np.testing.assert_allclose(amp_err, [0, 2.0, 0, 0, 0, 0], atol=2e-3)
    np.testing.assert_allclose(phase_err, [0, 0, -1.5, 0, 0, 0], atol=2e-3)


def test_the_h_table_from_an_frf_spans_the_sweep_and_inverts_it():
    f = np.arange(2.0, 202.0, 2.0)
    rng = np.random.default_rng(0)
    G = rng.normal(size=(len(f), 6, 6)) + 1j * rng.normal(size=(len(f), 6, 6)) + 5 * np.eye(6)
    freqs, H = sweep_values.frf_table(f, G, 10.0, 200.0)
    assert freqs[0] == 10.0 and freqs[-1] == 200.0 and len(freqs) <= sweep_values.TABLE_CAPACITY
    assert np.all(np.diff(np.log2(freqs))[:-1] >= sweep_values.TABLE_SPACING_OCT - 1e-9) or np.all(np.diff(freqs) >= 2.0)
    i = int(np.flatnonzero(f == freqs[5])[0])
    np.testing.assert_allclose(H[5] @ G[i], np.eye(6), atol=1e-10)
    with pytest.raises(ValueError, match="do not span"):
        sweep_values.frf_table(f, G, 1.0, 200.0)


def _data(**sweep) -> dict:
    data = tomllib.loads(SWEEP.read_text())
    data["sweep"].update(sweep)
    return data


@pytest.mark.parametrize("change, field, expected", [
    ({"stop_Hz": 5.0}, "sweep.stop_Hz", "a frequency above start_Hz"),
    ({"rate_Hz_per_s": 1.0}, "sweep.rate_Hz_per_s", "either rate_oct_per_min"),
    ({"rate_oct_per_min": 0.01}, "sweep.rate_oct_per_min", "less than 1500 s"),
    ({"h_source": "measured"}, "sweep.h_source", "or an frf.npz"),
    ({"law": "pid"}, "sweep.law", "proportional"),
    ({"abort_amplitude_pct": 2.0}, "sweep.abort_amplitude_pct", "at least warning_amplitude_pct"),
    ({"warning_phase_deg": [1, 2, 3]}, "sweep.warning_phase_deg", "6 numbers"),
    ({"gain": 3.0}, "sweep.gain", "2"),
    ({"start_Hz": 5.0}, "sweep.breakpoint", "spanning the sweep"),
])
def test_a_bad_sweep_field_is_named_with_the_file_and_what_was_expected(change, field, expected):
    with pytest.raises(scen.ScenarioError) as info:
        scen.parse(_data(**change), SWEEP)
    text = str(info.value)
    assert str(SWEEP) in text and field in text and expected in text, text


@pytest.mark.parametrize("key, value", [("update_law", "secant"), ("gain", 1.0), ("window_max_factor", 2)])
def test_a_sweep_s_controller_takes_only_what_the_sweep_reads(key, value):
    data = _data()
    data["controller"][key] = value
    with pytest.raises(scen.ScenarioError) as info:
        scen.parse(data, SWEEP)
    text = str(info.value)
    assert str(SWEEP) in text and f"controller.{key}" in text and "a swept sine's [controller]" in text, text
    with pytest.raises(scen.ScenarioError, match=r"controller.max_iterations \(--max-iterations\)"):
        scen.load(SWEEP).with_overrides(max_iterations=3)
    assert scen.load(SWEEP).with_overrides(stop_time_s=140.0).controller.window_s == 1.0     # the default


def test_lines_beside_a_sweep_and_a_short_time_limit_are_refused():
    data = _data()
    data["line"] = [{"frequency_Hz": 40.0, "amplitude": [0.01] * 6, "phase_deg": [0] * 6}]
    with pytest.raises(scen.ScenarioError, match="no \\[\\[line\\]\\] tables beside \\[sweep\\]"):
        scen.parse(data, SWEEP)
    data = _data()
    data["simulation"]["stop_time_s"] = 100.0
    with pytest.raises(scen.ScenarioError, match="simulation.stop_time_s.*at least the sweep's 131.6"):
        scen.parse(data, SWEEP)


def test_the_sweep_s_duration_and_frequency_follow_the_rate():
    s = scen.load(SWEEP).sweep
    assert s.duration_s == pytest.approx(60 * math.log2(20) / 2)
    assert s.frequency_at(30.0) == pytest.approx(20.0)           # one octave in 30 s
    assert s.frequency_at(1e3) == 200.0


def test_block_errors_take_the_fixed_lines_conventions():
    # per block relative to its own Ax; a DOF without a target has no error (NaN, as the fixed
    # lines' report gives), not 0 %; the phase wraps to (-180, 180]
    from mvp import report
    from mvp.cosim.swept import block_errors
    amplitude = np.array([[1.0, 2.0, 0.0, 1.0, 1.0, 1.0], [1.0, 2.0, 0.0, 1.0, 1.0, 1.0]])
    phase = np.array([[0.0, 30.0, 0.0, 0.0, 0.0, 0.0], [10.0, 40.0, 0.0, 10.0, 10.0, 10.0]])
    achieved = amplitude * np.array([1.0, 1.01, 1.0, 0.98, 1.0, 1.0])
    relative = phase + np.array([0.0, 0.5, 0.0, 180.0, -1.0, 0.0])
    turn = np.array([[20.0], [-70.0]])                 # each block's own reference phase
    A = achieved * np.exp(1j * np.radians(relative + turn))
    amp_err, phase_err = block_errors(A, amplitude, phase)
    np.testing.assert_allclose(amp_err[:, [0, 1, 3]], [[0.0, 1.0, -2.0]] * 2, atol=1e-12)
    np.testing.assert_allclose(phase_err[:, [0, 1, 3, 4]], [[0.0, 0.5, 180.0, -1.0]] * 2, atol=1e-9)
    assert np.isnan(amp_err[:, 2]).all() and np.isnan(phase_err[:, 2]).all()
    assert report.max_abs(amp_err) == pytest.approx(2.0)
