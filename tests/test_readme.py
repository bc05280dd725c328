"""The README's Python quickstart runs as written, prints what its comment says, and leaves a run
folder that replays bit-identically and whose MCAP plays the robot's motion (mcap's own reader)."""

import contextlib
import io
import os
import re
from pathlib import Path

import fmlog

README = Path(__file__).resolve().parents[1] / "README.md"


def quickstart() -> str:
    text = README.read_text()
    section = text.split("## Python quickstart", 1)[1]
    (block,) = re.findall(r"```python\n(.*?)```", section.split("\n## ", 1)[0], flags=re.S)
    return block


def test_readme_is_a_front_door():
    assert len(README.read_text().splitlines()) <= 120
    assert len(quickstart().strip().splitlines()) <= 5


def test_readme_quickstart_runs_as_written(tmp_path, monkeypatch):
    from mcap.reader import make_reader

    (tmp_path / "fmlog").symlink_to(Path(fmlog.__file__).parent)  # the repository layout the README assumes
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(quickstart(), "README.md", "exec"), {})
    printed = out.getvalue().strip()
    claimed = re.search(r"print\(.*\)\s*#\s*(.*)", quickstart()).group(1).strip()
    assert printed == claimed  # the README's comment is what the call prints
    run = tmp_path / "recordings" / "quickstart"
    with open(run / "run.mcap", "rb") as f:
        stats = make_reader(f).get_summary()
    frames = [c.id for c in stats.channels.values() if c.topic == "/robot/frames"]
    assert sum(stats.statistics.channel_message_counts[c] for c in frames) == 128  # one per waypoint
    assert os.path.exists(run / "run.rrd") and fmlog.replay(run).identical
