"""What each failure of a campaign gives: a one-line message, the right exit code, and a results
folder that says what happened (never "running"; ``latest`` only for a run that stepped; no
temporary files left).

Every case runs the real CLI (``python -m mvp``) in a child process; the interruption cases send
real signals to it, either from this test or, for an exact moment (start-up, after the last
iteration, while writing figures), from a wrapper that sends the child its own SIGINT there.
"""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from mvp.paths import REPO, SCENARIOS_DIR

from test_scenario import _dumps

ENV = {**os.environ, "PYTHONPATH": str(REPO / "python"), "PYTHONUNBUFFERED": "1"}


def quick_toml(tmp_path: Path, name: str = "quick", *, iterations: int = 1, noise: bool = False,
               edit=None) -> Path:
    """trial2 with a short campaign (0.3 s ramps and settling, 0.1 s windows) as a file."""
    data = tomllib.loads((SCENARIOS_DIR / "trial2.toml").read_text())
    data["name"] = name
    data["controller"].update(max_iterations=iterations, initial_ramp_s=0.3, ramp_s=0.3, settle_s=0.3,
                              window_s=0.1)
    data["controller"].pop("noise_windows", None)       # no noise check: the campaign starts at once
    data["simulation"]["stop_time_s"] = 0.8 + 0.7 * iterations
    if not noise:
        data.pop("noise", None)
    if edit is not None:
        edit(data)
    path = tmp_path / f"{name}.toml"
    path.write_text(_dumps(data))
    return path


def mvp(*args, timeout: float = 300, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mvp", *map(str, args)], capture_output=True, text=True,
                          env=ENV, timeout=timeout, **kw)


def one_line_error(r: subprocess.CompletedProcess) -> str:
    """The CLI's message: no traceback, starts with "mvp: "."""
    assert "Traceback" not in r.stderr, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("mvp: ")]
    assert lines, r.stderr
    return lines[0]


def runs(out: Path, name: str = "quick") -> list[Path]:
    base = out / name
    return sorted(p for p in base.iterdir() if p.is_dir() and not p.is_symlink()) if base.exists() else []


def summary(run: Path) -> dict:
    return json.loads((run / "summary.json").read_text())        # standard JSON: no NaN, no Infinity


