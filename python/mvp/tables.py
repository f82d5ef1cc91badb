"""Reading a TOML file field by field: the one validator of every input file.

Scenarios (:mod:`mvp.scenario`), studies (:mod:`mvp.study.spec`), Basilisk configs
(:mod:`mvp.integration.basilisk_config`) and spacecraft scenarios
(:mod:`mvp.integration.spacecraft`) all read their files through :class:`Table`, so every
bad value gets the same one-line message: the file, the dotted field, what was expected and
what was found (:class:`ScenarioError`). A table takes its fields by name and
:meth:`Table.finish` rejects whatever nobody asked for, so a misspelt key is an error rather
than a silently ignored default.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any, Mapping

__all__ = ["ScenarioError", "Table", "read_toml", "field_error", "is_finite_number"]

MISSING = dataclasses.MISSING


class ScenarioError(ValueError):
    """An input file (scenario, study, Basilisk or spacecraft config) that cannot be used: names
    the file, the field and what was expected.

    ``origin`` is ``"command line"`` for a value given on the command line (the field then
    carries its option, e.g. ``simulation.stop_time_s (--stop-time)``), else None."""

    def __init__(self, path: Path | str, field_name: str, expected: str, got: Any = MISSING,
                 *, origin: str | None = None):
        self.path = Path(path)
        self.field = field_name
        self.expected = expected
        self.origin = origin
        message = f"{self.path}: field '{field_name}'"
        if origin:
            message += f" (from the {origin})"
        message += f": expected {expected}"
        if got is not MISSING:
            message += f", got {got!r}"
        super().__init__(message)


def field_error(path: Path, name: str, expected: str, got: Any = MISSING,
                origins: Mapping[str, str] | None = None,
                error_class: type[ScenarioError] = ScenarioError) -> ScenarioError:
    """The error for field ``name``, labelled with its command-line option if ``origins`` has it."""
    option = (origins or {}).get(name)
    if option:
        return error_class(path, f"{name} ({option})", expected, got, origin="command line")
    return error_class(path, name, expected, got)


def is_finite_number(value: Any) -> bool:
    """An int or float (not a bool) that is finite."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def read_toml(path: Path, what: str, error_class: type[ScenarioError] = ScenarioError) -> dict[str, Any]:
    """The parsed file; ``what`` names the kind of file in the message when it is missing."""
    if not path.is_file():
        raise error_class(path, "<file>", f"an existing {what}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise error_class(path, "<file>", "UTF-8 text", str(exc)) from None
    except tomllib.TOMLDecodeError as exc:
        raise error_class(path, "<file>", "valid TOML", str(exc)) from None


class Table:
    """A TOML table being validated: takes fields by name and rejects leftovers (:meth:`finish`).

    ``origins`` maps full field names to the command-line option that gave their value;
    ``error_class`` is the :class:`ScenarioError` subclass raised (a study's ``StudyError``)."""

    def __init__(self, path: Path, prefix: str, data: Any, origins: Mapping[str, str] | None = None,
                 error_class: type[ScenarioError] = ScenarioError):
        self.path, self.prefix, self.origins, self.error_class = Path(path), prefix, dict(origins or {}), error_class
        if not isinstance(data, dict):
            raise field_error(self.path, prefix or "<file>", "a table", data, self.origins, error_class)
        self.data = dict(data)

    def name(self, key: str) -> str:
        """The dotted field name of ``key`` (as messages print it)."""
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str, expected: str, got: Any = MISSING) -> ScenarioError:
        return field_error(self.path, self.name(key), expected, got, self.origins, self.error_class)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = MISSING) -> Any:
        """The value, taken out of the table (so :meth:`finish` knows it was read)."""
        if key not in self.data:
            if default is MISSING:
                raise self.error(key, "this field (it is missing)")
            return default
        return self.data.pop(key)

    def _child(self, name: str, data: Any) -> "Table":
        return type(self)(self.path, name, data, self.origins, self.error_class)

    def table(self, key: str, optional: bool = False) -> "Table":
        if optional and key not in self.data:
            return self._child(self.name(key), {})
        return self._child(self.name(key), self.raw(key))

    def tables(self, key: str, *, minimum: int = 0, what: str = "tables") -> list["Table"]:
        """An array of tables (``[[key]]``), each named ``key[i]`` (1-based) in messages."""
        value = self.raw(key, [])
        if not isinstance(value, list) or len(value) < minimum:
            expected = f"one or more [[{key}]] {what}" if minimum else f"[[{key}]] {what}"
            raise self.error(key, expected, value)
        return [self._child(f"{self.name(key)}[{i + 1}]", item) for i, item in enumerate(value)]

    def string(self, key: str, choices: tuple[str, ...] | None = None, default: Any = MISSING) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, "a non-empty string", value)
        if choices is not None and value not in choices:
            raise self.error(key, "one of " + ", ".join(repr(c) for c in choices), value)
        return value

    def strings(self, key: str, default: Any = MISSING) -> tuple[str, ...]:
        value = self.raw(key, default)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(key, "an array of strings", value)
        return tuple(value)

    def boolean(self, key: str, default: Any = MISSING) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, "true or false", value)
        return value

    def number(self, key: str, *, minimum: float | None = None, maximum: float | None = None,
               strict_minimum: bool = False, strict_maximum: bool = False, default: Any = MISSING,
               what: str = "a number", why: str = "") -> float:
        value = self.raw(key, default)
        bounds = []
        if minimum is not None:
            bounds.append(f"{'>' if strict_minimum else '>='} {minimum:g}")
        if maximum is not None:
            bounds.append(f"{'<' if strict_maximum else '<='} {maximum:g}")
        expected = f"{what} {' and '.join(bounds)}" if bounds else what
        if why:
            expected += f" ({why})"
        if not is_finite_number(value):
            raise self.error(key, expected, value)
        value = float(value)
        if minimum is not None and (value < minimum or (strict_minimum and value == minimum)):
            raise self.error(key, expected, value)
        if maximum is not None and (value > maximum or (strict_maximum and value == maximum)):
            raise self.error(key, expected, value)
        return value

    def positive(self, key: str, default: Any = MISSING, why: str = "") -> float:
        return self.number(key, minimum=0.0, strict_minimum=True, default=default, why=why)

    def integer(self, key: str, *, minimum: int | None = None, maximum: int | None = None,
                default: Any = MISSING) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, "an integer", value)
        if minimum is not None and value < minimum:
            raise self.error(key, f"an integer >= {minimum}" + (f" and <= {maximum}" if maximum is not None else ""),
                             value)
        if maximum is not None and value > maximum:
            raise self.error(key, (f"an integer >= {minimum} and" if minimum is not None else "an integer")
                             + f" <= {maximum}", value)
        return value

    def vector(self, key: str, size: int, what: str = "", *, names: tuple[str, ...] | None = None,
               minimum: float | None = None, maximum: float | None = None, why: str = "",
               default: Any = MISSING) -> tuple[float, ...]:
        """``size`` finite numbers (in the order ``names``, when the elements have names)."""
        value = self.raw(key, default)
        if not (isinstance(value, list) and len(value) == size and all(is_finite_number(v) for v in value)):
            detail = ", ".join(filter(None, [what, "finite"]))
            order = f" in the order {' '.join(names)}" if names else ""
            raise self.error(key, f"{size} numbers ({detail}){order}", value)
        low = minimum if minimum is not None else -math.inf
        high = maximum if maximum is not None else math.inf
        if any(not low <= v <= high for v in value):
            if minimum is not None and maximum is not None:
                bounds = f"from {minimum:g} to {maximum:g}"
            else:
                bounds = f">= {minimum:g}" if minimum is not None else f"<= {maximum:g}"
            detail = "; ".join(filter(None, [what, why]))
            raise self.error(key, f"{size} numbers {bounds}" + (f" ({detail})" if detail else ""), value)
        return tuple(float(v) for v in value)

    def matrix(self, key: str, rows: int, columns: int, what: str = "numbers") -> list[list[float]]:
        value = self.raw(key)
        if (not isinstance(value, list) or len(value) != rows
                or not all(isinstance(r, list) and len(r) == columns and all(is_finite_number(x) for x in r)
                           for r in value)):
            raise self.error(key, f"a {rows}x{columns} array of {what}", value)
        return [[float(x) for x in r] for r in value]

    def parameters(self) -> dict[str, Any]:
        """The rest of the table as FMU parameter start values (numbers or arrays of numbers)."""
        out: dict[str, Any] = {}
        for key in list(self.data):
            value = self.data.pop(key)
            array_ok = isinstance(value, list) and value and all(is_finite_number(v) for v in value)
            if not (is_finite_number(value) or array_ok):
                raise self.error(key, "a number or an array of numbers (an FMU parameter value)", value)
            out[key] = [float(v) for v in value] if isinstance(value, list) else float(value)
        return out

    def finish(self) -> None:
        """Reject keys nobody asked for (typos would otherwise be silently ignored)."""
        if self.data:
            key = sorted(self.data)[0]
            raise self.error(key, "no such field (unknown key; check its spelling)")
