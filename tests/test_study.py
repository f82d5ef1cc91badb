"""Robustness studies (``python -m mvp study``): samples reproducible alone, on a local Dask cluster,
on a real scheduler with a worker killed mid-study, interrupted and resumed; the study file's checks.

The study here is scenarios/studies/bases/quick-trial2.toml (trial2 with short timing) with one
iteration: about half a second per campaign. Every process a test starts runs in its own session and is
killed with its group in a finally block."""
from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from mvp.paths import REPO, SCENARIOS_DIR
from mvp.study import sampling, spec, stats, store
from mvp.study.worker import TIMING_COLUMNS, columns, run_sample, sample_plan

ENV = {**os.environ, "PYTHONPATH": str(REPO / "python")}
QUICK_BASE = SCENARIOS_DIR / "studies" / "bases" / "quick-trial2.toml"
N = 6

STUDY = f"""
name = "{{name}}"
title = "test study on the quick trial2"
base = "{QUICK_BASE}"
max_iterations = 1
samples = {N}
seed = 11

[parameters.payloadMass]
distribution = "uniform"
relative = true
low = -0.3
high = 0.3

[parameters.payloadInertia]
distribution = "uniform"
relative = true
per_element = true
low = -0.3
high = 0.3

[parameters.legStiffness]
distribution = "normal"
relative = true
mean = 0.0
std = 0.05

[parameters.legDamping]
distribution = "truncnormal"
relative = true
mean = 0.0
std = 0.3
low = -0.5
high = 0.5

[noise]
seed = "per-sample"
"""


def write_study(directory: Path, name: str = "t-quick", text: str | None = None) -> Path:
    path = directory / f"{name}.toml"
    path.write_text((text if text is not None else STUDY).replace("{name}", name), encoding="utf-8")
    return path


def mvp_study(*args, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mvp", "study", *map(str, args)], capture_output=True, text=True,
                          env=ENV, cwd=REPO, timeout=timeout)


def start(args: list[str], **kw) -> subprocess.Popen:
    """A process in its own session (its group is killed at the end, see :func:`stop`)."""
    return subprocess.Popen(args, env=ENV, cwd=REPO, start_new_session=True, **kw)


def stop(p: subprocess.Popen) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(p.pid, signal.SIGKILL)
    with contextlib.suppress(Exception):
        p.wait(timeout=10)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stored_lines(path: Path) -> int:
    try:
        return sum(1 for line in path.read_text().splitlines() if line.endswith("}"))
    except FileNotFoundError:
        return 0


def wait_for(condition, timeout: float, what: str, proc: subprocess.Popen | None = None) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the study ended (exit {proc.returncode}) before {what}")
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def assert_same_rows(table, serial: dict[int, dict], study) -> None:
    """Every sample once, each row equal to the serial run's (bit for bit; timing columns aside)."""
    assert list(table["sample"]) == list(range(study.samples))
    kinds = columns(study)
    for rec in table.to_dict("records"):
        ref = serial[int(rec["sample"])]
        for col, kind in kinds.items():
            if col in TIMING_COLUMNS:
                continue
            a, b = rec[col], ref[col]
            if kind == "float":
                assert (math.isnan(a) and math.isnan(b)) or a == b, (rec["sample"], col, a, b)
            elif kind == "int?":
                assert (b is None and a is pd.NA) or a == b, (rec["sample"], col, a, b)
            else:
                assert a == b, (rec["sample"], col, a, b)


@pytest.fixture(scope="module")
def study_file(tmp_path_factory, simplified_fmu, controller_fmu) -> Path:
    return write_study(tmp_path_factory.mktemp("study"))


@pytest.fixture(scope="module")
def study(study_file):
    return spec.load(study_file)


@pytest.fixture(scope="module")
def serial(study) -> dict[int, dict]:
    """Every sample run alone, in this process."""
    return {i: run_sample(study, i) for i in range(study.samples)}


@pytest.fixture(scope="module")
def local_run(study_file, tmp_path_factory) -> Path:
    """The study on the embedded LocalCluster (2 workers), uninterrupted."""
    out = tmp_path_factory.mktemp("local")
    r = mvp_study(study_file, "--out", out, "--workers", 2, "--run-id", "local")
    assert r.returncode == 0, r.stderr
    assert "P(within 1 %/0.2 deg by iteration 1, true)" in r.stdout
    return out / "studies" / "t-quick" / "local"


# ---------------------------------------------------------------------------
# samples: a pure function of (seed, sample id)

