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
WIDTH, LR, BATCH, EPOCHS = 0.125, 5e-3, 2, 60  # 1/8 of the official channels; 480 training steps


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


@pytest.mark.slow
def test_short_training_beats_the_untrained_model_and_the_mean_pose(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    simulate(0, 2.0, 2, tmp_path / "sim_train", "lidarcap_train.hdf5", data)  # 16 sequences x 20 frames
    simulate(1, 1.6, 1, tmp_path / "sim_val", "lidarcap_test.hdf5", data)  # other seeds: 8 x 16 frames
    config = ModelConfig(width=WIDTH)
    body = load_body("open")
    torch.manual_seed(0)
    untrained = evaluate_file(LiDARCap(config), body, data / "lidarcap_test.hdf5")["model"]
    last = train(data, tmp_path / "run", config, TrainOptions(epochs=EPOCHS, batch_size=BATCH, lr=LR))
    state = load_checkpoint(last)
    res = evaluate_file(model_from_checkpoint(state), body, data / "lidarcap_test.hdf5", state["mean_rotmats"])
    trained, mean_pose = res["model"], res["mean_pose"]
    print(f"MPJPE untrained {untrained['mpjpe_mm']:.0f}, mean pose {mean_pose['mpjpe_mm']:.0f}, trained {trained['mpjpe_mm']:.0f} mm")
    assert trained["mpjpe_mm"] < 0.6 * untrained["mpjpe_mm"]
    assert trained["mpjpe_mm"] < mean_pose["mpjpe_mm"]
    assert trained["pck_0.5"] > mean_pose["pck_0.5"]
