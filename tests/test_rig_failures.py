"""The rig emulator when things go wrong: its parent killed, stop signals, options it refuses,
a plant that fails mid-session, and the layering of the rig package.

Every test here is a few seconds at most and asserts nothing on timing beyond generous bounds
(a process gone "within its watchdog time plus a margin").
"""
from __future__ import annotations

import json
import os
import select
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from mvp.rig import Faults, RigError, start_emulator
from oracles import rig_protocol as protocol
from oracles.rig_protocol import Farewell, Frame, Kind

from test_rig_emulator import PARAMS, TS, Client

PYTHON_DIR = Path(__file__).resolve().parents[1] / "python"


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(PYTHON_DIR) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _gone(pid: int) -> bool:
    """Whether process ``pid`` has exited (a zombie waiting for its new parent counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


def _wait_gone(pid: int, timeout: float) -> float:
    """Seconds until ``pid`` exited; ``inf`` if it still runs after ``timeout``."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if _gone(pid):
            return time.monotonic() - t0
        time.sleep(0.01)
    return float("inf")


def _start_lockstep_session(port: int, samples: int = 50, force_N: float = 4.0) -> Client:
    """A session whose drive is ``force_N`` on every leg after ``samples`` commanded samples."""
    c = Client(port)
    assert c.hello().kind == Kind.WELCOME
    answer = c.command(0, np.full((samples, 6), force_N))
    assert (answer.kind, answer.sample_count) == (Kind.SENSOR, samples)
    return c


# ---- the parent dies ---------------------------------------------------------------------

_MASTER = """
import sys, time
sys.path.insert(0, {python!r})
from mvp.rig import start_emulator
with start_emulator({fmu!r}, {{"payloadMass": 10.0}}, sessions=0, watchdog_timeout={watchdog!r},
                    ramp_down_time=0.01, drive_log=True, workdir={workdir!r}) as rig:
    print(rig.process.pid, rig.port, flush=True)
    time.sleep(600)
"""


def test_emulator_ramps_down_and_exits_when_its_parent_is_killed(simplified_fmu, tmp_path):
    """A master started the emulator and dies by SIGKILL (no clean-up of its own) in the middle
    of a session: the emulator notices that its parent is gone, ramps the drive to zero, says
    FAREWELL (rig error), writes why it stopped and exits, well within its watchdog time
    (which would only end the session, not the emulator)."""
    watchdog = 3.0
    master = subprocess.Popen(
        [sys.executable, "-c", _MASTER.format(python=str(PYTHON_DIR), fmu=str(simplified_fmu), watchdog=watchdog,
                                              workdir=str(tmp_path))],
        stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True, env=_env())
    emulator_pid = None
    try:
        ready, _, _ = select.select([master.stdout], [], [], 60.0)
        assert ready, "the master did not start the emulator"
        emulator_pid, port = map(int, master.stdout.readline().split())
        c = _start_lockstep_session(port)
        master.kill()                                        # SIGKILL
        master.wait(timeout=10)
        elapsed = _wait_gone(emulator_pid, watchdog + 2.0)
        assert elapsed < watchdog + 2.0, "the emulator outlived its parent"
        farewell = c.receive()
        assert (farewell.kind, farewell.status) == (Kind.FAREWELL, Farewell.RIG_ERROR)
        c.close()
    finally:
        if master.poll() is None:
            master.kill()
            master.wait(timeout=10)
        if emulator_pid is not None and not _gone(emulator_pid):
            os.kill(emulator_pid, signal.SIGKILL)
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["stopped"] == f"parent process {master.pid} gone", stats
    assert stats["rig"]["sessions_ended_rig_error"] == 1 and "watchdog_trips" not in stats["rig"], stats
    force = np.load(tmp_path / "drive.npz")["force"]
    ramp = force[50:]
    assert np.all(force[:50] == 4.0) and len(ramp) == round(0.01 / TS) and np.all(ramp[-1] == 0.0)
    assert "parent process" in (tmp_path / "rig.log").read_text()


# ---- stop signals --------------------------------------------------------------------------

@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT", "SIGHUP"])
def test_stop_signals_ramp_down_say_farewell_and_write_the_counters(simplified_fmu, tmp_path, sig):
    with start_emulator(simplified_fmu, PARAMS, sample_period=TS, sessions=0, ramp_down_time=0.01,
                        drive_log=True, workdir=tmp_path) as rig:
        c = _start_lockstep_session(rig.port)
        rig.process.send_signal(getattr(signal, sig))
        farewell = c.receive()
        assert (farewell.kind, farewell.status) == (Kind.FAREWELL, Farewell.RIG_ERROR)
        assert rig.wait(timeout=10) == 0
        c.close()
        force = np.load(rig.drive_log_path)["force"]
    stats = rig.stats()
    assert stats["stopped"] == f"stop requested ({sig})", stats
    assert stats["rig"]["sessions_ended_rig_error"] == 1
    ramp = force[50:]
    assert len(ramp) == round(0.01 / TS) and np.all(ramp[-1] == 0.0) and np.all(np.diff(ramp[:, 0]) <= 0)