def test_draws_are_a_pure_function_of_seed_and_sample(study):
    a = [sampling.sample_values(study, i) for i in range(50)]
    assert a == [sampling.sample_values(study, i) for i in range(50)]
    assert a[0] != a[1]
    other = sampling.sample_values(study.with_options(seed=12), 0)
    assert all(other[k] != a[0][k] for k in a[0])
    nominal = dict(zip(["payloadMass"] + [f"payloadInertia[{i}]" for i in (1, 2, 3)],
                       [10.0, 0.0264, 0.0264, 0.050]))
    for v in a:
        for k, nom in nominal.items():
            assert 0.7 * nom <= v[k] <= 1.3 * nom
        assert 150.0 <= v["legDamping"] <= 450.0                      # truncated at +-50 % of 300
        assert len({v[f"payloadInertia[{i}]"] / nominal[f"payloadInertia[{i}]"] for i in (1, 2, 3)}) == 3
        assert isinstance(v["noise_seed"], int) and 0 <= v["noise_seed"] < 2 ** 63
    # one draw per quantity: adding or removing another quantity leaves a draw as it was
    only_mass = spec.parse({**_toml(study.path), "parameters": {"payloadMass": _toml(study.path)["parameters"]
                                                                ["payloadMass"]}}, study.path)
    assert sampling.sample_values(only_mass, 3)["payloadMass"] == a[3]["payloadMass"]


def _toml(path: Path) -> dict:
    import tomllib
    return tomllib.loads(path.read_text())


def test_sample_scenario_keeps_the_controller_model(study):
    sc, values = sampling.sample_scenario(study, 2)
    assert sc.controller == study.base.controller                       # the nominal model, untouched
    assert sc.plant.parameters["payloadMass"] == values["payloadMass"]
    assert sc.plant.parameters["payloadInertia"] == [values[f"payloadInertia[{i}]"] for i in (1, 2, 3)]
    assert sc.plant.parameters["payloadComHeight"] == study.base.plant.parameters["payloadComHeight"]
    assert sc.noise.seed == values["noise_seed"] and sc.noise.density == study.base.noise.density


def test_derived_plan_equals_the_campaign_cores(study):
    from mvp.cosim import campaign
    sc, _ = sampling.sample_scenario(study, 4)
    p, full = sample_plan(study, sc), campaign.plan(sc)
    assert p.plant_values == full.plant_values and p.controller_values == full.controller_values
    assert p.scenario == full.scenario and p.n_steps == full.n_steps


def test_wilson_interval():
    lo, hi = stats.wilson(0, 8)
    assert lo == 0.0 and hi == pytest.approx(0.3244, abs=1e-4)
    lo, hi = stats.wilson(50, 100)
    assert (lo, hi) == pytest.approx((0.4038, 0.5962), abs=1e-4)
    assert stats.wilson(10, 10)[1] == 1.0 and stats.wilson(0, 0) == (0.0, 1.0)


def test_store_ignores_torn_lines_and_duplicates(tmp_path, study):
    run = store.StudyRun.create(study, tmp_path, "r")
    kinds = columns(study)
    row = {c: (1.5 if k == "float" else 1 if k.startswith("int") else "x") for c, k in kinds.items()}
    run.append({**row, "sample": 0})
    run.append({**row, "sample": 0, "status": "second"})               # a duplicate: the first counts
    run.close()
    with open(run.store, "a") as fh:
        fh.write('{"sample": 1, "payloadMa')                           # cut short by a crash
    run.append({**row, "sample": 2, "final_phase_error_deg_true": math.nan})
    run.close()
    rows = run.rows(kinds)
    assert sorted(rows) == [0, 2] and rows[0]["status"] == "x"
    assert math.isnan(rows[2]["final_phase_error_deg_true"])


# ---------------------------------------------------------------------------
# the study on Dask

def test_local_cluster_rows_equal_serial_runs(study, serial, local_run):
    table = store.read_table(local_run / "samples.parquet")
    assert_same_rows(table, serial, study)
    assert table["worker"].nunique() >= 1 and (table["campaign_wall_s"] > 0).all()
    summary = json.loads((local_run / "summary.json").read_text())
    assert summary["status"] == "complete" and summary["completed"] == N
    assert summary["interval"].startswith("Wilson")
    entry = summary["milestones"]["amplitude<3%,phase<1deg"]["true"]
    k = sum(1 for r in serial.values() if r["it_3pct_1deg_true"] is not None)
    assert entry["by_iteration"][-1]["reached"] == k
    assert entry["by_iteration"][-1]["ci95"] == pytest.approx(list(stats.wilson(k, N)))
    assert sum(entry["first_iteration"].values()) == N
    assert len(summary["worst"]) == N and all("--sample" in w["rerun"] for w in summary["worst"])
    assert {"iterations_cdf.png", "errors_vs_parameters.png"} <= {p.name for p in local_run.iterdir()}


