"""The plant FMUs say why they refuse a call (python/mvp/fmu/export.py post-processes
Rumoca's fmi2 C): fmi2DoStep outside step mode, a step size <= 0, a gap or a step back in
time, and a value reference or value a getter or setter cannot take. Each message must
reach the text of :class:`mvp.cosim.instance.FMUError`, which is what a master reports."""
import ctypes

import pytest

from mvp.cosim.instance import FMUError, Instance
from mvp.paths import built_fmu

PLANTS = ("SimplifiedPlant", "VirtualPrototype", "MountingLoads", "InstrumentOnIsolator")
H = 1e-4
UNKNOWN_VR = 99999


@pytest.fixture(params=PLANTS)
def plant(request):
    path = built_fmu(request.param)
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make fmus`")
    return path


def _error(call, *args) -> str:
    with pytest.raises(FMUError) as info:
        call(*args)
    return str(info.value)


def test_do_step_before_initialization(plant):
    with Instance("plant", plant, initialize=False) as fmu:
        text = _error(fmu.step, 0.0, H)
    assert "fmi2DoStep returned Error" in text
    assert "fmi2DoStep: called before initialization" in text, text
    assert "expected after fmi2ExitInitializationMode" in text, text


def test_do_step_in_initialization_mode(plant):
    with Instance("plant", plant, initialize=False) as fmu:
        fmu.slave.enterInitializationMode()
        text = _error(fmu.step, 0.0, H)
    assert "fmi2DoStep: called in initialization mode" in text, text


@pytest.mark.parametrize("step", [0.0, -H, float("nan")])
def test_do_step_with_a_step_size_that_is_not_positive(plant, step):
    with Instance("plant", plant) as fmu:
        text = _error(fmu.step, 0.0, step)
    assert f"fmi2DoStep: communication step size {step:g} s is not positive" in text, text
    assert "expected a finite step > 0 s" in text, text


def test_do_step_with_a_gap(plant):
    with Instance("plant", plant) as fmu:
        fmu.step(0.0, 0.3)
        text = _error(fmu.step, 0.5, H)
    assert "fmi2DoStep: communication point 0.5 s is not the FMU's time 0.3 s (no gaps or steps back)" in text, text


def test_do_step_back_in_time(plant):
    with Instance("plant", plant) as fmu:
        fmu.step(0.0, H)
        fmu.step(H, H)
        text = _error(fmu.step, H, H)
    assert "fmi2DoStep: communication point 0.0001 s is not the FMU's time 0.0002 s" in text, text


def test_do_step_at_a_non_finite_time(plant):
    with Instance("plant", plant) as fmu:
        text = _error(fmu.step, float("inf"), H)
    assert "fmi2DoStep: communication point inf s is not finite" in text, text


def test_do_step_after_terminate(plant):
    with Instance("plant", plant) as fmu:
        fmu.slave.terminate()
        fmu.failed = True          # no second fmi2Terminate at close
        text = _error(fmu.step, 0.0, H)
    assert "fmi2DoStep: called after fmi2Terminate" in text, text


def _raw_get(fmu: Instance, function: str, vr: int) -> int:
    ctype = ctypes.c_double if function == "fmi2GetReal" else ctypes.c_int
    raw = fmu.get_real if function == "fmi2GetReal" else fmu.get_integer
    out = (ctype * 1)()
    return raw(fmu.c, (ctypes.c_uint * 1)(vr), ctypes.c_size_t(1), out)


def test_get_real_with_an_unknown_value_reference(plant):
    with Instance("plant", plant) as fmu:
        status = _raw_get(fmu, "fmi2GetReal", UNKNOWN_VR)
        text = _error(fmu.check, status, "fmi2GetReal")
    assert f"fmi2GetReal: unknown value reference {UNKNOWN_VR} (this FMU's are 0 to" in text, text


def test_get_integer_of_a_real_variable(plant):
    with Instance("plant", plant) as fmu:
        name = next(v.name for v in fmu.md.modelVariables if v.causality == "output")
        status = _raw_get(fmu, "fmi2GetInteger", fmu.vars[name].valueReference)
        text = _error(fmu.check, status, "fmi2GetInteger")
    assert f"fmi2GetInteger: value reference {fmu.vars[name].valueReference} ({name}) has type Real, not Integer" \
        in text, text


def test_get_real_before_initialization(plant):
    with Instance("plant", plant, initialize=False) as fmu:
        status = _raw_get(fmu, "fmi2GetReal", 1)
        text = _error(fmu.check, status, "fmi2GetReal")
    assert "fmi2GetReal: called before initialization" in text, text


def _raw_set_real(fmu: Instance, vr: int, value: float) -> int:
    return fmu.set_real(fmu.c, (ctypes.c_uint * 1)(vr), ctypes.c_size_t(1), (ctypes.c_double * 1)(value))


def test_set_real_with_an_unknown_value_reference(plant):
    with Instance("plant", plant) as fmu:
        status = _raw_set_real(fmu, UNKNOWN_VR, 1.0)
        text = _error(fmu.check, status, "fmi2SetReal")
    assert f"fmi2SetReal: unknown value reference {UNKNOWN_VR}" in text, text


def test_set_real_of_a_state_in_step_mode(plant):
    with Instance("plant", plant) as fmu:
        states = [v.name for v in fmu.md.modelVariables
                  if v.causality == "local" and v.variability == "continuous" and v.initial == "exact"]
        if not states:
            pytest.skip(f"{plant.stem} has no states")
        vr = fmu.vars[states[0]].valueReference
        text = _error(fmu.check, _raw_set_real(fmu, vr, 1.0), "fmi2SetReal")
    assert f"fmi2SetReal: cannot set {states[0]} (value reference {vr}) in step mode" in text, text
    assert "it is a state, settable only before fmi2ExitInitializationMode" in text, text


def test_set_real_of_an_output(plant):
    with Instance("plant", plant) as fmu:
        name = next(v.name for v in fmu.md.modelVariables if v.causality == "output")
        vr = fmu.vars[name].valueReference
        text = _error(fmu.check, _raw_set_real(fmu, vr, 1.0), "fmi2SetReal")
    assert f"fmi2SetReal: cannot set {name} (value reference {vr}) in step mode" in text, text
    assert "it is calculated by the FMU, never settable" in text, text


def test_set_real_of_a_non_finite_input(plant):
    with Instance("plant", plant) as fmu:
        name = next(v.name for v in fmu.md.modelVariables if v.causality == "input")
        text = _error(fmu.set_reals, {name: float("nan")})
    assert f"fmi2SetReal: refused the value nan for {name}" in text and "not finite" in text, text


def test_a_valid_campaign_logs_nothing(plant):
    # the checks that log are the same checks as before: a normal run stays silent
    with Instance("plant", plant) as fmu:
        for k in range(10):
            fmu.step(k * H, H)
        fmu.get_reals([v.name for v in fmu.md.modelVariables if v.causality == "output"])
        assert not fmu.log.problems(), str(fmu.log)


def test_the_post_processing_refuses_code_of_another_shape(tmp_path):
    # The export patches exact pieces of Rumoca's C; code in which one is missing (here: the
    # committed FMU's own sources, already patched) stops the export instead of passing silently.
    import zipfile
    from mvp.fmu import export
    from mvp.paths import source_fmu
    with zipfile.ZipFile(source_fmu("SimplifiedPlant")) as zf:
        zf.extractall(tmp_path)
    before = (tmp_path / "sources" / "model.c").read_text()
    with pytest.raises(RuntimeError, match="not found exactly once.*update mvp.fmu.export"):
        export._log_refused_calls(tmp_path)
    assert (tmp_path / "sources" / "model.c").read_text() == before


@pytest.mark.parametrize("model", ["SimplifiedPlant", "VirtualPrototype"])
@pytest.mark.parametrize("n_sensors", [5, 13])
def test_a_number_of_accelerometers_outside_6_to_12_is_refused_with_the_reason(model, n_sensors):
    """nSensors (the accelerometers in use of sensorAccel[1..12]) out of range: initialisation fails
    and the FMU's reason reaches the error a master reports (and the rig emulator's --param error)."""
    with pytest.raises(FMUError) as info:
        Instance("plant", built_fmu(model), {"nSensors": n_sensors}).close()
    assert "fmi2ExitInitializationMode returned Error" in str(info.value)
    assert "nSensors must be 6..12" in str(info.value), str(info.value)
