"""The stepped-sine survey (issue 25): the [stepped] format, its profile, and a short survey through
the real command line (the fmpy master, the Controller and SimplifiedPlant FMUs, the writer)."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mvp import scenario as scen
from mvp import stepped
from mvp.paths import SCENARIOS_DIR

SURVEY = SCENARIOS_DIR / "survey-stepped.toml"


def _short_survey(tmp_path: Path) -> Path:
    """survey-stepped with three listed steps and short timing: 0.1 s windows (3, 6 and 15 periods),
    0.2 s settling, 0.1 s ramps, the noise check, the identification and up to 3 updates per step,
    windows at most doubled (13 s simulated in all)."""
    text = SURVEY.read_text()
    for old, new in (('name = "survey-stepped"', 'name = "short-survey"'),
                     ("start_Hz = 20.0\nstop_Hz = 200.0\nsteps_per_octave = 6\n", "frequencies_Hz = [30.0, 60.0, 150.0]\n"),
                     ("window_s = 1.0 ", "window_s = 0.1 "), ("settle_s = 0.5", "settle_s = 0.2"),
                     ("ramp_s = 0.25", "ramp_s = 0.1"), ("max_iterations = 6", "max_iterations = 3"),
                     ("ident_level = 0.5", "ident_level = 0.5\nwindow_max_factor = 2")):
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "short-survey.toml"
    path.write_text(text)
    return path


def test_a_short_survey_through_the_command_line_meets_its_tolerance_at_every_step(tmp_path, simplified_fmu,
                                                                                  controller_fmu):
    path, out = _short_survey(tmp_path), tmp_path / "results"
    r = subprocess.run([sys.executable, "-m", "mvp", "simulate", str(path), "--out", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    run = out / "short-survey" / "latest"
    assert {p.name for p in run.iterdir()} >= {"summary.json", "table.txt", "steps.csv", "stepped_profile.png"}
    s = json.loads((run / "summary.json").read_text())
    assert s["status"] in ("converged", "max-iterations") and s["steps_done"] == 3
    survey = scen.load(path).stepped
    assert [e["frequency_Hz"] for e in s["steps"]] == [30.0, 60.0, 150.0]
    tol_a, tol_p = survey.amplitude_tolerance_pct, survey.phase_tolerance_deg
    for k, e in enumerate(s["steps"]):
        # each step's targets are the profile at its frequency, and the master judged it against them
        amp, phase = stepped.profile_at(survey, e["frequency_Hz"])
        np.testing.assert_allclose(e["target_amplitude"], amp, rtol=1e-9)
        np.testing.assert_allclose(e["target_phase_deg"], phase, atol=1e-9)
        assert isinstance(e["iterations"], int) and 0 <= e["iterations"] <= 3
        assert e["iterations"] == e["acquisitions"][-1]["iteration"]
        # the acceptance, on the master's true phasors of the plant's motion
        assert e["true_max_amplitude_error_pct"] < tol_a and e["true_max_phase_error_deg"] < tol_p, e
        assert e["true_max_amplitude_error_pct"] == pytest.approx(max(abs(v) for v in e["true_amplitude_error_pct"]
                                                                      if v is not None))
        # converged means the controller's own measurement fell below its early-stop tolerance
        if e["status"] == "converged":
            assert e["max_amplitude_error_pct"] < 0.3 and e["max_phase_error_deg"] < 0.15
    assert [v["overall"] for v in s["verdict"]["true"]] == ["met"]
    rows = (run / "steps.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * 6 and rows[0].startswith("step,frequency_Hz")
    assert "true, 3 of 3 steps: 1 % / 0.5 deg: MET" in r.stdout.strip().splitlines()[-1]
    assert "150" in (run / "table.txt").read_text()


def _survey_data(**stepped_table) -> dict:
    import tomllib
    data = tomllib.loads(SURVEY.read_text())
    data["stepped"].update(stepped_table)
    return data


def _bp(f, amp=(0.05,) * 6, phase=(0,) * 6):
    return {"frequency_Hz": f, "amplitude": list(amp), "phase_deg": list(phase)}


BAD = [
    ({"frequencies_Hz": [20.0, 40.0]}, "stepped.frequencies_Hz", "either frequencies_Hz or start_Hz"),
    ({"stop_Hz": 10.0}, "stepped.stop_Hz", "above start_Hz"),
    ({"steps_per_octave": 48}, "stepped.steps_per_octave", "distinct once rounded"),
    ({"steps_per_octave": True}, "stepped.steps_per_octave", "steps per octave"),
    ({"amplitude_tolerance_pct": 0}, "stepped.amplitude_tolerance_pct", "a percentage > 0"),
    ({"spacing": "log"}, "stepped.spacing", "no such field"),
    ({"breakpoint": []}, "stepped.breakpoint", "one or more [[breakpoint]]"),
    ({"breakpoint": [_bp(20.0), _bp(20.0)]}, "stepped.breakpoint[2].frequency_Hz", "above the previous"),
    ({"breakpoint": [_bp(20.0), _bp(100.0)]}, "stepped.breakpoint", "spanning every step"),
    ({"breakpoint": [_bp(20.0), _bp(200.0, amp=(0.05, 0.05, 0, 0.05, 0.05, 0.05))]},
     "stepped.breakpoint[2].amplitude", "Az > 0 here"),
    ({"breakpoint": [_bp(20.0, amp=(0,) * 6), _bp(200.0, amp=(0,) * 6)]}, "stepped.breakpoint[1].amplitude",
     "non-zero Ax"),
    ({"breakpoint": [_bp(20.0, amp=(0.05,) * 5)]}, "stepped.breakpoint[1].amplitude", "6 numbers"),
    ({"breakpoint": [_bp(20.0, phase=(400,) * 6)]}, "stepped.breakpoint[1].phase_deg", "from -360 to 360"),
]


@pytest.mark.parametrize("table, field, expected", BAD, ids=[b[1] + ":" + b[2][:16] for b in BAD])
def test_bad_stepped_fields_are_named_with_what_was_expected(table, field, expected):
    with pytest.raises(scen.ScenarioError) as info:
        scen.parse(_survey_data(**table), SURVEY)
    message = str(info.value)
    assert info.value.field == field and expected in message and str(SURVEY) in message, message
    assert "\n" not in message


@pytest.mark.parametrize("change, field, expected", [
    (lambda d: d.update(line=[{"frequency_Hz": 40.0, "amplitude": [0.02] * 6, "phase_deg": [0] * 6}]), "line",
     "no [[line]] tables beside [stepped]"),
    (lambda d: (d["stepped"].clear(), d["stepped"].update(frequencies_Hz=[20.0, 22.5], breakpoint=[_bp(20.0)])),
     "stepped.frequencies_Hz", "whole number of periods"),
    (lambda d: (d["stepped"].clear(), d["stepped"].update(frequencies_Hz=[40.0, 20.0], breakpoint=[_bp(20.0)])),
     "stepped.frequencies_Hz", "increasing order"),
    (lambda d: (d["stepped"].clear(), d["stepped"].update(frequencies_Hz=[20.0, 6000.0], breakpoint=[_bp(20.0)])),
     "stepped.frequencies_Hz", "below the Nyquist frequency 5000 Hz"),
    (lambda d: d["stepped"].pop("start_Hz"), "stepped.start_Hz", "this field (it is missing)"),
])
def test_bad_step_lists_and_tables_are_named(change, field, expected):
    data = _survey_data()
    change(data)
    with pytest.raises(scen.ScenarioError) as info:
        scen.parse(data, SURVEY)
    assert info.value.field == field and expected in str(info.value), str(info.value)


def test_the_survey_scenario_and_its_profile():
    sc = scen.load("survey-stepped")
    s = sc.stepped
    # 20 * 2^(k/6) up to 200 Hz and 200 Hz itself, rounded to the 1 s window's 1 Hz
    assert s.n_steps == 21 and s.frequencies_Hz[0] == 20.0 and s.frequencies_Hz[-1] == 200.0
    assert all(abs(f - n) <= 0.5 for f, n in zip(s.frequencies_Hz, s.nominal_frequencies_Hz))
    assert s.nominal_frequencies_Hz[6] == pytest.approx(40.0) and s.nominal_frequencies_Hz[1] == pytest.approx(
        20 * 2 ** (1 / 6))
    assert (s.amplitude_tolerance_pct, s.phase_tolerance_deg) == (1.0, 0.5)
    assert sc.lines == (scen.step_line(s, 0),) and scen.step_scenario(sc, 20).lines[0].frequency_Hz == 200.0
    # at a breakpoint, its values as written
    assert scen.step_scenario(sc, 20).lines[0].amplitude == (0.1, 0.1, 0.1, 0.08, 0.08, 0.08)
    # between two: amplitude a power law (log-log), phase linear in log f
    a, p = stepped.profile_at(s, math.sqrt(63.0 * 200.0))
    np.testing.assert_allclose(a, np.sqrt(np.array([0.05, 0.05, 0.08, 0.05, 0.05, 0.08])
                                          * np.array([0.1, 0.1, 0.1, 0.08, 0.08, 0.08])))
    np.testing.assert_allclose(p, (np.array([0, 20, 40, 60, 30, 20]) + np.array([0, 30, 60, 90, 45, 30])) / 2)
    a, _ = stepped.profile_at(s, np.array([20.0, 40.0]))
    assert a.shape == (2, 6) and a[1, 2] == pytest.approx(0.05 * (40 / 20) ** (math.log(0.08 / 0.05) / math.log(63 / 20)))


def test_every_step_is_preflighted_and_a_refusal_names_the_step(tmp_path, simplified_fmu, controller_fmu, capsys):
    """A profile whose last step asks more than the force limit allows is refused before anything
    runs, by `check` as by `simulate`, the message naming the step and its frequency."""
    from mvp.cli import main
    text = SURVEY.read_text().replace('name = "survey-stepped"', 'name = "too-strong"')
    text = text.replace("start_Hz = 20.0\nstop_Hz = 200.0\nsteps_per_octave = 6\n", "frequencies_Hz = [20.0, 200.0]\n")
    text = text.replace("amplitude = [0.1, 0.1, 0.1, 0.08, 0.08, 0.08]", "amplitude = [50, 50, 50, 40, 40, 40]")
    path = tmp_path / "too-strong.toml"
    path.write_text(text)
    for verb in (["check"], ["simulate", "--out", str(tmp_path / "results")]):
        assert main([verb[0], str(path), *verb[1:]]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and str(path) in err and "at step 2 of 2 (200 Hz)" in err, err
        assert "force" in err, err
    assert not list((tmp_path / "results").glob("too-strong/2*"))          # no run folder: nothing ran


@pytest.mark.parametrize("verb", ["compare", "ssp", "composite"])
def test_tools_of_one_campaign_refuse_a_survey(verb):
    """A tool that runs, packages or compares one fixed-line campaign would take the survey's first
    step alone: it refuses in one line, exit 2, naming the field."""
    r = subprocess.run([sys.executable, "-m", "mvp", verb, "survey-stepped"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "field 'stepped'" in r.stderr and "python -m mvp simulate" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
