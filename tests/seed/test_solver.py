"""The Euler sampler against analytic velocity fields."""

import math

import pytest
import torch

from fmlog.errors import ConfigError
from fmlog.seed.solver import euler_sample


@pytest.mark.parametrize("k", [1, 2, 4, 7])
def test_straight_path_field_is_integrated_exactly(k):
    # The FM-optimal field towards one target: u(x, t) = (x1 - x) / (1 - t). Its flow lines are
    # straight, so Euler with any step count lands exactly on x1.
    g = torch.Generator().manual_seed(k)
    x1 = torch.randn(3, 128, 6, generator=g, dtype=torch.float64)
    x0 = torch.randn(3, 128, 6, generator=g, dtype=torch.float64)
    out = euler_sample(lambda x, t, cond: (cond - x) / (1 - t[:, None, None]), x0, k, cond=x1)
    assert torch.allclose(out, x1, atol=1e-12)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_constant_field_is_exact(k):
    x0 = torch.zeros(2, 128, 6, dtype=torch.float64)
    c = torch.linspace(-1, 1, 6, dtype=torch.float64)
    out = euler_sample(lambda x, t, cond: c.expand_as(x), x0, k)
    assert torch.allclose(out, x0 + c, atol=1e-12)


def test_linear_in_time_field_matches_left_riemann_sum():
    # u = a + b t: exact flow x0 + a + b/2; Euler with K steps gives x0 + a + b (K-1) / (2K).
    a, b, k = 0.3, 2.0, 4
    x0 = torch.ones(1, 128, 6, dtype=torch.float64)
    out = euler_sample(lambda x, t, cond: (a + b * t)[:, None, None].expand_as(x), x0, k)
    assert torch.allclose(out, x0 + a + b * (k - 1) / (2 * k), atol=1e-12)


def test_first_order_convergence_on_exponential_field():
    # u = lambda x: exact x0 e^lambda; Euler error ~ C / K, so doubling K halves it.
    lam, x0 = 0.7, torch.ones(1, 128, 6, dtype=torch.float64)
    errs = [float((euler_sample(lambda x, t, cond: lam * x, x0, k) - math.exp(lam)).abs().max()) for k in (16, 32, 64)]
    assert 1.8 < errs[0] / errs[1] < 2.2 and 1.8 < errs[1] / errs[2] < 2.2


@pytest.mark.parametrize("steps", [0, -1, 1.5, True])
def test_rejects_bad_step_counts_naming_the_value(steps):
    with pytest.raises(ConfigError, match=f"num_steps = {steps!r}"):
        euler_sample(lambda x, t, cond: x, torch.zeros(1, 2, 2), steps)