def test_one_sample_rerun_from_the_command_line_is_identical(study_file, serial):
    r = mvp_study(study_file, "--sample", 3)
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout)
    for col, value in serial[3].items():
        if col in TIMING_COLUMNS:
            continue
        if isinstance(value, float) and math.isnan(value):
            assert row[col] is None
        else:
            assert row[col] == value, col


def test_external_scheduler_with_a_worker_killed_mid_study(study_file, study, serial, tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = []
    try:
        procs.append(start([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                            "--no-dashboard", "--idle-timeout", "300"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        workers = [start([sys.executable, "-m", "dask", "worker", address, "--nthreads", "1", "--nworkers", "1",
                          "--no-dashboard", "--name", f"w{i}", "--death-timeout", "60"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(2)]
        procs += workers
        out = tmp_path / "out"
        jsonl = out / "studies" / "t-quick" / "ext" / "samples.jsonl"
        runner = start([sys.executable, "-m", "mvp", "study", str(study_file), "--out", str(out), "--scheduler",
                        address, "--run-id", "ext", "--quiet", "--no-plots"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True)
        procs.append(runner)
        from distributed import Client
        with Client(address, timeout="60s") as observer:
            wait_for(lambda: stored_lines(jsonl) >= 1, 180, "the first sample", runner)
            by_name = {w["name"]: a for a, w in observer.scheduler_info()["workers"].items()}
            wait_for(lambda: observer.processing(workers=[by_name["w0"]]).get(by_name["w0"]), 60,
                     "a sample running on w0", runner)
            os.killpg(workers[0].pid, signal.SIGKILL)               # mid-sample: Dask must rerun it elsewhere
            killed_at = stored_lines(jsonl)
        stdout, stderr = runner.communicate(timeout=240)
        assert runner.returncode == 0, stderr
        assert killed_at < N
        table = store.read_table(jsonl.parent / "samples.parquet")
        assert_same_rows(table, serial, study)                        # complete, every id once, equal
        summary = json.loads((jsonl.parent / "summary.json").read_text())
        assert summary["completed"] == N and summary["status"] == "complete"
    finally:
        for p in reversed(procs):
            stop(p)


@pytest.mark.parametrize("signum", [signal.SIGTERM], ids=["SIGTERM"])
def test_interrupted_study_resumes_to_the_uninterrupted_table(study_file, study, local_run, tmp_path, signum):
    out = tmp_path / "out"
    run_dir = out / "studies" / "t-quick" / "r"
    p = start([sys.executable, "-m", "mvp", "study", str(study_file), "--out", str(out), "--workers", "2",
               "--run-id", "r", "--quiet", "--no-plots"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: stored_lines(run_dir / "samples.jsonl") >= 2, 180, "two samples", p)
        p.send_signal(signum)
        _, stderr = p.communicate(timeout=120)
    finally:
        stop(p)
    assert p.returncode == 128 + signum, stderr
    assert "--resume r" in stderr
    summary = json.loads((run_dir / "summary.json").read_text())
    kept = summary["completed"]
    assert summary["status"] == "interrupted" and 2 <= kept <= N
    assert not (run_dir / "samples.parquet").exists()
    with open(run_dir / "samples.jsonl", "a") as fh:                   # as if the machine died mid-write
        fh.write('{"sample": 5, "payloadMass": 1')
    r = mvp_study(study_file, "--out", out, "--resume", "--quiet", "--no-plots")   # the newest unfinished run
    assert r.returncode == 0, r.stderr
    assert f"({kept} done)" in r.stdout
    resumed = store.read_table(run_dir / "samples.parquet")
    reference = store.read_table(local_run / "samples.parquet")
    keep = [c for c in reference.columns if c not in TIMING_COLUMNS]
    pd.testing.assert_frame_equal(resumed[keep], reference[keep], check_exact=True)
    # a resumed run keeps its seed and size: another one is refused
    r = mvp_study(study_file, "--out", out, "--resume", "r", "--seed", "3")
    assert r.returncode == 2 and "--seed 3" in r.stderr


# ---------------------------------------------------------------------------
# the study file's checks

BAD = [
    ("samples = 6", "samples = 0", "field 'samples'", "an integer >= 1"),
    ('seed = 11', 'seed = 11\ncolour = "red"', "field 'colour'", "unknown key"),
    ('[parameters.legStiffness]', '[parameters.ioDelay]', "field 'parameters.ioDelay'", "not a plant parameter"),
    ('[parameters.legStiffness]', '[parameters.legStifness]', "field 'parameters.legStifness'",
     "a parameter of SimplifiedPlant (one of:"),
    ('[parameters.legStiffness]', '[parameters.sensorDirection]', "field 'parameters.sensorDirection'", "matrix"),
    ('distribution = "normal"', 'distribution = "gaussian"', "field 'parameters.legStiffness.distribution'",
     "one of 'uniform', 'normal', 'truncnormal'"),
    ('std = 0.05', 'std = 0.0', "field 'parameters.legStiffness.std'", "a standard deviation > 0"),
    ('std = 0.05', 'std = 0.05\nper_element = true', "field 'parameters.legStiffness.per_element'", "scalar"),
    ('std = 0.05', 'stdev = 0.05', "field 'parameters.legStiffness.std'", "this field (it is missing)"),
    ('low = -0.3\nhigh = 0.3', 'low = 0.3\nhigh = -0.3', "field 'parameters.payloadMass.high'", "above low"),
    ('relative = true\nlow = -0.3', 'relative = "yes"\nlow = -0.3', "field 'parameters.payloadMass.relative'",
     "true or false"),
    ('seed = "per-sample"', 'seed = "each"', "field 'noise.seed'", "one of 'base', 'per-sample'"),
    (f'base = "{QUICK_BASE}"', 'base = "no-such-scenario"', "field 'base'", "a scenario that loads"),
    (f'base = "{QUICK_BASE}"', 'base = "trial2-rig-realtime"', "field 'base'", "a simulated plant"),
    ('[parameters.payloadMass]\ndistribution = "uniform"\nrelative = true',
     '[parameters.payloadComHeight]\ndistribution = "uniform"\nrelative = true',
     "field 'parameters.payloadComHeight.relative'", None),
]


@pytest.mark.parametrize("old,new,field,expected", BAD, ids=[b[2].split("'")[1] + ":" + b[1][:12] for b in BAD])
def test_bad_study_files_are_refused_with_file_field_and_expectation(tmp_path, simplified_fmu, old, new, field,
                                                                    expected):
    text = STUDY.replace(old, new, 1)
    assert text != STUDY
    if "payloadComHeight" in new:       # zero nominal: a base without payload
        text = text.replace(f'base = "{QUICK_BASE}"', 'base = "sim-table4"\nplant = "simplified"')
    path = write_study(tmp_path, text=text)
    with pytest.raises(spec.StudyError) as info:
        spec.load(path)
    message = str(info.value)
    assert message.startswith(str(path)) and field in message, message
    if expected:
        assert expected in message, message


def test_bad_study_file_on_the_command_line_exits_2_with_one_line(tmp_path):
    path = write_study(tmp_path, text=STUDY.replace("[parameters.legStiffness]", "[parameters.ioDelay]"))
    r = mvp_study(path, "--out", tmp_path / "out", timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "parameters.ioDelay" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()


def test_shipped_studies_load():
    names = spec.available()
    assert {"payload-uncertainty", "model-error-envelope", "quick-payload"} <= set(names)
    for name in names:
        s = spec.load(name)
        assert s.samples >= 1 and s.draws


def test_the_figures_name_the_drawn_quantities_with_their_units(study, serial):
    """The errors-against-parameters figure labels its axes with physical names and the plant FMU's
    units (payloadInertia[1] is the payload's Ixx in kg m²), not the columns' names."""
    import matplotlib.pyplot as plt
    from mvp.study import plots
    labels = plots.parameter_labels(study)
    assert labels["payloadMass"] == "payload mass [kg]"
    assert [labels[f"payloadInertia[{i}]"] for i in (1, 2, 3)] == [f"payload inertia {a} [kg m²]"
                                                                   for a in ("Ixx", "Iyy", "Izz")]
    assert labels["legStiffness"] == "leg stiffness [N/m]" and labels["legDamping"] == "leg damping [N s/m]"
    fig = plots.errors_vs_parameters(list(serial.values()), study.parameter_columns(), "t", labels)
    xlabels = {ax.get_xlabel() for ax in fig.axes if ax.get_visible()}
    assert xlabels == {labels[c] for c in study.parameter_columns() if c != "noise_seed"}
    assert {ax.get_ylabel() for ax in fig.axes if ax.get_ylabel()} == {"final true |amplitude error| [%]",
                                                                       "final true |phase error| [deg]"}
    plt.close(fig)
