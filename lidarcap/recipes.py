"""Named training recipes: the model and training settings that go together (docs/LIDARCAP.md).

``official`` is the official code's model and optimiser (for a GPU). ``cpu`` is the setting that
learned most per minute on a 2-core CPU in the measured comparison of docs/LIDARCAP.md. Every
field can be overridden by the usual ``lidarcap train`` flag; the checkpoint records the recipe's
name and the resolved settings.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from simlidar.errors import fail


@dataclass(frozen=True)
class Recipe:
    """variant, width, dropout: the model (``lidarcap.model.ModelConfig``); epochs, batch_size,
    lr, weight_decay, schedule (``plateau``: ReduceLROnPlateau on the training loss, as the
    official train.py; ``cosine``: linear warm-up over ``warmup_steps`` then cosine decay to 1 % of
    ``lr``, stepped every batch), augment: training (``lidarcap.train.TrainOptions``)."""

    variant: str
    width: float
    dropout: float
    epochs: int
    batch_size: int
    lr: float
    weight_decay: float
    schedule: str
    warmup_steps: int
    augment: bool

    def to_dict(self) -> dict:
        return asdict(self)


RECIPES: dict[str, Recipe] = {
    # jingyi-zhang/LiDARCap as released: full model, Adam 1e-4 / wd 1e-4, plateau on the training
    # loss, batch 8, 200 epochs, no augmentation in its default config
    "official": Recipe(variant="full", width=1.0, dropout=0.5, epochs=200, batch_size=8, lr=1e-4, weight_decay=1e-4,
                       schedule="plateau", warmup_steps=0, augment=False),
    # 2 CPU cores, ~30 minutes on configs/lidarcap-cpu.yaml's 2,304 windows (docs/LIDARCAP.md)
    "cpu": Recipe(variant="pgru", width=0.25, dropout=0.0, epochs=8, batch_size=8, lr=1e-3, weight_decay=1e-4,
                  schedule="cosine", warmup_steps=100, augment=False),
}  # fmt: skip

FIELDS = tuple(f.name for f in fields(Recipe))


def values(field: str) -> str:
    """Each recipe's value of ``field``, for help texts: "official 200, cpu 8"."""
    return ", ".join(f"{name} {getattr(r, field)}" for name, r in RECIPES.items())


def resolve(name: str, overrides: dict) -> Recipe:
    """The recipe ``name`` with every non-None entry of ``overrides`` (Recipe field names) applied."""
    if name not in RECIPES:
        raise fail("--recipe", None, f"one of {sorted(RECIPES)}, got {name!r}")
    unknown = set(overrides) - set(FIELDS)
    if unknown:
        raise ValueError(f"not recipe fields: {sorted(unknown)}")
    return replace(RECIPES[name], **{k: v for k, v in overrides.items() if v is not None})
