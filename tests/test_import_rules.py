"""The import rules of docs/CONTRACTS.md, checked on the source (a small AST walk, no imports run):
rooms (the top-level packages of fmlog) import only rooms below them, so there is no circle; only
`record` imports mcap and rerun; only `analyze`, `record` and `batch` import polars."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "fmlog"

# Room -> level: a room imports only rooms of a lower level (stages of one level never each other).
LEVELS = {
    "errors": 0, "configs": 1, "revision": 1, "lazy": 1, "device": 1, "rotations": 1, "outputs": 1, "__init__": 1.5,
    "inputs": 1.5,
    "robot": 2, "scene": 3, "field": 4,
    "render": 5, "segment": 5, "reconstruct": 5, "check": 5, "optimize": 5, "expert": 5,
    "seed": 6, "record": 7, "plan": 8, "session": 8.5, "batch": 9, "analyze": 10, "cli": 11,
    "__main__": 12,
}
ONLY = {"mcap": {"record"}, "mcap_protobuf": {"record"}, "rerun": {"record"}, "rerun_bindings": {"record"},
        "polars": {"analyze", "record", "batch"}}


def _room(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports(path: Path):
    """(line, absolute module name) of every import in the file, function-level ones included."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}:{node.lineno}: relative import (fmlog imports absolutely)"
            yield node.lineno, node.module
            for a in node.names:
                yield node.lineno, f"{node.module}.{a.name}"


def _edges():
    for path in sorted(PACKAGE.rglob("*.py")):
        room = _room(path)
        for line, name in _imports(path):
            yield path, line, room, name


def test_every_room_has_a_level():
    rooms = {_room(p) for p in PACKAGE.rglob("*.py")}
    assert rooms <= set(LEVELS), f"rooms without a level in this test (and in docs/CONTRACTS.md): {rooms - set(LEVELS)}"


def test_no_arrow_up_and_so_no_circle():
    bad = []
    for path, line, room, name in _edges():
        parts = name.split(".")
        if parts[0] != "fmlog" or len(parts) < 2:
            continue
        target = parts[1] if (PACKAGE / parts[1]).is_dir() or (PACKAGE / f"{parts[1]}.py").is_file() else "__init__"
        if target != room and LEVELS[target] >= LEVELS[room]:
            bad.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {room} (level {LEVELS[room]}) imports {name} "
                       f"(level {LEVELS[target]})")
    assert not bad, "imports that point up or sideways:\n" + "\n".join(sorted(set(bad)))


def test_heavy_libraries_stay_in_their_rooms():
    bad = sorted({f"{path.relative_to(PACKAGE.parent)}:{line}: {room} imports {name}"
                  for path, line, room, name in _edges()
                  if name.split(".")[0] in ONLY and room not in ONLY[name.split(".")[0]]})
    assert not bad, "\n".join(bad)
