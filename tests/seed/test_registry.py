"""The initializer registry is the one list: make_initializer, CLI help, eval and analyze agree with it."""

import subprocess
import sys

import pytest

from fmlog.analyze.load import INITS, PAPER_METHOD
from fmlog.errors import ConfigError
from fmlog.batch.eval import EvalConfig
from fmlog.seed import make_initializer
from fmlog.seed.registry import INITIALIZER_NAMES, INITIALIZERS, initializer_spec


def test_eval_and_analyze_take_their_lists_from_the_registry():
    assert EvalConfig().inits == INITIALIZER_NAMES == INITS
    assert list(PAPER_METHOD) == list(INITIALIZERS)
    assert PAPER_METHOD["fm-2"] == "FM 2-step"


@pytest.mark.parametrize("command", ["plan", "eval"])
def test_cli_help_lists_every_name(command):
    out = subprocess.run([sys.executable, "-m", "fmlog", command, "--help"], capture_output=True, text=True,
                         timeout=120).stdout
    out = " ".join(out.split())  # argparse wraps help lines
    for name in INITIALIZER_NAMES:
        assert name in out


def test_specs_build_the_initializers_they_name():
    for name in ("linear", "linear-batch"):
        init = make_initializer(name)
        assert init.name == name and init.replicate == INITIALIZERS[name].replicate
    assert initializer_spec("fm-7").num_steps == 7 and initializer_spec("fm-7").checkpoint == "fm"
    for bad in ("fm-0", "fm", "Linear", 3):
        with pytest.raises(ConfigError, match="valid: linear, linear-batch"):
            initializer_spec(bad)
