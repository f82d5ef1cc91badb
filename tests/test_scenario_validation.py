"""Scenario validation beyond the types: names vs paths, the scenario's name, loading every
scenario, command-line overrides held to the file's rules, what the FMUs would refuse later
(amplitudes, settling, loop delay, the controller's limits), and the campaign's time and warnings.

Every variant is scenarios/trial2.toml's text with a few exact replacements, written under tmp_path."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from mvp import scenario as scen
from mvp.paths import SCENARIOS_DIR

TRIAL2 = (SCENARIOS_DIR / "trial2.toml").read_text(encoding="utf-8")


def _text(*replacements: tuple[str, str], append: str = "", name: str = "trial2") -> str:
    text = TRIAL2.replace('name = "trial2"', f'name = "{name}"', 1)
    for old, new in replacements:
        assert text.count(old) == 1, f"{old!r} is not exactly once in trial2.toml"
        text = text.replace(old, new)
    return text + append


def _write(directory: Path, name: str, *replacements: tuple[str, str], append: str = "",
           stem: str | None = None, suffix: str = ".toml") -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    p = directory / f"{stem if stem is not None else name}{suffix}"
    p.write_text(_text(*replacements, append=append, name=name), encoding="utf-8")
    return p


def _refused(p: Path, field_name: str, *words: str) -> scen.ScenarioError:
    with pytest.raises(scen.ScenarioError) as info:
        scen.load(p)
    err = info.value
    assert err.path == p and err.field == field_name, str(err)
    for w in words:
        assert w in str(err), str(err)
    return err


# ---- names and paths ----------------------------------------------------------------

@pytest.mark.parametrize("text, plain", [
    ("trial2", True), ("sim-table4", True), ("trial2_b", True), ("2x", True),
    ("", False), ("..", False), (".", False), ("a/b", False), ("a\\b", False), ("trial2.toml", False),
    ("my trial", False), ("-x", False), ("_x", False), ("tr\u00e4l", False), (" trial2", False), ("trial2\n", False),
])
def test_plain_names(text, plain):
    assert scen.is_plain_name(text) is plain


def test_a_plain_name_means_the_scenarios_folder():
    assert scen.scenario_path("trial2") == SCENARIOS_DIR / "trial2.toml"
    assert scen.load("trial2").path == SCENARIOS_DIR / "trial2.toml"


@pytest.mark.parametrize("given", ["mydir/trial2", "./trial2", "trial2.toml", "../trial2", "mydir/nothing.toml"])
def test_a_path_must_exist_as_given_and_never_falls_back_to_scenarios(tmp_path, monkeypatch, given):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mydir").mkdir()
    with pytest.raises(scen.ScenarioError) as info:
        scen.load(given)
    err = info.value
    assert err.path == Path(given) and err.field == "<file>"
    assert str(err).startswith(f"{Path(given)}:") and "no such file" in str(err) and "taken as a path" in str(err)


def test_a_path_object_is_a_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(scen.ScenarioError, match="taken as a path"):
        scen.load(Path("trial2"))


def test_an_existing_path_loads_whatever_its_suffix(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _write(tmp_path / "mydir", "trial2", suffix="")
    s = scen.load("mydir/trial2")
    assert s.name == "trial2" and s.path == Path("mydir/trial2")
    _write(tmp_path, "trial2")
    assert scen.load("./trial2.toml").path == Path("trial2.toml")
    assert scen.load("trial2").path == SCENARIOS_DIR / "trial2.toml"     # a name wins over ./trial2.toml


def test_an_unknown_name_lists_the_known_ones():
    with pytest.raises(scen.ScenarioError) as info:
        scen.load("no-such-scenario")
    assert info.value.path == SCENARIOS_DIR / "no-such-scenario.toml"
    assert "known: " in str(info.value) and "trial2" in str(info.value)


def test_a_directory_or_a_binary_file_is_refused(tmp_path):
    (tmp_path / "dir.toml").mkdir()
    with pytest.raises(scen.ScenarioError, match="a directory"):
        scen.load(tmp_path / "dir.toml")
    p = tmp_path / "binary.toml"
    p.write_bytes(b'name = "binary"\n\xff\xfe\x00')
    with pytest.raises(scen.ScenarioError, match="UTF-8"):
        scen.load(p)


@pytest.mark.parametrize("name, words", [
    ("..", "plain name"), ("a/b", "plain name"), ("my trial", "plain name"), (".hidden", "plain name"),
    ("-x", "plain name"), ("trial2.toml", "plain name"), ("", "non-empty"), ("   ", "non-empty"),
])
def test_the_name_field_must_be_a_plain_name(tmp_path, name, words):
    p = _write(tmp_path, name, stem="bad")
    _refused(p, "name", words)


def test_a_file_stem_that_is_not_a_plain_name_is_refused(tmp_path):
    p = _write(tmp_path, "my trial")          # my trial.toml, name = "my trial": stem and name agree
    _refused(p, "name", "plain name", "results folder")


def test_the_name_must_equal_the_stem(tmp_path):
    _refused(_write(tmp_path, "other", stem="trial2"), "name", "stem")


# ---- every scenario -------------------------------------------------------------------

def test_every_shipped_scenario_loads_through_load_all():
    good, bad = scen.load_all()
    assert bad == []
    assert [s.name for s in good] == scen.available()


def test_load_all_names_the_broken_file_and_keeps_the_rest(tmp_path, monkeypatch):
    monkeypatch.setattr(scen, "SCENARIOS_DIR", tmp_path)
    _write(tmp_path, "good")
    _write(tmp_path, "also-good")
    _write(tmp_path, "amplitude", ("amplitude = [0.02, 0.02, 0.02, 0.02, 0.02, 0.02]",
                                   "amplitude = [1e300, 0.02, 0.02, 0.02, 0.02, 0.02]"))
    (tmp_path / "garbage.toml").write_text("name = [\n")
    good, bad = scen.load_all()
    assert [s.name for s in good] == ["also-good", "good"]
    assert [e.path.name for e in bad] == ["amplitude.toml", "garbage.toml"]
    assert bad[0].field == "line[1].amplitude" and bad[1].field == "<file>"
    assert scen.available() == ["also-good", "amplitude", "garbage", "good"]


# ---- command-line overrides -----------------------------------------------------------

OVERRIDES_REFUSED = [
    # (keyword, value, field, option, words)
    ("seed", -1, "noise.seed", "--seed", ">= 0"),
    ("seed", 1.5, "noise.seed", "--seed", "an integer"),
    ("seed", True, "noise.seed", "--seed", "an integer"),
    ("stop_time_s", -1.0, "simulation.stop_time_s", "--stop-time", "> 0"),
    ("stop_time_s", 0.0, "simulation.stop_time_s", "--stop-time", "> 0"),
    ("stop_time_s", math.nan, "simulation.stop_time_s", "--stop-time", "> 0"),
    ("stop_time_s", math.inf, "simulation.stop_time_s", "--stop-time", "> 0"),
    ("stop_time_s", "10", "simulation.stop_time_s", "--stop-time", "a time in s"),
    ("max_iterations", -1, "controller.max_iterations", "--max-iterations", ">= 0 and <= 100"),
    ("max_iterations", 1000, "controller.max_iterations", "--max-iterations", "<= 100"),
    ("max_iterations", 2.5, "controller.max_iterations", "--max-iterations", "an integer"),
    ("update_law", "newton", "controller.update_law", "--update-law", "'fixed', 'secant'"),
    ("plant", "", "plant.fmu", "--plant", "non-empty string"),
    ("noise", "off", "noise", "--no-noise", "True or False"),
]


@pytest.mark.parametrize("keyword, value, field_name, option, words", OVERRIDES_REFUSED)
def test_overrides_are_held_to_the_file_rules_and_say_so(keyword, value, field_name, option, words):
    s = scen.load("trial2")
    with pytest.raises(scen.ScenarioError) as info:
        s.with_overrides(**{keyword: value})
    err = info.value
    assert err.path == s.path and err.field == f"{field_name} ({option})" and err.origin == "command line"
    message = str(err)
    assert "from the command line" in message and f"'{field_name} ({option})'" in message and words in message


def test_the_file_rules_and_the_override_rules_are_the_same(tmp_path):
    # the same bad value, once in the file and once on the command line: the same expectation
    p = _write(tmp_path, "bad", ("max_iterations = 3", "max_iterations = 1000"))
    from_file = _refused(p, "controller.max_iterations")
    from_cli = pytest.raises(scen.ScenarioError, scen.load("trial2").with_overrides, max_iterations=1000).value
    assert from_file.expected == from_cli.expected and from_file.origin is None


def test_accepted_overrides():
    s = scen.load("trial2")
    assert s.with_overrides() == s
    o = s.with_overrides(plant="prototype", seed=0, max_iterations=100, stop_time_s=1e6, update_law="fixed")
    assert (o.plant.fmu, o.noise.seed, o.controller.max_iterations, o.simulation.stop_time_s,
            o.controller.update_law) == ("prototype", 0, 100, 1e6, "fixed")
    assert o.plant.parameters == s.plant.parameters and o.controller.model == s.controller.model
    quiet = s.with_overrides(noise=False, seed=9)
    assert not quiet.noise.enabled and quiet.noise.seed == 9
    assert s.with_overrides(noise=True) == s


def test_a_seed_without_a_noise_table(tmp_path):
    text = _text()
    p = tmp_path / "quiet.toml"
    p.write_text(text[:text.index("[noise]")].replace('name = "trial2"', 'name = "quiet"'))
    s = scen.load(p).with_overrides(seed=4)
    assert s.noise.seed == 4 and not s.noise.enabled


def test_a_short_time_limit_from_the_command_line_runs_with_a_warning():
    # a deliberately short run (the test suite's parity checks stop inside the initial ramp)
    s = scen.load("trial2").with_overrides(stop_time_s=0.3)
    assert s.simulation.stop_time_s == 0.3
    (w,) = scen.warnings(s)
    # the noise check (4 windows of 1 s, drive off), the initial ramp, settling, one window
    assert "before anything is measured" in w and "11.5002 s: noise check, initial ramp" in w


def test_the_cross_field_check_runs_again_on_the_overridden_scenario():
    s = scen.load("trial2")
    odd = dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, step_s=3e-4))   # 1.0 s: not whole steps
    with pytest.raises(scen.ScenarioError, match=r"controller\.window_s.*whole number of simulation\.step_s"):
        odd.with_overrides(seed=2)


# ---- what the FMUs would refuse later -------------------------------------------------

AMP1 = "amplitude = [0.02, 0.02, 0.02, 0.02, 0.02, 0.02]"
PHASE1 = "phase_deg = [0, 10, 30, 45, 20, 10]"

REFUSED = [
    # (replacements, append, field, words)
    ([(AMP1, "amplitude = [1e300, 0.02, 0.02, 0.02, 0.02, 0.02]")], "", "line[1].amplitude", "from 0 to 1000"),
    ([(AMP1, "amplitude = [0.02, 0.02, 0.02, 0.02, 0.02, 1001]")], "", "line[1].amplitude", "100 g"),
    ([(AMP1, "amplitude = [inf, 0.02, 0.02, 0.02, 0.02, 0.02]")], "", "line[1].amplitude", "finite"),
    ([(AMP1, "amplitude = [0.02, nan, 0.02, 0.02, 0.02, 0.02]")], "", "line[1].amplitude", "finite"),
    ([(AMP1, "amplitude = [0.02, -0.02, 0.02, 0.02, 0.02, 0.02]")], "", "line[1].amplitude", "from 0"),
    ([(PHASE1, "phase_deg = [0, 10, 30, 45, 20, 1e7]")], "", "line[1].phase_deg", "from -360 to 360"),
    ([("settle_s = 1.0", "settle_s = 0.0")], "", "controller.settle_s", "> 0"),
    ([("settle_s = 1.0", "settle_s = 0.0")], "", "controller.settle_s", "ioDelay"),
    ([("legDamping = 0.0", "legDamping = 0.0\nioDelay = 1.0")], "", "controller.model.ioDelay", "below controller.settle_s = 1 s"),
    ([("legDamping = 0.0", "legDamping = 0.0\nioDelay = 2.5")], "", "controller.model.ioDelay", "below"),
    ([("legDamping = 0.0", "legDamping = 0.0\nioDelay = -0.001")], "", "controller.model.ioDelay", ">= 0"),
    ([("legDamping = 0.0", "legDamping = 0.0\nioDelay = [0.1, 0.2]")], "", "controller.model.ioDelay", "loop delay"),
    ([("payloadComHeight = 0.040\n\n[controller]", "payloadComHeight = 0.040\nioDelay = 1.0\n\n[controller]")], "",
     "plant.parameters.ioDelay", "below controller.settle_s"),
    ([], '\n[rig]\nmode = "realtime"\ncommand_lead_samples = 10000\n', "rig.command_lead_samples", "10000 samples"),
    ([("window_s = 1.0 ", "window_s = 1e4 ")], "", "controller.window_s", "< 10000"),
    ([("settle_s = 1.0", "settle_s = 2e4")], "", "controller.settle_s", "< 10000"),
    ([("force_limit_N = 20.0", "force_limit_N = 1e9")], "", "controller.force_limit_N", "< 1e+09"),
    ([("phase_tolerance_deg = 0.0", "phase_tolerance_deg = 1e6")], "", "controller.phase_tolerance_deg", "< 1e+06"),
    ([("step_s = 1e-4", "step_s = 1.0")], "", "simulation.step_s", "< 1"),
    # one tick evaluates the window: a limit at noise check + initial ramp + settling + window
    # measures nothing
    ([("stop_time_s = 120.0", "stop_time_s = 11.5")], "", "simulation.stop_time_s", "11.5002 s"),
]


@pytest.mark.parametrize("replacements, append, field_name, words", REFUSED)
def test_what_the_fmus_would_refuse_is_refused_at_load(tmp_path, replacements, append, field_name, words):
    p = _write(tmp_path, "bad", *replacements, append=append)
    _refused(p, field_name, f"'{field_name}'", words)


ACCEPTED = [
    [(AMP1, "amplitude = [1000, 0.02, 0.02, 0.02, 0.02, 0.02]")],         # the bound itself
    [(AMP1, "amplitude = [180, 150, 120, 90, 60, 30]")],                  # 3000x the paper's targets
    [(PHASE1, "phase_deg = [-360, 360, 30, 45, 20, 10]")],
    [("legDamping = 0.0", "legDamping = 0.0\nioDelay = 0.999")],
    [("legDamping = 0.0", "legDamping = 0.0\nioDelay = 0.0")],
    [("settle_s = 1.0", "settle_s = 1e-4")],
    [("stop_time_s = 120.0", "stop_time_s = 11.5002")],
    [("stop_time_s = 120.0", "stop_time_s = 1e7")],
]


@pytest.mark.parametrize("replacements", ACCEPTED)
def test_plausible_values_are_accepted(tmp_path, replacements):
    scen.load(_write(tmp_path, "good", *replacements))


def test_the_rig_lead_is_checked_only_when_it_becomes_the_controllers_delay(tmp_path):
    rig = '\n[rig]\nmode = "{mode}"\ncommand_lead_samples = {lead}\n'
    scen.load(_write(tmp_path, "a", append=rig.format(mode="realtime", lead=9999)))      # 0.9999 s < 1 s
    scen.load(_write(tmp_path, "b", append=rig.format(mode="lockstep", lead=10000)))     # no lead in lockstep
    scen.load(_write(tmp_path, "c", ("legDamping = 0.0", "legDamping = 0.0\nioDelay = 0.01"),
                     append=rig.format(mode="realtime", lead=10000)))                     # the given ioDelay wins
    scen.load("trial2-rig-realtime")


# ---- the campaign's time and the warnings -----------------------------------------------

def test_campaign_time():
    # the noise check: 8 windows of 1 s and the tick evaluating the last; then 1.5 + 1 + 1, then
    # 3 x (0.5 + 1 + 1); 4 evaluating ticks, 1 final tick
    s = scen.load("trial2")
    # with noise the finishing may double the windows from iteration 1 on (up to 16 s): 2, 4, 8
    assert s.campaign_time_s() == 30.0006
    assert s.with_overrides(noise=False).campaign_time_s() == 19.0006
    assert s.first_acquisition_s() == 11.5002
    assert s.with_overrides(max_iterations=0).campaign_time_s() == 11.5003
    assert s.with_overrides(max_iterations=100, noise=False).campaign_time_s() == 11.5 + 100 * 2.5 + 0.0103
    assert s.with_overrides(max_iterations=100).campaign_time_s() == round(11.5 + 100 * 2.5 + 1466 + 0.0103, 4)
    # with the identification: six pattern levels (the first ramped over 1.5 s, then 0.5 s, each
    # settled 1 s and measured 1 s, plus its evaluating tick); F0 is then ramped over 0.5 s
    ident = scen.load("trial2-identified")
    assert ident.first_acquisition_s() == round(8.0001 + 3.5001 + 5 * 2.5001 + 2.5001, 4)


def test_campaign_time_is_what_the_controller_fmu_needs(tmp_path, simplified_fmu, controller_fmu):
    from mvp.cosim.fmpy_master import run_closed_loop
    short = [("initial_ramp_s = 1.5", "initial_ramp_s = 0.3"), ("ramp_s = 0.5", "ramp_s = 0.3"),
             ("settle_s = 1.0", "settle_s = 0.3"), ("window_s = 1.0 ", "window_s = 0.1 "),
             ("max_iterations = 3", "max_iterations = 1")]
    s = scen.load(_write(tmp_path, "short", *short)).with_overrides(noise=False)
    needed, h = s.campaign_time_s(), s.simulation.step_s
    assert needed == 2.2004          # noise check 8 x 0.1 + 1 tick, 0.7 + 0.7, 2 evaluating ticks, 1 final tick
    # the controller's own ending ("max-iterations", or "diverged" as the master judges so short a
    # settling) at the campaign time; one step earlier every window is evaluated but the run ends
    # at the time limit; one more step earlier the last window is not evaluated
    ends = {}
    for steps_short in (0, 1, 2):
        r = run_closed_loop(s.with_overrides(stop_time_s=round(needed - steps_short * h, 12)))
        ends[steps_short] = (r.outcome.status != "time-limit", len(r.records))
    assert ends == {0: (True, 2), 1: (False, 2), 2: (False, 1)}
    assert s.first_acquisition_s() == 1.5002


def test_a_time_limit_shorter_than_the_campaign_is_a_warning(tmp_path):
    s = scen.load(_write(tmp_path, "short", ("stop_time_s = 120.0", "stop_time_s = 13.0")))
    assert scen.warnings(s) == ["simulation.stop_time_s = 13 s is shorter than the campaign needs (30.0006 s for "
                                "3 iterations): the run will end at the time limit"]
    (w,) = scen.warnings(scen.load("trial2").with_overrides(max_iterations=1, stop_time_s=13.0))
    assert "(15.0004 s for 1 iteration)" in w


def test_long_time_limits_and_the_shipped_scenarios_give_no_warning():
    s = scen.load("trial2")
    assert scen.warnings(s) == []
    assert scen.warnings(s.with_overrides(stop_time_s=1e6)) == []                    # 1e5 times the campaign
    assert scen.warnings(s.with_overrides(stop_time_s=s.campaign_time_s())) == []
    for sc in scen.load_all()[0]:
        # the paper's scenarios on the rig as built measure through its acquisition on purpose (as the
        # paper's Table 3 did); check says so for them, and for nothing else
        chain = [w for w in scen.warnings(sc) if "states no [acquisition] chain" in w]
        assert bool(chain) == (sc.acquisition is None and sc.plant.fmu in ("prototype", "rig")), sc.name
        assert [w for w in scen.warnings(sc) if w not in chain] == [], sc.name


def test_a_tolerance_that_cannot_stop_the_campaign_is_a_warning(tmp_path):
    p = _write(tmp_path, "tol", ("amplitude_tolerance_pct = 0.0", "amplitude_tolerance_pct = 1.0"))
    (w,) = scen.warnings(scen.load(p))
    assert "amplitude_tolerance_pct = 1 has no effect while controller.phase_tolerance_deg = 0" in w
    p = _write(tmp_path, "both", ("amplitude_tolerance_pct = 0.0", "amplitude_tolerance_pct = 1.0"),
               ("phase_tolerance_deg = 0.0", "phase_tolerance_deg = 1.0"), ("stop_time_s = 120.0", "stop_time_s = 13.0"))
    (w,) = scen.warnings(scen.load(p))
    assert w.endswith("the run will end at the time limit unless it converges earlier")


def test_contract_names_are_the_scenarios():
    from mvp import contract
    assert scen.DOF_NAMES is contract.DOF_NAMES and scen.DOF_UNITS is contract.DOF_UNITS
    assert scen.MAX_LINES == contract.MAX_LINES and scen.start_values is contract.start_values
