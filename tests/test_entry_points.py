"""`python -m fmlog` works like the `fmlog` script; light modules stay light."""

import subprocess
import sys

from fmlog.cli import COMMANDS


def test_python_dash_m_fmlog_dispatches_like_the_script():
    r = subprocess.run([sys.executable, "-m", "fmlog", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and all(name in r.stdout for name in COMMANDS)
    r = subprocess.run([sys.executable, "-m", "fmlog", "scene", "--env", "9", "--seed", "0", "--out", "x.json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "env" in r.stderr


def test_constants_topics_and_names_import_without_torch():
    mods = "fmlog.scene.types, fmlog.seed.registry, fmlog.record.topics, fmlog.analyze.load"
    code = f"import sys, {mods}; sys.exit('torch' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
