"""Named training recipes: what they resolve to, that flags override them, that a run records them
and that the cosine schedule is the documented curve."""

from __future__ import annotations

import math

import pytest
import torch

from lidarcap import recipes
from lidarcap.checkpoint import load_checkpoint
from lidarcap.cli import main
from lidarcap.model import ModelConfig
from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap
from lidarcap.train import TrainOptions, make_optimiser
from simlidar.body import load_body


def test_official_recipe_is_the_released_code_and_the_previous_defaults():
    r = recipes.RECIPES["official"]
    assert (r.variant, r.width, r.dropout) == ("full", 1.0, 0.5)
    assert (r.epochs, r.batch_size, r.lr, r.weight_decay, r.schedule, r.augment) == (200, 8, 1e-4, 1e-4, "plateau", False)
    # lidarcap train without --recipe trains the official recipe: the defaults are its values
    m, t = ModelConfig(), TrainOptions()
    assert (m.variant, m.width, m.dropout) == (r.variant, r.width, r.dropout)
    assert (t.epochs, t.batch_size, t.lr, t.weight_decay, t.schedule, t.augment) == (
        r.epochs, r.batch_size, r.lr, r.weight_decay, r.schedule, r.augment)


def test_flags_override_a_recipe_and_unknown_names_are_refused():
    r = recipes.resolve("cpu", {"lr": 3e-4, "width": None, "epochs": 2})
    assert r.lr == 3e-4 and r.epochs == 2 and r.width == recipes.RECIPES["cpu"].width
    with pytest.raises(Exception, match="--recipe"):
        recipes.resolve("gpu-fast", {})


def test_cosine_schedule_warms_up_then_decays_to_one_percent():
    model = torch.nn.Linear(2, 2)
    opt, sched = make_optimiser(model, TrainOptions(lr=1e-3, schedule="cosine", warmup_steps=10), steps=100)
    lrs = []
    for _ in range(100):
        lrs.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    assert lrs[0] == pytest.approx(1e-4 * (0.01 + 0.99 * 0.5 * (1 + math.cos(0))))  # 1/10 of the way up
    assert max(lrs) == pytest.approx(lrs[9], rel=1e-6)  # warm-up ends at batch 10 ...
    assert lrs[9] == pytest.approx(1e-3 * (0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * 9 / 100))))  # ... on the cosine
    assert lrs[-1] < 0.02e-3 and all(a >= b for a, b in zip(lrs[10:], lrs[11:]))


def test_train_cli_records_the_recipe_and_its_resolved_settings(tmp_path, capsys):
    body_path = write_stick_body(tmp_path / "stick.npz")
    body = load_body(body_path)
    data = tmp_path / "data"
    write_synthetic_lidarcap(data / "lidarcap_train.hdf5", body, frames_per_seq=(32,), seed=1)
    run = tmp_path / "run"
    assert main(["train", "--data", str(data), "--out", str(run), "--recipe", "cpu", "--epochs", "1", "--width", "0.05",
                 "--body", str(body_path)]) == 0  # fmt: skip
    ckpt = load_checkpoint(run / "last.pt")
    cpu = recipes.RECIPES["cpu"]
    assert ckpt["recipe"] == "cpu"
    assert ckpt["config"]["width"] == 0.05 and ckpt["config"]["variant"] == cpu.variant and ckpt["config"]["dropout"] == cpu.dropout
    opts = ckpt["train_options"]
    assert (opts["epochs"], opts["lr"], opts["schedule"], opts["batch_size"]) == (1, cpu.lr, "cosine", cpu.batch_size)
    assert "recipe cpu:" in capsys.readouterr().out
