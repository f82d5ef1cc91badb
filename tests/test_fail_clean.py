"""Failures that used to end in a traceback (or a summary stuck at "starting") end cleanly: one line
on stderr starting "mvp", the documented exit code (2 for input that cannot run, nothing stepped;
128 + the signal when interrupted; 0 for a resume that works) and, where a run folder exists, a
summary that says what happened.

Every case runs the real CLI (``python -m mvp``) in a child process, with real files and real
signals. The tests run as root, where permissions do not stop writes: a folder nobody can write in
is a path under /proc or /sys, or a file where a folder is expected.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import pytest

from mvp.paths import SCENARIOS_DIR

from test_campaign_failures import ENV, mvp, quick_toml, runs, summary


def clean_error(r: subprocess.CompletedProcess | tuple[int, str], prefix: str = "mvp: ") -> str:
    """The one-line message of a failed command: no traceback, one line starting with ``prefix``."""
    stderr = r.stderr if isinstance(r, subprocess.CompletedProcess) else r[1]
    assert "Traceback" not in stderr, stderr
    lines = [ln for ln in stderr.splitlines() if ln.startswith(prefix)]
    assert lines, stderr
    return lines[-1]


# ---------------------------------------------------------------------------
# 1: output paths, refused before anything runs


def _sys_read_only() -> Path:
    path = Path("/sys/kernel")
    if not path.is_dir():
        pytest.skip("no /sys/kernel here")
    return path


@pytest.mark.parametrize("case", ["under /proc", "under /sys", "latest a folder", "scenario folder a file"])
def test_output_paths_are_refused_before_anything_runs(tmp_path, simplified_fmu, controller_fmu, case):
    scenario = quick_toml(tmp_path)
    out = tmp_path / "results"
    if case == "under /proc":
        out, words = Path("/proc/x"), ["--out /proc/x", "/proc/x/quick", "expected a writable directory"]
    elif case == "under /sys":
        out = _sys_read_only()
        words = [f"--out {out}", f"{out}/quick", "expected a writable directory"]
    elif case == "latest a folder":
        (out / "quick" / "latest").mkdir(parents=True)
        words = [f"{out}/quick/latest is a directory", "expected the link to the newest run"]
    else:
        out.mkdir()
        (out / "quick").write_text("not a folder")
        words = [f"{out}/quick is a file", "expected a directory"]
    r = mvp("simulate", scenario, "--out", out, "--no-plots")
    assert r.returncode == 2, (r.returncode, r.stderr)
    message = clean_error(r)
    assert all(w in message for w in words), message
    assert "writing" not in r.stdout                         # refused before the run was announced
    if case in ("latest a folder", "scenario folder a file"):   # no run folder, so no summary at "starting"
        assert not list(out.rglob("summary.json"))
    if case == "latest a folder":
        assert not any((out / "quick" / "latest").iterdir())  # left as it was
    if case == "scenario folder a file":
        assert (out / "quick").read_text() == "not a folder"


def test_frf_checks_its_output_folder_before_measuring(tmp_path, simplified_fmu, controller_fmu):
    r = mvp("frf", quick_toml(tmp_path), "--out", "/proc/x", "--no-plots", "--no-noise")
    assert r.returncode == 2, (r.returncode, r.stderr)
    message = clean_error(r)
    assert "--out /proc/x" in message and "expected a writable directory" in message
    assert "FRF of" not in r.stdout                          # nothing was measured


# ---------------------------------------------------------------------------
# 2: the [rig] table's values


@pytest.mark.parametrize("line, field_name, words", [
    ("loss = 5.0", "rig.loss", "a probability >= 0 and <= 1"),
    ("duplicate = -0.1", "rig.duplicate", "a probability >= 0 and <= 1"),
    ("realtime_factor = 0", "rig.realtime_factor", "> 0"),
    ('mode = "bogus"', "rig.mode", "one of 'lockstep', 'realtime'"),
    ("latency = -1e-3", "rig.latency", "a time in s >= 0"),
    ("jitter = inf", "rig.jitter", "a time in s >= 0"),
    ("command_repeat_samples = 2.5", "rig.command_repeat_samples", "an integer >= 0"),
])
def test_rig_values_are_checked(tmp_path, simplified_fmu, controller_fmu, adapter_fmu, line, field_name, words):
    path = quick_toml(tmp_path)
    path.write_text(path.read_text() + f"\n[rig]\n{line}\n")
    r = mvp("check", path, "--plant", "rig")
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    message = clean_error(r)
    assert f"field '{field_name}'" in message and words in message, message
    if field_name == "rig.loss":                             # and simulate refuses it alike, before stepping
        out = tmp_path / "results"
        r = mvp("simulate", path, "--plant", "rig", "--out", out, "--no-plots")
        assert r.returncode == 2, (r.returncode, r.stderr)
        assert f"field '{field_name}'" in clean_error(r)
        assert runs(out) == []


# ---------------------------------------------------------------------------
# 3: Ctrl-C (and SIGTERM) before a command has installed its handlers


def _signalled(args: list[str], delay_s: float, signum: int) -> tuple[int, str, str]:
    p = subprocess.Popen([sys.executable, "-m", "mvp", *map(str, args)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        time.sleep(delay_s)
        p.send_signal(signum)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    return p.returncode, stderr, stdout


@pytest.mark.serial                 # the signal comes after a delay: run alone (Makefile)
@pytest.mark.parametrize("args, delay_s, signum", [
    (["check"], 0.5, signal.SIGINT),
    (["simulate", "trial2"], 0.3, signal.SIGINT),
    (["simulate", "trial2"], 0.3, signal.SIGTERM),
    (["frf", "trial2"], 1.0, signal.SIGINT),
], ids=["check-sigint", "simulate-sigint", "simulate-sigterm", "frf-sigint"])
def test_an_early_interrupt_is_one_line_and_its_exit_code(tmp_path, simplified_fmu, controller_fmu, args, delay_s,
                                                            signum):
    out = tmp_path / "results"
    if args[0] != "check":
        args = args + ["--out", out, "--no-plots"]
    code, stderr, _ = _signalled(args, delay_s, signum)
    assert code == 128 + signum, (code, stderr)
    assert clean_error((code, stderr)).startswith(f"mvp: interrupted by {signal.Signals(signum).name}")
    for run in runs(out, "trial2"):                          # a run folder, if one was made, says so
        assert summary(run)["status"] == "interrupted"


# ---------------------------------------------------------------------------
# 4: the tools on a missing or malformed scenario


@pytest.mark.parametrize("verb", ["compare", "ssp", "composite"])
@pytest.mark.parametrize("which", ["missing", "malformed"])
def test_the_tools_refuse_a_bad_scenario_in_one_line(tmp_path, verb, which):
    if which == "missing":
        target, words = "no-such-scenario", "no-such-scenario.toml: field '<file>'"
    else:
        target = tmp_path / "broken.toml"
        target.write_text('name = "broken"\n[plant\n')
        words = "broken.toml: field '<file>': expected valid TOML"
    args = [verb, target] + (["--out", tmp_path / "x.fmu"] if verb == "composite" else [])
    r = mvp(*args)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert words in clean_error(r)


# ---------------------------------------------------------------------------
# 5: a study store with bytes that are not UTF-8


def test_resume_skips_an_undecodable_line(tmp_path, simplified_fmu, controller_fmu):
    out = tmp_path / "results"
    r = mvp("study", "quick-payload", "--samples", "2", "--workers", "1", "--out", out, "--no-plots", "--quiet")
    assert r.returncode == 0, r.stderr[-3000:]
    (run,) = [d for d in (out / "studies" / "quick-payload").iterdir() if not d.is_symlink()]
    store = run / "samples.jsonl"
    first = store.read_bytes().split(b"\n")[0]
    store.write_bytes(first + b"\n\xff\xfe")                 # sample 1's row lost, then a torn non-UTF-8 line
    r = mvp("study", "quick-payload", "--resume", run.name, "--workers", "1", "--out", out, "--no-plots", "--quiet")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr and "UnicodeDecodeError" not in r.stderr
    warning = clean_error(r, "mvp study: warning: ")
    assert "skipped 1 line(s)" in warning and "line 2" in warning, warning
    assert "(1 done)" in r.stdout
    s = json.loads((run / "summary.json").read_text())
    assert s["status"] == "complete" and s["completed"] == 2
    rows = [json.loads(line) for line in store.read_bytes().split(b"\n") if line.startswith(b"{")]
    assert sorted(row["sample"] for row in rows) == [0, 1]


# ---------------------------------------------------------------------------
# 6: a study whose every draw is impossible


def test_a_study_of_impossible_draws_is_refused(tmp_path, simplified_fmu, controller_fmu):
    study = tmp_path / "negative-mass.toml"
    study.write_text(textwrap.dedent(f"""\
        name = "negative-mass"
        title = "payload mass drawn below zero"
        base = "{SCENARIOS_DIR / 'studies' / 'bases' / 'quick-trial2.toml'}"
        samples = 2
        seed = 1

        [parameters.payloadMass]
        distribution = "uniform"
        low = -20.0
        high = -10.0
        """))
    out = tmp_path / "results"
    for extra in (["--check"], ["--workers", "1", "--out", out, "--no-plots", "--quiet"]):
        r = mvp("study", study, *extra)
        assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
        message = clean_error(r, "mvp study: ")
        assert "field 'parameters.payloadMass'" in message and ">= 0 kg" in message, message
        assert "[-20, -10]" in message
    assert not out.exists()                                  # the run was refused before it started


def test_a_study_within_the_valid_ranges_still_checks(tmp_path, simplified_fmu, controller_fmu):
    r = mvp("study", "quick-payload", "--check")
    assert r.returncode == 0, r.stderr


# ---------------------------------------------------------------------------
# 7: a plant parameter the plant initialises with but cannot simulate


def test_a_plant_parameter_the_plant_cannot_simulate_is_named(tmp_path, simplified_fmu, controller_fmu):
    path = quick_toml(tmp_path, edit=lambda d: d["plant"].setdefault("parameters", {}).update(legStiffness=1e300))
    r = mvp("check", path)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    message = clean_error(r)
    assert "field 'plant.parameters.legStiffness'" in message and "1e+300" in message, message
    assert "SimplifiedPlant can simulate" in message
    out = tmp_path / "results"
    r = mvp("simulate", path, "--out", out, "--no-plots")
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "plant.parameters.legStiffness" in clean_error(r)
    assert not (out / "quick" / "latest").exists()
    for run in runs(out):
        assert summary(run)["status"] == "error"


# ---------------------------------------------------------------------------
# 8: the composite's model description, read by fmpy and by FMI Library (libcosim)


_LIBCOSIM_READS = textwrap.dedent("""
    import sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.DEBUG)
    execution = CosimExecution.from_step_size(100000)
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="mvp"))
    print("slave index", index, flush=True)
    execution.step(10)
    print("stepped", flush=True)
