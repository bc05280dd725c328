"""Wilson intervals and the exact McNemar test against independent answers (published values,
hand-computed binomial tails, scipy's binomial test)."""

import math

import pytest
from scipy.stats import binomtest

from fmlog.analyze.stats import mcnemar_exact, verdict, wilson_interval
from fmlog.errors import ConfigError


@pytest.mark.parametrize("k, n, low, high", [
    # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score, no continuity correction)
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
])
def test_wilson_matches_newcombe(k, n, low, high):
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(low, abs=5e-5) and hi == pytest.approx(high, abs=5e-5)


def test_wilson_matches_scipy_and_edges():
    for k, n in ((0, 7), (3, 7), (7, 7), (68, 84), (26, 35)):
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert wilson_interval(k, n) == (pytest.approx(ci.low, abs=1e-12), pytest.approx(ci.high, abs=1e-12))
    assert wilson_interval(0, 0) == (0.0, 1.0)
    assert wilson_interval(5, 5)[1] == 1.0 and wilson_interval(0, 5)[0] == 0.0
    with pytest.raises(ConfigError, match="successes"):
        wilson_interval(6, 5)


def test_mcnemar_exact_hand_computed():
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(1, 7) == pytest.approx(2 * (1 + 8) / 2**8)  # 0.0703
    assert mcnemar_exact(7, 1) == mcnemar_exact(1, 7)
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32)  # 0.0625: five to none is not yet significant
    assert mcnemar_exact(0, 6) == pytest.approx(2 / 64)  # 0.03125: six to none is
    assert mcnemar_exact(4, 4) == 1.0
    assert mcnemar_exact(3, 4) == 1.0  # two-sided tail capped at 1


def test_mcnemar_matches_scipy_binomial_test():
    for b, c in ((2, 9), (10, 21), (30, 45), (0, 12), (50, 50)):
        expected = binomtest(min(b, c), b + c, 0.5).pvalue
        assert mcnemar_exact(b, c) == pytest.approx(expected, rel=1e-9)
    assert mcnemar_exact(200, 260) == pytest.approx(
        min(1.0, 2 * sum(math.comb(460, i) for i in range(201)) / 2**460), rel=1e-12)
    with pytest.raises(ConfigError):
        mcnemar_exact(-1, 2)


def test_verdict_rules():
    assert verdict(80.0, 60.0, 0.01) == "holds"
    assert verdict(60.0, 80.0, 0.01) == "fails"
    assert verdict(80.0, 60.0, 0.05) == "undecided"  # p >= 0.05
    assert verdict(70.0, 70.0, 1.0, ">=") == "undecided"
    assert verdict(None, 60.0, None) == "n/a"
    assert verdict(70.0, 70.0, None, ">=") == "holds" and verdict(70.0, 70.0, None, ">") == "fails"
    with pytest.raises(ConfigError, match="op"):
        verdict(1.0, 2.0, 0.5, "<")
