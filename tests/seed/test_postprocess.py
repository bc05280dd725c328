"""Learned seeds are anchored to start/goal and low-passed in time before they leave the initializer."""

import torch

from fmlog.seed.initializers import anchor_endpoints, smooth_in_time


def test_anchor_endpoints_hits_start_and_goal_exactly_without_end_velocity():
    gen = torch.Generator().manual_seed(0)
    q = torch.randn(4, 128, 6, generator=gen, dtype=torch.float64)
    start, goal = torch.zeros(6, dtype=torch.float64), torch.ones(6, dtype=torch.float64)
    out = anchor_endpoints(q, start, goal)
    torch.testing.assert_close(out[:, 0], start.expand(4, 6), rtol=0, atol=1e-12)
    torch.testing.assert_close(out[:, -1], goal.expand(4, 6), rtol=0, atol=1e-12)
    # the correction itself adds (almost) no velocity at the ends: first differences unchanged there
    torch.testing.assert_close(out[:, 1] - out[:, 0], q[:, 1] - q[:, 0], rtol=0, atol=1e-4)


def test_smoothing_keeps_straight_lines_and_endpoints_and_removes_waypoint_noise():
    t = torch.linspace(0, 1, 128, dtype=torch.float64)[None, :, None]
    line = (t * torch.arange(1, 7, dtype=torch.float64)).expand(2, 128, 6)
    torch.testing.assert_close(smooth_in_time(line, 3.0), line)
    noisy = line + 0.02 * torch.randn(2, 128, 6, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    out = smooth_in_time(noisy, 3.0)
    torch.testing.assert_close(out[:, [0, -1]], noisy[:, [0, -1]])
    acc = lambda x: (x[:, 2:] - 2 * x[:, 1:-1] + x[:, :-2]).abs().max()  # noqa: E731
    assert acc(out) < 0.1 * acc(noisy)


def test_best_checkpoint_rule_uses_the_seen_validation_loss():
    from fmlog.seed.train import _is_best

    h = [{"val_seen_loss": 1.0, "val_unseen_loss": 0.5}, {"val_seen_loss": 0.8, "val_unseen_loss": 0.9}]
    assert _is_best(h, "seen")
    h.append({"val_seen_loss": 0.9, "val_unseen_loss": 0.1})
    assert not _is_best(h, "seen")
    assert not _is_best([{"train_loss": 1.0}], "seen")  # no validation split: never "best"
