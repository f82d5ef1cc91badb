"""A scenario's optional rig settings (the ``[rig]`` table): their keys, defaults and rules.

Kept apart from :mod:`mvp.rig.process` and free of imports, so that the
scenario loader can check a ``[rig]`` table without loading the emulator's
machinery (subprocesses, sockets, fmpy).
"""
from __future__ import annotations

import math
from typing import Any, Mapping

__all__ = ["RIG_SETTINGS_DEFAULTS", "RIG_SETTINGS_RULES", "MODES", "rig_setting_problem", "rig_settings"]

#: keys of a scenario's optional rig settings (``scenario.rig``, a mapping or an object), with defaults
RIG_SETTINGS_DEFAULTS = {
    "plant": "SimplifiedPlant",   # the plant the emulator runs: a model under fmus/build or a path to an .fmu
    "mode": "lockstep",           # or "realtime"
    "latency": 0.0, "jitter": 0.0, "loss": 0.0, "duplicate": 0.0, "reorder": 0.0, "corrupt": 0.0, "seed": 0,
    "realtime_factor": 1.0,       # rig seconds per wall-clock second
    "command_lead_samples": 0,    # real time: 0 picks the round trip, see mvp.rig.realtime_lead_samples()
    "command_repeat_samples": 8,  # real time
    "watchdog_timeout": 0.0,      # s; 0: the mode's default (30 lockstep, 2 real time)
    "ramp_down_time": 0.1,        # s
}

#: the emulator's modes (``python -m mvp.rig --mode``)
MODES = ("lockstep", "realtime")
_TIME = {"kind": "number", "minimum": 0.0, "what": "a time in s"}
_PROBABILITY = {"kind": "number", "minimum": 0.0, "maximum": 1.0, "what": "a probability"}
#: what each setting must be, as the emulator checks its options (``python -m mvp.rig --help``):
#: numbers finite; the HardwareAdapter FMU checks the command lead and repeat further (their
#: upper limits, fmus/adapter/adapter_model.c) when a real-time run starts
RIG_SETTINGS_RULES: dict[str, dict[str, Any]] = {
    "plant": {"kind": "string"},
    "mode": {"kind": "choice", "choices": MODES},
    "latency": _TIME, "jitter": _TIME,
    "loss": _PROBABILITY, "duplicate": _PROBABILITY, "reorder": _PROBABILITY, "corrupt": _PROBABILITY,
    "seed": {"kind": "integer", "minimum": 0},
    "realtime_factor": {"kind": "number", "minimum": 0.0, "strict_minimum": True,
                        "what": "a factor (rig seconds per wall-clock second)"},
    "command_lead_samples": {"kind": "integer", "minimum": 0},
    "command_repeat_samples": {"kind": "integer", "minimum": 0},
    "watchdog_timeout": {**_TIME, "what": "a time in s (0: the mode's default)"},
    "ramp_down_time": _TIME,
}


def rig_setting_problem(key: str, value: Any) -> str | None:
    """What the rig setting ``key`` must be, if ``value`` is not that (None when it is)."""
    rule = RIG_SETTINGS_RULES[key]
    kind = rule["kind"]
    if kind in ("string", "choice"):
        if kind == "choice" and value not in rule["choices"]:
            return "one of " + ", ".join(repr(c) for c in rule["choices"])
        return None if isinstance(value, str) and value.strip() else "a non-empty string"
    low, high = rule.get("minimum"), rule.get("maximum")
    bounds = [f"{'>' if rule.get('strict_minimum') else '>='} {low:g}"] if low is not None else []
    bounds += [f"<= {high:g}"] if high is not None else []
    expected = f"{'an integer' if kind == 'integer' else rule['what']} {' and '.join(bounds)}".strip()
    if isinstance(value, bool) or not isinstance(value, int if kind == "integer" else (int, float)):
        return expected
    if not math.isfinite(value) or (low is not None and (value < low or (rule.get("strict_minimum") and value == low))):
        return expected
    if high is not None and value > high:
        return expected
    return None


def rig_settings(scenario) -> dict:
    """The rig settings of ``scenario`` (its optional ``rig`` field) over :data:`RIG_SETTINGS_DEFAULTS`;
    ValueError for an unknown key or a value outside :data:`RIG_SETTINGS_RULES`."""
    given = getattr(scenario, "rig", None) or {}
    if not isinstance(given, Mapping):
        given = {k: getattr(given, k) for k in RIG_SETTINGS_DEFAULTS if hasattr(given, k)}
    unknown = set(given) - set(RIG_SETTINGS_DEFAULTS)
    if unknown:
        raise ValueError(f"unknown rig setting(s): {', '.join(sorted(unknown))}")
    for key, value in given.items():
        expected = rig_setting_problem(key, value)
        if expected:
            raise ValueError(f"rig setting {key}: expected {expected}, got {value!r}")
    return {**RIG_SETTINGS_DEFAULTS, **given}
