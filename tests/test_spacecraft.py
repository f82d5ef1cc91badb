"""Spacecraft-level example: the composite MVP FMU driving an instrument on an isolator (Modelica FMU).

Run by the project's FMU machinery and by libcosim, the same system with the
same coupling gives the same signals (to the rounding of the communication
times). Along z and rz the isolator's axis sees the platform's motion directly
(no lever arm), so after the ring-down of its modes (5 % damping: time
constants under 0.2 s) the instrument's line amplitudes follow the base
transmissibility |1 + 2j z r| / |1 - r^2 + 2j z r| of a single axis, r = f / f_n.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mvp import scenario
from mvp.integration import spacecraft
from mvp.scenario import ScenarioError

pytest.importorskip("libcosimpy")

STOP_S = 3.5     # trial2's F0: initial ramp, settling, one window


@pytest.fixture(scope="module")
def sc(trial2_at_once):
    # trial2 without its noise check, so that F0 is on within STOP_S
    s = spacecraft.load("instrument-on-isolator")
    return dataclasses.replace(s, stop_time_s=STOP_S, mvp=scenario.load(trial2_at_once).with_overrides(noise=False))


@pytest.fixture(scope="module")
def runs(sc):
    return spacecraft.run_fmpy(sc), spacecraft.run_libcosim(sc)


def test_both_masters_give_the_same_signals(runs):
    a, b = runs
    assert a.time_s.shape == b.time_s.shape
    for key in a.signals:
        peak = np.max(np.abs(a.signals[key]))
        assert peak > 0, key
        assert np.max(np.abs(a.signals[key] - b.signals[key])) <= 1e-9 * peak, key


def _transmissibility(f, fn, zeta):
    r = f / fn
    return abs(1 + 2j * zeta * r) / abs(1 - r * r + 2j * zeta * r)


def test_instrument_sees_the_isolators_transmissibility(runs, sc):
    rows = spacecraft.line_table(sc, runs[0])
    fn, zeta = sc.instrument["isolatorFrequency"], sc.instrument["isolatorDamping"]
    for r in rows:
        d = ("Ax", "Ay", "Az", "Arx", "Ary", "Arz").index(r["dof"])
        if r["dof"] in ("Az", "Arz"):
            want = _transmissibility(r["frequency_Hz"], fn[d], zeta[d])
            assert r["transmissibility"] == pytest.approx(want, rel=2e-3), r
        assert r["transmissibility"] < 0.7          # every line is above every isolator mode


def test_results_and_plot_are_written(tmp_path, sc, runs):
    out = spacecraft.write_results(sc, runs[0], tmp_path)
    assert (out / "summary.json").exists() and (out / "instrument.png").stat().st_size > 10_000


def test_an_unknown_field_is_rejected(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\ntitle = "t"\nmvp_scenario = "trial2"\nmounting_height_m = 0.0\n'
                   'stop_time_s = 1.0\nstop_time = 2.0\n')
    with pytest.raises(ScenarioError, match="stop_time"):
        spacecraft.load(bad)