# ---- options the emulator refuses ------------------------------------------------------------

@pytest.mark.parametrize("params, says", [
    ({"noSuchParam": 1.0}, "argument --param: SimplifiedPlant.fmu: no parameter 'noSuchParam'"),
    ({"payloadMass": -1.0}, "argument --param: SimplifiedPlant.fmu refused its parameters (payloadMass=-1)"),
    ({"nSensors": 13}, "argument --param: SimplifiedPlant.fmu refused its parameters (nSensors=13)"),
])
def test_start_emulator_raises_the_emulators_own_reason(simplified_fmu, tmp_path, params, says):
    """A parameter the plant does not have, or one its initialisation refuses: the emulator
    checks them before it listens, and start_emulator raises RigError with its one-line reason."""
    with pytest.raises(RigError) as error:
        with start_emulator(simplified_fmu, params, sample_period=TS, workdir=tmp_path):
            pass
    message = str(error.value)
    assert says in message and "\n" not in message and "Traceback" not in error.value.log, message
    assert error.value.returncode == 2
    assert not (tmp_path / "port").exists()              # it never announced a port


@pytest.mark.parametrize("kwargs, says", [
    ({"faults": Faults(loss=1.5)}, r"argument --loss: expected a probability in \[0, 1\], got '1.5'"),
    ({"sample_period": -1e-5}, r"argument --sample-period: expected a positive finite number of seconds, got '-1e-05'"),
])
def test_start_emulator_reports_a_bad_setting(simplified_fmu, tmp_path, kwargs, says):
    with pytest.raises(RigError, match=says):
        with start_emulator(simplified_fmu, PARAMS, workdir=tmp_path, **kwargs):
            pass


@pytest.mark.parametrize("args, option, expected", [
    (["--plant", "no/such/plant.fmu"], "--plant", "no such file"),
    (["--sample-period", "0"], "--sample-period", "a positive finite number of seconds"),
    (["--sample-period=-1e-4"], "--sample-period", "a positive finite number of seconds"),
    (["--sample-period", "nan"], "--sample-period", "a positive finite number of seconds"),
    (["--param", "noSuchParam=1"], "--param", "no parameter 'noSuchParam'"),
    (["--param", "payloadMass=-1"], "--param", "refused its parameters (payloadMass=-1)"),
    (["--param", "payloadMass"], "--param", "expected NAME=VALUE"),
    (["--loss", "1.5"], "--loss", "a probability in [0, 1]"),
    (["--corrupt", "-0.1"], "--corrupt", "a probability in [0, 1]"),
    (["--latency", "-0.001"], "--latency", "a finite number of seconds >= 0"),
    (["--jitter", "inf"], "--jitter", "a finite number of seconds >= 0"),
    (["--params-json", "no/such/params.json"], "--params-json", "cannot read"),
])
def test_cli_refuses_bad_options_in_one_line(simplified_fmu, tmp_path, args, option, expected):
    """``python -m mvp.rig`` with one bad option: exit code 2, one line on stderr naming the
    option and what was expected, no traceback, nothing listening."""
    if "--plant" not in args:
        args = ["--plant", str(simplified_fmu), *args]
    ready = tmp_path / "port"
    run = subprocess.run([sys.executable, "-m", "mvp.rig", *args, "--ready-file", str(ready)],
                         capture_output=True, text=True, timeout=60, env=_env(), cwd=tmp_path)
    lines = run.stderr.splitlines()
    assert run.returncode == 2, run.stderr
    assert len(lines) == 1 and lines[0].startswith(f"mvp.rig: error: argument {option}"), run.stderr
    assert expected in lines[0], lines[0]
    assert not ready.exists()


# ---- a plant that fails mid-session ------------------------------------------------------------

_FAILING_PLANT_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="FailingPlant" guid="{{failing-plant-1}}"
    description="a plant whose fmi2DoStep fails once (tests/failing_plant.c)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="FailingPlant" canHandleVariableCommunicationStepSize="true"/>
  <LogCategories><Category name="logStatusError"/></LogCategories>
  <ModelVariables>
{variables}
  </ModelVariables>
  <ModelStructure><Outputs>
{outputs}
  </Outputs></ModelStructure>
