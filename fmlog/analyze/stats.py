"""The statistics behind every claim in the tables: Wilson intervals and the exact McNemar test.

Sits under `analyze`: `success_table` puts a Wilson 95 % interval next to each success rate, and
`paired` compares two initializers on the same problems with McNemar's exact test (a two-sided
binomial test on the discordant pairs). Plain Python (math.comb), so the numbers are exact and
need no distribution library.
"""

from __future__ import annotations

import math

from fmlog.errors import ConfigError

Z_95 = 1.959963984540054  # two-sided 95 % normal quantile
ALPHA = 0.05


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion -> (low, high) as fractions in [0, 1].

    Newcombe (1998), method 3; for n = 0 the interval is (0, 1) (nothing is known).
    """
    if n < 0 or not 0 <= successes <= max(n, 0):
        raise ConfigError(f"wilson_interval: successes={successes}, n={n}; need 0 <= successes <= n")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    low, high = max(0.0, centre - half), min(1.0, centre + half)
    if successes == 0:
        low = 0.0
    if successes == n:
        high = 1.0
    return low, high


def mcnemar_exact(left_only: int, right_only: int) -> float:
    """Two-sided exact McNemar p-value from the discordant counts.

    left_only: problems the left method solves and the right does not; right_only: the reverse.
    p = min(1, 2 P(X <= min(b, c))), X ~ Binomial(b + c, 1/2); 1.0 when there are no discordant pairs.
    """
    if left_only < 0 or right_only < 0:
        raise ConfigError(f"mcnemar_exact: counts {left_only}, {right_only}; need non-negative integers")
    n = left_only + right_only
    if n == 0:
        return 1.0
    k = min(left_only, right_only)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2.0 * tail)


def verdict(left_rate: float | None, right_rate: float | None, p_value: float | None, op: str = ">",
            alpha: float = ALPHA) -> str:
    """The claim `left op right` (op ">" or ">=") on paired data -> "holds" (left ahead, p < alpha),
    "fails" (right ahead, p < alpha), "undecided" (p >= alpha) or "n/a" (a side not evaluated).

    Without a p-value (the paper's rates: no per-problem data) the raw rates decide, holds or fails.
    """
    if op not in (">", ">="):
        raise ConfigError(f"verdict: op={op!r}; allowed '>', '>='")
    if left_rate is None or right_rate is None:
        return "n/a"
    if p_value is None:
        return "holds" if (left_rate > right_rate if op == ">" else left_rate >= right_rate) else "fails"
    if p_value >= alpha or left_rate == right_rate:
        return "undecided"
    return "holds" if left_rate > right_rate else "fails"
