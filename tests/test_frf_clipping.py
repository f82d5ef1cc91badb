"""An FRF measurement whose ADC clipped says so (issue 21, item 4), with the real CLI.

A drive far too strong for the acquisition's full scale (trial2's +-98 m/s2) gives an estimate
that is wrong however coherent (a clipped periodic drive stays periodic): ``frf`` writes it,
flags it (summary ``status`` "clipped" with each clipped channel and its fraction of the
recorded samples), exits 1 with one line naming the channels and the ``--level`` that would fit;
at that level nothing clips. A short multisine (6 patterns of one 0.1 s period) keeps it cheap.
"""
from __future__ import annotations

import json
import re

from test_campaign_failures import mvp

SHORT = ("--period", "0.1", "--patterns", "6", "--periods", "1", "--settle", "0.1", "--no-plots")


def _summary(out) -> dict:
    (run,) = sorted((out / "trial2").glob("frf-*"))
    return json.loads((run / "summary.json").read_text())


def test_a_clipped_frf_is_flagged_and_the_fitting_level_is_suggested(tmp_path, simplified_fmu, controller_fmu):
    r = mvp("frf", "trial2", "--level", "1e4", *SHORT, "--out", tmp_path / "strong")
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    (line,) = [ln for ln in r.stderr.splitlines() if ln.startswith("mvp: ")]
    assert "clipped sensorAccel[" in line and "% of the recorded samples" in line, line
    s = _summary(tmp_path / "strong")
    assert s["status"] == "clipped"
    channels = s["adc_clipped"]["channels"]
    assert {c["channel"] for c in channels} <= set(range(1, 7)) and channels
    assert all(0 < c["fraction"] <= 1 for c in channels)
    assert channels[0]["fraction"] > 0.5            # 1e4 N rms is about 100 times what fits
    level = float(re.search(r"--level (\S+) would fit", line).group(1))
    assert level == s["adc_clipped"]["fit_level_N"] and 10 < level < 1e3

    r = mvp("frf", "trial2", "--level", level, *SHORT, "--out", tmp_path / "fits")
    assert r.returncode == 0, r.stderr
    s = _summary(tmp_path / "fits")
    assert s["status"] == "measured" and s["adc_clipped"] is None
