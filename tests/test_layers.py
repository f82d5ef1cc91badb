"""The layers of python/mvp hold: import-linter's contract (python/pyproject.toml) is kept, and the
README's layout lists the same layers in the same order.

grimp, import-linter's graph, counts imports inside functions too, so an import that climbs a
layer fails here wherever it is written.
"""
from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PYTHON = REPO / "python"
CONFIG = PYTHON / "pyproject.toml"


def _layers() -> list[list[str]]:
    contract = tomllib.loads(CONFIG.read_text(encoding="utf-8"))["tool"]["importlinter"]["contracts"][0]
    return [[m.strip() for m in re.split(r"[|:]", layer)] for layer in contract["layers"]]


def test_the_import_contract_is_kept():
    lint = Path(sys.executable).with_name("lint-imports")
    run = subprocess.run([str(lint), str(CONFIG)], cwd=PYTHON, capture_output=True, text=True, timeout=120,
                         env={"PYTHONPATH": str(PYTHON), "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    assert "1 kept, 0 broken" in run.stdout


def test_every_module_is_in_a_layer():
    """A new top-level module or package must be placed in the contract (else nothing checks it)."""
    listed = {m for layer in _layers() for m in layer}
    present = {f"mvp.{p.stem}" for p in (PYTHON / "mvp").glob("*.py") if p.stem != "__init__"}
    present |= {f"mvp.{p.parent.name}" for p in (PYTHON / "mvp").glob("*/__init__.py")}
    assert present - listed == set(), f"not in any layer of {CONFIG}: {sorted(present - listed)}"


def test_the_readme_lists_the_layers_in_the_contracts_order():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    block = readme[readme.index("python/mvp/  the Python side"):readme.index("scenarios/   ")]
    position = {}
    for layer in _layers():
        for module in layer:
            short = module.removeprefix("mvp.")
            match = re.search(rf"(?<![\w/]){re.escape(short)}(\.py|/)", block)
            assert match, f"README.md's layout does not name {module}"
            position[module] = match.start()
    order = [max(position[m] for m in layer) for layer in _layers()]
    firsts = [min(position[m] for m in layer) for layer in _layers()]
    for upper, lower, name in zip(order, firsts[1:], _layers()[1:]):
        assert upper < lower, f"README.md's layout lists {name} above a layer the contract puts over it"


def test_only_the_command_lines_parse_arguments():
    """argparse lives in the command-line modules only (mvp/cli/, a package's cli.py, the rig's
    __main__): the library modules take typed arguments."""
    allowed = lambda p: p.parent.name == "cli" or p.name in ("cli.py", "__main__.py")  # noqa: E731
    parsing = [p.relative_to(PYTHON) for p in sorted((PYTHON / "mvp").rglob("*.py"))
               if re.search(r"^\s*(import argparse|from argparse import)", p.read_text(encoding="utf-8"), re.M)
               and not allowed(p)]
    assert parsing == [], f"argparse outside the command lines: {parsing}"
