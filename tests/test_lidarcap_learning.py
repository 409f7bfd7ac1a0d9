"""Learning (must show): a short CPU training on a small simulated set beats the untrained model
and the mean-pose baseline on held-out simulated sequences (docs/LIDARCAP.md, "Learning")."""

import os

import pytest
import torch

from simlidar.body import load_body
from simlidar.formats.lidarcap import export_lidarcap
from simlidar.generate.config import load_generation_config
from simlidar.generate.engine import run_generation
from lidarcap.checkpoint import load_checkpoint, model_from_checkpoint
from lidarcap.evaluate import evaluate_file
from lidarcap.model import LiDARCap, ModelConfig
from lidarcap.train import TrainOptions, train

MOTIONS = ["walking", "squatting", "waving", "jumping_jacks"]
WIDTH, BATCH, DROPOUT = 0.125, 4, 0.0  # 1/8 of the official channels, no dropout: a small model on a small set


def learning_config(seed: int, duration_s: float, repeats: int) -> dict:
    """Four motions x two bodies x repeats, one person standing (or walking off) 12-20 m ahead,
    facing the sensor, azimuth drawn per sequence."""
    return {"name": f"learn-{seed}", "seed": seed, "duration_s": duration_s, "repeats": repeats, "sensors": ["lidarhuman26m"],
            "scenes": ["open-field"], "motions": MOTIONS, "bodies": {"model": "open", "count": 2},
            "placements": [{"type": "standing", "distance": [12.0, 20.0], "facing_deg": 0.0}],
            "simulation": {"store": "people"}}  # fmt: skip


def simulate(seed: int, duration_s: float, repeats: int, folder, name: str, data_dir) -> None:
    cfg = load_generation_config(learning_config(seed, duration_s, repeats), source="test_lidarcap_learning")
    manifest = run_generation(cfg, folder, quiet=True)
    export_lidarcap(folder, manifest, test_fraction=0.0)  # everything in lidarcap_train.hdf5
    os.replace(folder / "lidarcap_train.hdf5", data_dir / name)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("learning")
    data = root / "data"
    data.mkdir()
    simulate(0, 2.0, 2, root / "sim_train", "lidarcap_train.hdf5", data)  # 16 sequences x 20 frames
    simulate(1, 1.6, 1, root / "sim_val", "lidarcap_test.hdf5", data)  # other seeds: 8 x 16 frames
    return data


def _train_and_score(data, out, variant: str, epochs: int, lr: float) -> tuple[dict, dict, dict]:
    config = ModelConfig(width=WIDTH, dropout=DROPOUT, variant=variant)
    body = load_body("open")
    torch.manual_seed(0)
    untrained = evaluate_file(LiDARCap(config), body, data / "lidarcap_test.hdf5")["model"]
    last = train(data, out, config, TrainOptions(epochs=epochs, batch_size=BATCH, lr=lr))
    state = load_checkpoint(last)
    res = evaluate_file(model_from_checkpoint(state), body, data / "lidarcap_test.hdf5", state["mean_rotmats"])
    print(f"{variant}: MPJPE untrained {untrained['mpjpe_mm']:.0f}, mean pose {res['mean_pose']['mpjpe_mm']:.0f}, "
          f"trained {res['model']['mpjpe_mm']:.0f} mm")
    return untrained, res["model"], res["mean_pose"]


@pytest.mark.slow
def test_short_training_beats_the_untrained_model_and_the_mean_pose(data, tmp_path):
    """The paper's P++/GRU variant (stage 1: joints) learns within two minutes of CPU."""
    untrained, trained, mean_pose = _train_and_score(data, tmp_path / "run", "pgru", epochs=40, lr=1e-3)
    assert trained["mpjpe_mm"] < 0.3 * untrained["mpjpe_mm"]
    assert trained["mpjpe_mm"] < 0.8 * mean_pose["mpjpe_mm"]
    assert trained["pa_mpjpe_mm"] < mean_pose["pa_mpjpe_mm"]
    assert trained["pck_0.5"] > mean_pose["pck_0.5"]


@pytest.mark.slow
def test_full_model_learns(data, tmp_path):
    """The full model (ST-GCN rotations -> SMPL joints) learns too, more slowly on CPU: after a
    short run it is far below the untrained model (docs/LIDARCAP.md has a longer run)."""
    untrained, trained, _ = _train_and_score(data, tmp_path / "run", "full", epochs=30, lr=3e-3)
    assert trained["mpjpe_mm"] < 0.5 * untrained["mpjpe_mm"]
