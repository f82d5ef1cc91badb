"""The Modelica package as a user opens it: every package, model and block is documented
(``annotation(Documentation(info = "<html>...</html>"))``), every file is in its
``package.order``, and Rumoca (the plain wheel) parses all of it without a diagnostic."""
import re
from pathlib import Path

import pytest

from mvp.paths import MODELICA_DIR

PACKAGE = MODELICA_DIR / "MVP"
FILES = sorted(PACKAGE.rglob("*.mo"))
#: the classes that must carry documentation (functions are described by their own strings)
DOCUMENTED = ("package", "model", "block", "record", "connector")

_HEADER = re.compile(r"^[ \t]*(?:(?:partial|encapsulated|final|replaceable|redeclare)\s+)*"
                     r"(package|model|block|record|connector|function|type|class)\s+(\w+)\b(?!\s*=)", re.M)
_DOCUMENTATION = re.compile(r'annotation\s*\(\s*Documentation\s*\(\s*info\s*=\s*"\s*<html>(.*?)</html>\s*"', re.S)


def _strip_comments_and_strings(text: str) -> str:
    """``text`` with comments and string contents blanked (same length), so headers and
    ``end`` lines inside them are not taken for code."""
    out, i, n = [], 0, len(text)
    while i < n:
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif text[i] == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append('"' + re.sub(r"[^\n]", " ", text[i + 1:j]) + '"')
            i = j + 1
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


def classes(path: Path) -> list[tuple[str, str, str]]:
    """(kind, name, own text) of every class defined in ``path``: own text is the class's
    body without its nested classes (so a package's annotation is not a function's)."""
    text = path.read_text()
    code = _strip_comments_and_strings(text)
    spans = []
    for m in _HEADER.finditer(code):
        end = re.compile(rf"\bend\s+{m.group(2)}\s*;").search(code, m.end())
        assert end, f"{path.name}: no `end {m.group(2)};`"
        spans.append((m.group(1), m.group(2), m.start(), end.end()))
    found = []
    for kind, name, start, stop in spans:
        own = text[start:stop]
        for _, _, s, e in sorted((sp for sp in spans if start < sp[2] and sp[3] <= stop), key=lambda sp: -sp[2]):
            own = own[:s - start] + own[e - start:]
        found.append((kind, name, own))
    return found


ALL = [(path, kind, name, own) for path in FILES for kind, name, own in classes(path)]


def test_the_package_has_the_models_users_open():
    names = {name for _, kind, name, _ in ALL if kind in DOCUMENTED}
    assert {"MVP", "SimplifiedPlant", "VirtualPrototype", "Controller", "PlatformData", "PlatformParameters",
            "MountingLoads", "InstrumentOnIsolator", "Functions", "ControlFunctions", "Examples"} <= names


@pytest.mark.parametrize("path, kind, name, own", [a for a in ALL if a[1] in DOCUMENTED],
                         ids=[f"{a[1]} {a[2]}" for a in ALL if a[1] in DOCUMENTED])
def test_every_class_has_documentation(path, kind, name, own):
    found = _DOCUMENTATION.findall(own)
    assert len(found) == 1, f"{path.relative_to(MODELICA_DIR)}: {kind} {name} has {len(found)} Documentation(info=...)"
    html = found[0]
    assert len(re.sub(r"<[^>]+>", "", html).split()) >= 20, f"{name}: documentation too short"
    # the annotation is the class's last element, so documenting a class never moves the
    # source lines that Rumoca's generated C traces
    assert re.search(r'</html>"\s*\)\s*\)\s*;\s*end\s+' + name + r"\s*;\s*$", own), \
        f"{name}: the Documentation annotation is not the last element before `end {name};`"


def test_interfaces_are_documented():
    # the documentation of every model/block names each of its inputs and outputs
    for path, kind, name, own in ALL:
        if kind not in ("model", "block"):
            continue
        html = _DOCUMENTATION.findall(own)[0]
        ports = re.findall(r"^\s*(?:input|output)\s+\w+\s+(\w+)", own, re.M)
        missing = [p for p in ports if p not in html]
        assert not missing, f"{name}: documentation does not mention {missing}"


def test_every_file_is_in_its_package_order():
    for directory in sorted({p.parent for p in FILES}):
        order = (directory / "package.order").read_text().split()
        entries = {p.stem for p in directory.glob("*.mo") if p.name != "package.mo"}
        entries |= {d.name for d in directory.iterdir() if (d / "package.mo").exists()}
        assert sorted(order) == sorted(entries), directory
        assert len(order) == len(set(order)), directory


def test_examples_are_in_the_examples_package():
    # every complete model or block outside MVP.Examples is exported as an FMU or is a component
    # of one (the virtual prototype's effects, PrototypeEffects.*); anything else (an example, a
    # test model) belongs in MVP.Examples
    from mvp.fmu.export import MODELICA_MODELS
    exported = set(MODELICA_MODELS) | {"Controller", "SweepController"}
    components = {m for model in exported for m in
                  re.findall(r"^\s*(?:\w+\.)*(\w+)\s+\w+\s*\(", (PACKAGE / f"{model}.mo").read_text(), re.M)}
    for path, kind, name, own in ALL:
        partial = re.match(r"\s*partial\b", own) is not None
        if kind in ("model", "block") and not partial and path.parent.name != "Examples":
            assert name in exported | components, \
                f"{path.relative_to(MODELICA_DIR)}: {name} is not exported: move it to MVP.Examples"
    assert any(path.parent.name == "Examples" and kind == "model" for path, kind, _, _ in ALL)


def test_rumoca_parses_every_file_without_a_diagnostic():
    import rumoca
    for path in FILES:
        assert rumoca.validate(str(path)) == [], path


def test_controller_is_a_block():
    # Rumoca's galec-production target accepts a block (inputs and outputs only across its
    # boundary), and PlatformData, which it extends, is a block too (a block may not extend a model)
    kinds = {name: kind for _, kind, name, _ in ALL}
    assert kinds["Controller"] == "block" and kinds["PlatformData"] == "block"