def no_temporaries(out: Path) -> None:
    left = [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    assert not left, left


# ---------------------------------------------------------------------------
# 4, 10: refused before stepping, exit 2, the same verdict from check


@pytest.mark.parametrize("edit, args, words", [
    (lambda d: d["controller"].setdefault("model", {}).update(payloadMass=-1.0), (), "payloadMass"),
    (lambda d: d["line"][0].update(amplitude=[100.0] * 6), (), "forceLimit"),
    (None, ("--plant", "Controller"), "plant's interface"),
    (None, ("--seed", "-1"), "seed"),
    (None, ("--stop-time", "nan"), "stop"),
    (None, ("--stop-time", "0"), "stop"),
    (None, ("--max-iterations", "1000"), "max_iterations"),
    (None, ("--log-decimation", "0"), "--log-decimation"),
])
def test_rejected_before_stepping(tmp_path, simplified_fmu, controller_fmu, edit, args, words):
    path = quick_toml(tmp_path, edit=edit)
    out = tmp_path / "results"
    r = mvp("simulate", path, "--out", out, "--no-plots", *args)
    assert r.returncode == 2, r.stdout + r.stderr
    assert words in one_line_error(r)
    assert not (out / "quick" / "latest").exists()
    for run in runs(out):                                     # a folder, if any, says why
        assert summary(run)["status"] == "error"
    if not args or args[0] == "--plant":                      # scenario-level: check says the same
        c = mvp("check", path, *args)
        assert c.returncode == 2 and words in one_line_error(c)


def test_out_on_a_file_and_plant_not_an_fmu(tmp_path, simplified_fmu, controller_fmu):
    path = quick_toml(tmp_path)
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    r = mvp("simulate", path, "--out", a_file)
    assert r.returncode == 2 and "--out" in one_line_error(r)
    r = mvp("simulate", path, "--out", tmp_path / "res", "--plant", a_file)
    assert r.returncode == 2 and "not an FMU" in one_line_error(r)


def test_check_runs_the_fmus_own_checks(tmp_path, simplified_fmu, controller_fmu):
    bad = quick_toml(tmp_path, "bad", edit=lambda d: d["plant"].setdefault("parameters", {}).update(
        legStiffness=-5.0))
    r = mvp("check", bad)
    assert r.returncode == 2
    assert "legStiffness" in one_line_error(r)


# ---------------------------------------------------------------------------
# 3: libcosim with an FMU that fails initialisation is an FMU error, not SIGABRT


def test_libcosim_with_an_fmu_that_fails_initialisation(tmp_path, simplified_fmu, controller_fmu):
    path = quick_toml(tmp_path, edit=lambda d: d["controller"].setdefault("model", {}).update(payloadMass=-1.0))
    r = mvp("simulate", path, "--out", tmp_path / "res", "--master", "libcosim")
    assert r.returncode == 2, (r.returncode, r.stderr)           # not -6 (SIGABRT)
    assert "terminate called" not in r.stderr
    assert "payloadMass" in one_line_error(r)


# ---------------------------------------------------------------------------
# 5, 7, 10: long limits, silent divergence, standard JSON


def test_a_day_long_time_limit_costs_what_the_campaign_costs(tmp_path, simplified_fmu, controller_fmu):
    path = quick_toml(tmp_path, edit=lambda d: d["simulation"].update(stop_time_s=86400.0))
    out = tmp_path / "res"
    r = mvp("simulate", path, "--out", out, "--no-plots")
    assert r.returncode == 0, r.stderr
    s = summary(runs(out)[0])
    assert s["status"] == "max-iterations" and s["simulated_time_s"] < 10


def test_check_warns_when_the_limit_is_shorter_than_the_campaign(tmp_path, simplified_fmu, controller_fmu):
    path = quick_toml(tmp_path, iterations=3, edit=lambda d: d["simulation"].update(stop_time_s=1.5))
    r = mvp("check", path)
    assert r.returncode == 0, r.stderr
    assert "warning" in r.stdout and "stop_time_s" in r.stdout


def test_growing_errors_end_diverged_with_a_nonzero_exit(tmp_path, simplified_fmu, controller_fmu):
    path = quick_toml(tmp_path, iterations=4, edit=lambda d: d["controller"].update(gain=2.0, update_law="fixed"))
    out = tmp_path / "res"
    r = mvp("simulate", path, "--out", out, "--no-plots")
    s = summary(runs(out)[0])
    assert r.returncode == 1 and s["status"] == "diverged", (s["status"], s["message"])
    assert "grew" in s["message"]


def test_a_saturated_adc_is_counted_and_the_run_fails(tmp_path, simplified_fmu, controller_fmu):
    path = quick_toml(tmp_path, iterations=3, noise=True,
                      edit=lambda d: d["noise"].update(adc_full_scale=1e-6))
    out = tmp_path / "res"
    r = mvp("simulate", path, "--out", out, "--no-plots")
    s = summary(runs(out)[0])
    assert s["adc_clipped_samples"] > 0
    assert s["adc_clipped_channels"][0]["fraction"] > 0.5 and "sensorAccel[" in s["message"]   # which, how often
    assert "clipped" in r.stderr
    assert r.returncode != 0 and s["status"] not in ("max-iterations", "converged"), s["status"]


# ---------------------------------------------------------------------------
# 1, 2: signals


WRAPPER = """
import os, signal, sys
import {module} as target
original = target.{function}
def interrupted(*args, **kwargs):
    {before}
    os.kill(os.getpid(), signal.SIGINT)
    return original(*args, **kwargs)
target.{function} = interrupted
from mvp.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("where, module, function, before", [
    ("start-up", "mvp.cosim.campaign", "preflight", "pass"),
    ("stepping begins", "mvp.writer", "RunWriter.started", "pass"),
    ("after the last iteration", "mvp.cosim.campaign", "judge", "pass"),
    ("writing the figures", "mvp.plots", "write_all", "pass"),
])
def test_ctrl_c_at_any_moment(tmp_path, simplified_fmu, controller_fmu, where, module, function, before):
    path = quick_toml(tmp_path)
    out = tmp_path / "res"
    mod, _, attr = function.rpartition(".")
    code = WRAPPER.format(module=module + (f".{mod}" if False else ""), function=function, before=before)
    if mod:                                   # a method: patch it on its class
        code = code.replace(f"target.{function}", f"target.{mod}.{attr}")
    r = subprocess.run([sys.executable, "-c", code, "simulate", str(path), "--out", str(out)],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert r.returncode == 130, (where, r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    assert "interrupted" in one_line_error(r) or "interrupted" in r.stdout
    no_temporaries(out)
    for run in runs(out):
        s = summary(run)
        assert s["status"] == "interrupted", (where, s["status"])
    if where == "start-up":
        assert not runs(out) and not (out / "quick" / "latest").exists()
    if where == "writing the figures":
        assert "the campaign had ended: max-iterations" in s["message"]


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        out += [int(x) for x in text]
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = Path(f"/proc/{pid}/stat").read_text().split()[2] if Path(f"/proc/{pid}/stat").exists() else "X"
    return state not in ("Z", "X")


# SIGTERM and SIGHUP during a rig run, and signals while the adapter waits on a stalled or
# connecting rig: tests/test_adapter_interrupts.py (the runs at once, serially)


# ---------------------------------------------------------------------------
# 8, 9: listing and paths


def test_list_names_a_broken_scenario_and_lists_the_rest(tmp_path, monkeypatch, capsys):
    import shutil
    from mvp import cli, scenario
    for name in ("trial1", "trial2"):
        shutil.copy(SCENARIOS_DIR / f"{name}.toml", tmp_path)
    (tmp_path / "broken.toml").write_text("name = 'broken'\n[plant\n")
    monkeypatch.setattr(scenario, "SCENARIOS_DIR", tmp_path)
    code = cli.main(["list"])
    out, err = capsys.readouterr()
    assert "trial1" in out and "trial2" in out
    assert "broken.toml" in err
    assert code == 2


def test_a_path_is_a_path_and_a_name_is_a_name(tmp_path):
    r = mvp("check", "mydir/trial2")
    assert r.returncode == 2 and "mydir/trial2" in one_line_error(r)
    bad = quick_toml(tmp_path, edit=lambda d: d.update(name=".."))
    r = mvp("check", bad)
    assert r.returncode == 2 and "name" in one_line_error(r)


def _record(p, iteration, amplitude_error_pct, phase_error_deg, phase_ci_deg):
    """An acquisition whose first nonzero line-DOF is off by the given errors (the rest on target),
    with the given 95 % phase interval everywhere (and 0.5 % on the amplitudes)."""
    import numpy as np
    from mvp.records import IterationRecord
    amp, ph = p.target_amplitude.astype(float).copy(), p.target_phase_deg.astype(float).copy()
    k = np.flatnonzero(amp.ravel() > 0)[1]              # not line 1's Ax, the phases' reference
    amp.flat[k] *= 1 + amplitude_error_pct / 100
    ph.flat[k] += phase_error_deg
    return IterationRecord(iteration, 1.0 + iteration, 3, amp, ph, amplitude_ci_pct=np.full(amp.shape, 0.5),
                           phase_ci_deg=np.full(amp.shape, phase_ci_deg))


def test_an_error_that_moves_within_the_noise_is_not_divergence(simplified_fmu, controller_fmu):
    # iteration 2's phase error 1.6 deg against the best before, 0.5 deg: diverged by 1.5 x and the
    # paper's 1 deg, but only if the noise (+-u, 95 %, on each) cannot explain the 1.1 deg
    # between them, i.e. if sqrt(2) u < 1.1 deg
    from mvp import scenario as scen
    from mvp.cosim import campaign
    from mvp.records import Outcome
    p = campaign.plan(scen.load("trial2"), campaign.resolve_plant("simplified"))
    ended = Outcome(status="max-iterations", message="controller state finishedIterations (5)")
    for u, status in ((1.0, "max-iterations"), (0.7, "diverged")):
        records = [_record(p, 0, 20.0, 10.0, u), _record(p, 1, 1.0, 0.5, u), _record(p, 2, 1.2, 1.6, u)]
        assert campaign.judge(ended, records, p).status == status, u
    # without intervals on the records the scenario's noise model gives them: trial2's 1 s windows
    # are known to well under 1 deg, so the same 1.1 deg is divergence there
    bare = [dataclasses.replace(r, amplitude_ci_pct=None, phase_ci_deg=None)
            for r in (_record(p, 0, 20.0, 10.0, 0), _record(p, 1, 1.0, 0.5, 0), _record(p, 2, 1.2, 1.6, 0))]
    margin = campaign.noise_margins(bare[-1], p)[1]
    assert 0.1 < margin.max() < 1.0
    assert campaign.judge(ended, bare, p).status == "diverged"
