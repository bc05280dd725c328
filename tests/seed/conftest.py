import pytest
import torch

from fmlog.seed.train import TrainConfig, train

from .synthetic import synthetic_set


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def overfit_data():
    return synthetic_set(8, seed=0)


def _overfit(kind, epochs, data, root):
    torch.set_num_threads(1)
    cfg = TrainConfig(preset="tiny", epochs=epochs, batch_size=8, lr=5e-3, warmup_epochs=5, weight_decay=0.0, progress=False)
    return train(kind, data, {"train": data}, cfg, root / kind)


@pytest.fixture(scope="session")
def fm_run(overfit_data, tmp_path_factory):
    """The tiny FM net overfitted on 8 synthetic problems (150 steps, ~10 s)."""
    return _overfit("fm", 150, overfit_data, tmp_path_factory.mktemp("runs"))


@pytest.fixture(scope="session")
def tf_run(overfit_data, tmp_path_factory):
    """The tiny Transformer overfitted on the same problems (100 steps)."""
    return _overfit("transformer", 100, overfit_data, tmp_path_factory.mktemp("runs"))
