"""Scenario files: the shipped ones load with the paper's targets; malformed ones are refused
before anything runs, with the file, the field and what was expected in the message."""
from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from mvp import scenario_values
from mvp import scenario as scen
from mvp.paths import REPO, SCENARIOS_DIR, source_fmu


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def _variant(tmp_path: Path, edit, name: str = "trial2") -> Path:
    """trial2.toml with ``edit(data)`` applied, written back as TOML under tmp_path/<name>.toml."""
    data = tomllib.loads((SCENARIOS_DIR / "trial2.toml").read_text())
    data["name"] = name
    edit(data)
    return _write(tmp_path, name, _dumps(data))


def _dumps(data: dict, prefix: str = "") -> str:
    """A minimal TOML writer for the scenario shape (tests only)."""
    def val(v):
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)
    lines, tables, arrays = [], [], []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            arrays.append((k, v))
        else:
            lines.append(f"{k} = {val(v)}")
    out = "\n".join(lines) + "\n"
    for k, v in tables:
        out += f"\n[{prefix}{k}]\n" + _dumps(v, f"{prefix}{k}.")
    for k, items in arrays:
        for item in items:
            out += f"\n[[{prefix}{k}]]\n" + _dumps(item, f"{prefix}{k}.")
    return out


def test_every_shipped_scenario_loads():
    names = scen.available()
    assert {"sim-table4", "trial1", "trial2"} <= set(names)
    for name in names:
        s = scen.load(name)
        assert s.name == name and s.assumptions


def test_paper_targets():
    t4 = scen.load("sim-table4")
    assert [ln.frequency_Hz for ln in t4.lines] == [50.0, 80.0]
    assert t4.lines[0].amplitude == (0.01, 0.02, 0.03, 0.04, 0.05, 0.06)
    assert t4.lines[1].phase_deg == (30, 20, 10, 40, 50, 60)
    assert t4.plant.parameters["massScale"] == 1.05 and t4.plant.parameters["inertiaScale"] == 1.05
    t2 = scen.load("trial2")
    assert [ln.frequency_Hz for ln in t2.lines] == [40.0, 60.0, 100.0]
    assert t2.lines[2].amplitude == (0.05, 0.05, 0.03, 0.02, 0.03, 0.04)
    assert t2.controller.model["legDamping"] == 0.0 and t2.plant.parameters["payloadMass"] == 10.0
    assert t2.controller.max_iterations == 3 and t2.noise.enabled
    for name in ("sim-table4", "trial1", "trial2"):         # the paper's scenarios, this project's controller
        assert scen.load(name).controller.update_law == "secant"
    t1 = scen.load("trial1")
    assert [ln.frequency_Hz for ln in t1.lines] == [60.0]


def test_round_trip_of_the_test_writer(tmp_path):
    # the variants below are only meaningful if an unedited copy loads the same
    p = _variant(tmp_path, lambda d: None, name="copy")
    a, b = scen.load("trial2"), scen.load(p)
    assert a.lines == b.lines and a.controller == b.controller and a.noise == b.noise


BAD = [
    # (edit, field named in the error, words of the expectation)
    (lambda d: d.pop("title"), "title", "missing"),
    (lambda d: d["line"][1].update(amplitude=[0.03] * 5), "line[2].amplitude", "6 numbers"),
    (lambda d: d["line"][0].update(phase_deg="zero"), "line[1].phase_deg", "6 numbers"),
    (lambda d: d["line"][0].update(frequency_Hz=-4.0), "line[1].frequency_Hz", "> 0"),
    (lambda d: d["line"][0].update(frequency_Hz=6000.0), "line[1].frequency_Hz", "Nyquist"),
    (lambda d: d["line"][1].update(frequency_Hz=40.0), "line[2].frequency_Hz", "distinct"),
    (lambda d: d["line"][0].update(frequency_Hz=41.3), "controller.window_s", "whole number of periods"),
    (lambda d: d["line"][0].update(amplitude=[0.0] + [0.02] * 5), "line[1].amplitude", "reference"),
    (lambda d: d["controller"].update(gain=0), "controller.gain", "> 0"),
    (lambda d: d["controller"].update(update_law="broyden"), "controller.update_law", "'fixed', 'secant'"),
    (lambda d: d["controller"].pop("update_law"), "controller.update_law", "missing"),
    (lambda d: d["controller"].update(max_iterations=2.5), "controller.max_iterations", "integer"),
    (lambda d: d["controller"].update(settel_s=1.0), "controller.settel_s", "unknown key"),
    (lambda d: d["controller"]["model"].update(payloadMass="ten"), "controller.model.payloadMass", "number"),
    (lambda d: d["simulation"].update(coupling="parallel"), "simulation.coupling", "gauss-seidel"),
    (lambda d: d["simulation"].update(stop_time_s=1.0), "simulation.stop_time_s", "at least"),
    (lambda d: d["noise"].update(seed=-1), "noise.seed", ">= 0"),
    (lambda d: d["noise"].update(adc_full_scale=0.0), "noise.adc_full_scale", "> 0"),
    (lambda d: d.update(line=[]), "line", "1 to 8"),
    (lambda d: d.update(name="other"), "name", "stem"),
]


