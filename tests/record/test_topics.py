"""One home for topic names: `fmlog.record.topics`. A literal topic anywhere else in fmlog/ fails here."""

import ast
import re
from pathlib import Path

import fmlog
from fmlog.record import topics as tp

PACKAGE = Path(fmlog.__file__).parent
ROOTS = sorted({t.split("/")[1] for t in tp.TOPICS})  # run, scene, camera, perception, seed, ...
LITERAL = re.compile(r"^-?\s*/(%s)(/|$)" % "|".join(map(re.escape, ROOTS)))


def topic_literals(source: str) -> list[tuple[int, str]]:
    """(line, text) of every string constant (f-string parts included) that starts like a topic."""
    hits = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and LITERAL.match(node.value):
            hits.append((node.lineno, node.value))
    return sorted(hits)


def test_topics_come_from_topics_py():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path == Path(tp.__file__):
            continue
        found += [f"{path.relative_to(PACKAGE.parent)}:{line}: {text!r}"
                  for line, text in topic_literals(path.read_text())]
    assert not found, "topic literals outside fmlog/record/topics.py:\n" + "\n".join(found)


def test_the_scan_catches_literals_and_fstring_parts():
    src = 'a = "/scene/robot"\nb = f"/camera/{i}/depth"\nc = "/metrics"\nd = "//"\ne = "/tmp/x"\nf = "a/scene"\n'
    assert [t for _, t in topic_literals(src)] == ["/scene/robot", "/camera/", "/metrics"]


def test_every_named_topic_is_in_the_table():
    named = {v for k, v in vars(tp).items() if k.isupper() and isinstance(v, str) and v.startswith("/")}
    roots = {tp.SCENE, tp.CAMERA, tp.PERCEPTION, tp.SEED, tp.OPTIMIZE, tp.IK, tp.ROBOT, tp.SESSION}  # entity roots, not topics
    assert named - roots <= set(tp.TOPICS)
    assert tp.RUN_METADATA in tp.TOPICS
