"""Learning sanity: the tiny networks overfit a handful of synthetic problems."""

import torch

from fmlog.seed import SeedCondition, make_initializer


def test_fm_loss_falls_at_least_5x_in_150_steps(fm_run):
    h = fm_run.history
    assert len(h) == 150 and h[0]["val_train_loss"] > 1.0  # ~ Var(x1) + Var(x0) = 2 at init
    assert h[-1]["val_train_loss"] < h[0]["val_train_loss"] / 5
    assert h[-1]["lr"] < h[len(h) // 2]["lr"] < 5e-3  # cosine decay after warm-up


def test_transformer_loss_falls_at_least_20x_in_100_steps(tf_run):
    h = tf_run.history
    assert h[-1]["val_train_loss"] < h[0]["val_train_loss"] / 20


def mean_abs_error(name, run_dir, data, gen):
    init = make_initializer(name, run_dir)
    errs = []
    for i in range(len(data)):
        c = SeedCondition(data.start_rad[i], data.goal_rad[i], data.clouds[i, 1])
        errs.append(float((init.sample(c, 10, gen).trajectories_rad - data.trajectories_rad[i]).abs().mean()))
    return sum(errs) / len(errs)


def test_trained_initializers_beat_linear_on_what_they_saw(fm_run, tf_run, overfit_data):
    # The detour's side is only in the cloud: linear interpolation cannot know it.
    gen = torch.Generator().manual_seed(0)
    linear = mean_abs_error("linear", None, overfit_data, gen)
    assert mean_abs_error("fm-2", fm_run.out_dir, overfit_data, gen) < 0.7 * linear
    assert mean_abs_error("transformer", tf_run.out_dir, overfit_data, gen) < 0.6 * linear