@pytest.mark.parametrize("edit, field_name, words", BAD)
def test_malformed_scenarios_are_refused_with_file_field_and_expectation(tmp_path, edit, field_name, words):
    p = _variant(tmp_path, edit, name="bad")
    with pytest.raises(scen.ScenarioError) as info:
        scen.load(p)
    err = info.value
    assert err.path == p and err.field == field_name
    message = str(err)
    assert str(p) in message and f"'{field_name}'" in message and words in message


def test_invalid_toml_names_the_file(tmp_path):
    p = _write(tmp_path, "broken", 'name = "broken"\n[plant\n')
    with pytest.raises(scen.ScenarioError, match="broken.toml.*valid TOML"):
        scen.load(p)


def test_parameter_names_are_checked_against_the_fmu(tmp_path):
    md = read_model_description(str(source_fmu("SimplifiedPlant")))
    scenario_values.check_parameter_names(scen.load("trial2"), "plant.parameters", md)
    p = _variant(tmp_path, lambda d: d["plant"]["parameters"].update(payloadMas=10.0), name="typo")
    with pytest.raises(scen.ScenarioError, match=r"plant\.parameters\.payloadMas.*a parameter of"):
        scenario_values.check_parameter_names(scen.load(p), "plant.parameters", md)
    p = _variant(tmp_path, lambda d: d["plant"]["parameters"].update(payloadInertia=[0.1, 0.1]), name="short")
    with pytest.raises(scen.ScenarioError, match=r"payloadInertia.*array of 3 numbers"):
        scenario_values.check_parameter_names(scen.load(p), "plant.parameters", md)


def test_controller_start_values_stack_lines_and_dofs():
    s = scen.load("trial2")
    v = scenario_values.controller_start_values(s)
    assert v["nLines"] == 3 and v["samplePeriod"] == 1e-4 and v["maxIterations"] == 3
    assert [v[f"lineFreq[{i}]"] for i in range(1, 9)] == [40.0, 60.0, 100.0, 0, 0, 0, 0, 0]
    # k = (line - 1)*6 + dof: line 3, Az (dof 3) -> k = 15
    assert v["targetAmp[15]"] == 0.03 and v["targetPhase[15]"] == 45
    assert v["targetPhase[2]"] == 10 and v["targetAmp[19]"] == 0.0
    assert v["legDamping"] == 0.0 and v["payloadInertia[3]"] == 0.050
    assert np.isclose(v["windowTime"], 1.0)
    assert v["modelUpdate"] == 1                                   # this project's secant law
    paper = scen.load("trial2").with_overrides(update_law="fixed")
    assert scenario_values.controller_start_values(paper)["modelUpdate"] == 0    # the paper's eq. (12)
    with pytest.raises(scen.ScenarioError, match="update_law"):
        scen.load("trial2").with_overrides(update_law="newton")


def test_overrides():
    s = scen.load("trial2").with_overrides(plant="prototype", seed=7, max_iterations=1)
    assert s.plant.fmu == "prototype" and s.noise.seed == 7 and s.controller.max_iterations == 1
    assert not scen.load("trial2").with_overrides(noise=False).noise.enabled


def _cli(*args, cwd=REPO):
    env = {"PYTHONPATH": str(REPO / "python"), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "mvp", *args], capture_output=True, text=True, cwd=cwd, env=env)


def test_cli_refuses_a_malformed_scenario_before_simulating(tmp_path):
    p = _variant(tmp_path, lambda d: d["line"][0].update(amplitude=[0.02] * 7), name="bad")
    out = tmp_path / "results"
    r = _cli("simulate", str(p), "--out", str(out))
    assert r.returncode == 2
    assert "bad.toml" in r.stderr and "line[1].amplitude" in r.stderr and "6 numbers" in r.stderr
    assert not out.exists()          # nothing was run or written
    r = _cli("check", str(p))
    assert r.returncode == 2 and "line[1].amplitude" in r.stderr
    assert _cli("check").returncode == 0
