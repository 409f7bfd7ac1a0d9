"""Who stands in front of the sensor: the body shapes and clothing of a sweep's tracks and of a
generation config's bodies (``bodies.population``).

A sensor file describes a device, not the people a dataset filmed with it; a population does.

- ``mean``: body 1 the mean shape, bodies 2..K betas ~ N(0, 1), unclothed (analytic checks).
- ``paper``: LiDARHuman26M's (LiDARCap, CVPR 2022: 13 volunteers, 11 men and 2 women, everyday
  clothes): heights ~ N(1.72, 0.07) m, each body in an outfit drawn from ``PAPER_CLOTHING``, the
  tracks doing ``PAPER_MOTIONS`` in turn.
- ``realistic``: US adults, sex drawn 50/50 per body, heights from NHANES 2015-2018
  (``NHANES_HEIGHTS_M``) clipped to [1.45, 2.05] m, each body in an outfit drawn from every outfit
  of the catalogue (``simlidar.body.clothing.OUTFITS``), the tracks doing ``PAPER_MOTIONS``.

Heights are set through beta_1 (the open body's height axis, ~9.8 cm per unit; the other
components leave the height within 2 mm), betas 2..10 ~ N(0, 1) (the open body's adult build:
weight, muscle, proportions). ``simlidar sweep distance`` uses a preset's dataset population
(``DATASET_POPULATION``: ``lidarhuman26m`` -> ``paper``), every other sensor ``realistic``, unless
``--population`` says otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simlidar.body.clothing import OUTFITS, draw_outfit

# the volunteers' clothes, assumed (the paper does not say): warm-weather everyday wear (the authors'
# Xiamen is subtropical), T-shirts with jeans or shorts, one entry in six a skirt (2 of the 13 were
# women); an entry drawn per body, uniformly
PAPER_CLOTHING = ("tshirt_jeans", "tshirt_jeans", "tshirt_jeans", "tshirt_shorts", "tshirt_shorts", "top_skirt")
# the paper's "20 kinds of daily motions (walking, swimming, running, phoning, bowing, etc.)": every
# library action but sitting (the sweep's open field has no seat), one per track in turn
PAPER_MOTIONS = ("walking", "running", "side_stepping", "turning_around", "standing", "looking_around", "phoning",
                 "waving", "clapping", "boxing", "raising_hands", "arm_circles", "stretching", "swimming", "bowing",
                 "picking_up", "squatting", "lunging", "kicking", "jumping", "jumping_jacks")


# NHANES 2015-2018 adults (20 years and over), standing height: Fryar CD, Carroll MD, Gu Q, Afful J,
# Ogden CL. Anthropometric reference data for children and adults: United States, 2015-2018. National
# Center for Health Statistics, Vital Health Stat 3(46), 2021: mean height of men 175.4 cm, of
# women 161.7 cm. The report gives percentiles, not SDs: the SDs here are approximate, derived from
# its 5th-95th percentile spans ((p95 - p5) / (2 x 1.645): men ~7.4 cm, women ~6.8 cm).
# (weight, mean m, sd m) per component: men, women (sex drawn 50/50 per body).
NHANES_HEIGHTS_M = ((0.5, 1.754, 0.074), (0.5, 1.617, 0.068))
REALISTIC_HEIGHT_CLIP_M = (1.45, 2.05)  # drawn heights are clipped to this band, m


@dataclass(frozen=True)
class Population:
    """``bodies``: the default number of bodies; ``heights``: a mixture of normal height
    distributions, (weight, mean m, sd m) per component, set through beta_1 (empty: body 1 the mean
    shape, the others betas ~ N(0, 1)); ``height_clip_m``: (min, max) m the drawn heights are
    clipped to (None: not clipped); ``clothing``: the outfits or garments drawn per body (empty:
    unclothed); ``motions``: library actions given to the tracks in turn (empty: standing)."""

    name: str
    description: str
    bodies: int
    heights: tuple[tuple[float, float, float], ...] = ()
    clothing: tuple[str, ...] = ()
    motions: tuple[str, ...] = ()
    height_clip_m: tuple[float, float] | None = None


POPULATIONS: dict[str, Population] = {p.name: p for p in (
    Population("mean", "body 1 the mean shape, bodies 2..K betas ~ N(0, 1), unclothed", 1),
    Population("paper", "LiDARHuman26M's 13 volunteers: heights ~ N(1.72, 0.07) m, everyday clothes, daily actions",
               13, ((1.0, 1.72, 0.07),), PAPER_CLOTHING, PAPER_MOTIONS),
    Population("realistic", "adults, half men, half women: NHANES 2015-2018 heights (175.4 +- 7.4 cm, 161.7 +- 6.8 cm), "
                            "every outfit of the catalogue, daily actions",
               20, NHANES_HEIGHTS_M, tuple(OUTFITS), PAPER_MOTIONS, REALISTIC_HEIGHT_CLIP_M),
)}  # fmt: skip

DATASET_POPULATION = {"lidarhuman26m": "paper"}  # presets standing for a dataset's sensor -> its population
DEFAULT_POPULATION = "realistic"  # every other sensor's, and a generation config's (bodies.population)


def check_population(name: str) -> str:
    """``name`` when it names a population; else a ValueError listing them (for schema validators)."""
    if name not in POPULATIONS:
        raise ValueError(f"one of {', '.join(POPULATIONS)}")
    return name


def dataset_population(sensor: str) -> str:
    """The population a sweep of ``sensor`` (a preset name or a YAML path) uses by default."""
    return DATASET_POPULATION.get(sensor, DEFAULT_POPULATION)


def rest_height(body, betas: np.ndarray) -> np.ndarray:
    """(B,) standing height (top of the head to the soles at the rest T-pose, m) of betas (B, K):
    the extent in y of the shaped template (the shape blend shapes' y rows only)."""
    b = np.asarray(betas, dtype=np.float64)
    sd_y = body.shapedirs[:, 1, : b.shape[1]].double().cpu().numpy()  # (V, K)
    y = body.v_template[:, 1].double().cpu().numpy() + b @ sd_y.T  # (B, V)
    return y.max(1) - y.min(1)


def betas_for_heights(body, heights_m: np.ndarray, betas: np.ndarray) -> np.ndarray:
    """``betas`` (B, K) with beta_1 set so each body's rest height is ``heights_m`` (B,) (two
    secant steps on the height, which is linear in beta_1 to well under a millimetre)."""
    out = np.array(betas, dtype=np.float64)
    for _ in range(2):
        lo, hi = out.copy(), out.copy()
        lo[:, 0] -= 0.5
        hi[:, 0] += 0.5
        slope = rest_height(body, hi) - rest_height(body, lo)  # m per unit of beta_1
        out[:, 0] += (np.asarray(heights_m) - rest_height(body, out)) / slope
    return out


def shape_generator(seed: int) -> np.random.Generator:
    """The generator a population's heights and builds are drawn from, for master seed ``seed``."""
    return np.random.default_rng([int(seed), 0xB0D1E5])


def draw_heights(population: Population, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(component (B,) int, heights (B,) m) of ``count`` bodies of a population with heights: each
    body's mixture component (drawn only when there are several, e.g. 0 = men, 1 = women of
    ``realistic``), then its height from that component's normal, clipped to ``height_clip_m``."""
    weights, means, sds = (np.array(c, dtype=np.float64) for c in zip(*population.heights))
    if len(weights) == 1:  # one normal: no component drawn (the paper population's draws since its first release)
        comp, heights = np.zeros(count, dtype=np.int64), rng.normal(means[0], sds[0], count)
    else:
        comp = rng.choice(len(weights), size=count, p=weights / weights.sum())
        heights = rng.normal(means[comp], sds[comp])
    if population.height_clip_m is not None:
        heights = np.clip(heights, *population.height_clip_m)
    return comp, heights


def draw_betas(population: Population, body, count: int, seed: int, rng: np.random.Generator) -> np.ndarray:
    """(count, K) betas of ``population``: ``mean``: body 1 zero, the others N(0, 1) from ``rng``;
    with heights: heights (``draw_heights``) then builds (betas 2..K ~ N(0, 1)) from
    ``shape_generator(seed)``, beta_1 set to each height (``betas_for_heights``)."""
    k = body.num_betas
    if not population.heights:
        return np.stack([np.zeros(k)] + [rng.normal(0.0, 1.0, k) for _ in range(count - 1)])
    own = shape_generator(seed)
    _, heights = draw_heights(population, count, own)
    return betas_for_heights(body, heights, own.normal(0.0, 1.0, (count, k)))


def draw_bodies(population: Population, body, count: int, seed: int, rng: np.random.Generator,
                clothing: tuple[str, ...] | None = None) -> list[tuple[np.ndarray, dict | None]]:
    """``count`` bodies of ``population``: (betas (K,), clothing record or None) each. ``clothing``
    overrides the population's (() = unclothed). The ``mean`` population draws its betas from
    ``rng`` as sweeps always have; heights and builds (``draw_betas``), and every outfit (body k:
    seed (seed, k)), come from generators of their own, so ``rng`` draws the same whatever the clothing."""
    betas = draw_betas(population, body, count, seed, rng)
    entries = population.clothing if clothing is None else clothing
    return [(b, draw_outfit(entries, (seed, i)) if entries else None) for i, b in enumerate(betas)]