</fmiModelDescription>
"""


@pytest.fixture(scope="module")
def failing_plant_fmu(tmp_path_factory) -> Path:
    """tests/failing_plant.c as an FMU: its first instance that steps sample 8 fails (fmi2Error)."""
    from fmpy import platform as fmpy_platform
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.fail("no C compiler: the project's FMUs cannot be built either")
    root = tmp_path_factory.mktemp("failing-plant")
    library = root / "FailingPlant.so"
    subprocess.run([cc, "-std=c99", "-Wall", "-Werror", "-O1", "-shared", "-fPIC", "-o", str(library),
                    str(Path(__file__).with_name("failing_plant.c"))], check=True, capture_output=True, text=True)
    names = ([(f"legForce[{i}]", "input", '<Real start="0"/>') for i in range(1, 7)] +
             [(f"{n}[{i}]", "output", "<Real/>") for n in ("sensorAccel", "platformAccel") for i in range(1, 7)] +
             [("failAtSample", "parameter", '<Real start="8"/>')])
    variables = "\n".join(
        f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
        f'variability="{"fixed" if causality == "parameter" else "continuous"}">{kind}</ScalarVariable>'
        for vr, (name, causality, kind) in enumerate(names))
    outputs = "\n".join(f'    <Unknown index="{i + 1}"/>' for i, n in enumerate(names) if n[1] == "output")
    fmu = root / "FailingPlant.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", _FAILING_PLANT_MD.format(variables=variables, outputs=outputs))
        z.write(library, f"binaries/{fmpy_platform}/FailingPlant.so")
    return fmu


def test_a_plant_error_ends_the_session_and_the_emulator_serves_on(failing_plant_fmu):
    """The plant's doStep fails in the middle of a command: that session ends at once with
    FAREWELL 2 (rig error) and the plant's reason in the log; the next session is served."""
    with start_emulator(failing_plant_fmu, {"failAtSample": 8}, sample_period=TS, sessions=0) as rig:
        c = Client(rig.port, session=0x51)
        assert c.hello().kind == Kind.WELCOME
        assert c.command(0, np.ones((5, 6))).kind == Kind.SENSOR
        farewell = c.command(5, np.ones((10, 6)))
        assert (farewell.kind, farewell.status) == (Kind.FAREWELL, Farewell.RIG_ERROR)
        c.close()
        again = Client(rig.port, session=0x52)
        assert again.hello().kind == Kind.WELCOME
        answer = again.command(0, np.ones((3, 6)))
        assert answer.kind == Kind.SENSOR and np.all(answer.values == np.arange(3.0)[:, None])
        again.send(Frame(Kind.BYE, again.session))
        bye = again.receive()
        assert (bye.kind, bye.status) == (Kind.FAREWELL, Farewell.BYE)
        again.close()
        stats = rig.stats_after_sessions(2)
        rig.stop()
    assert stats["rig"]["plant_errors"] == 1 and stats["rig"]["sessions_ended_rig_error"] == 1, stats
    assert stats["rig"]["sessions_ended_bye"] == 1, stats
    lines = rig.log().splitlines()
    assert any("the plant failed at sample 8" in line and "the state is not finite" in line for line in lines), lines


# ---- layering --------------------------------------------------------------------------------

def test_run_time_modules_do_not_load_the_build_time_exporter():
    """mvp.rig.settings loads nothing of the emulator; mvp.rig.process and the adapter's
    variable table load nothing of mvp.fmu (the build-time exporters), of the co-simulation
    masters (mvp.cosim: the rig is below them) or fmpy."""
    probe = ("import sys\n"
             "import mvp.rig.settings\n"
             "assert not {'mvp.rig.process', 'mvp.rig.faults', 'fmpy', 'numpy'} & set(sys.modules), sorted(sys.modules)\n"
             "from mvp.rig import RIG_SETTINGS_DEFAULTS, ADAPTER_PARAMETERS, emulator_for, start_emulator, "
             "realtime_lead_samples, rig_settings, Faults, RigProcess, RigError\n"
             "import mvp.rig.plant, mvp.rig.__main__\n"
             "assert not [m for m in sys.modules if m.startswith(('mvp.fmu', 'mvp.cosim')) or m == 'fmpy'], "
             "sorted(sys.modules)\n")
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, env=_env())
    assert run.returncode == 0, run.stderr


def test_the_adapter_variable_table_is_the_fmus(adapter_fmu):
    from fmpy import read_model_description
    from mvp.rig.adapter_interface import ADAPTER_PARAMETERS, VARIABLES
    md = read_model_description(str(adapter_fmu))
    assert [(v.name, v.causality, v.type) for v in md.modelVariables] == \
           [(v.name, v.causality, v.type) for v in VARIABLES]
    assert list(ADAPTER_PARAMETERS) == [v.name for v in md.modelVariables if v.causality == "parameter"]
    assert protocol.COMMAND_CHANNELS == sum(v.causality == "input" for v in VARIABLES)