""")


def test_the_composite_reads_without_a_complaint(tmp_path, trial2_at_once, simplified_fmu, controller_fmu):
    import xml.etree.ElementTree as ET
    from fmpy.validation import validate_fmu
    fmu = tmp_path / "MVPClosedLoop.fmu"
    r = mvp("composite", trial2_at_once, "--out", fmu)
    assert r.returncode == 0, r.stderr
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    variables = root.find("ModelVariables").findall("ScalarVariable")
    for v in variables:                                      # an independent variable: no start, no initial
        if v.get("causality") == "independent":
            assert v.get("initial") is None and all(c.get("start") is None for c in v), ET.tostring(v)
    assert sorted(int(v.get("valueReference")) for v in variables) == list(range(1, len(variables) + 1))
    pytest.importorskip("libcosimpy")
    child = subprocess.run([sys.executable, "-c", _LIBCOSIM_READS, str(fmu)], capture_output=True, text=True,
                           env=ENV, timeout=300)
    log = child.stdout + child.stderr
    assert child.returncode == 0 and "stepped" in child.stdout, log[-3000:]
    assert "slave index -1" not in log
    assert "Start attribute is required" not in log, [ln for ln in log.splitlines() if "Start attribute" in ln]
    fmil_errors = [ln for ln in log.splitlines() if "[error]" in ln and "FMI Library" in ln]
    assert fmil_errors == []
