"""Rebuilding the open body from anny reproduces the shipped file (small sample count, slow)."""

from __future__ import annotations

import numpy as np
import pytest


def test_shipped_bodies_record_what_built_them():
    from simlidar.body.arrays import read_smpl_npz
    from simlidar.body.build_open import BUILD_PACKAGES
    from simlidar.body.loader import builtin_path

    for name in ("open", "open-child"):
        built = read_smpl_npz(builtin_path(name)).meta.get("built_with", {})
        assert set(built) == set(BUILD_PACKAGES), f"{name}: meta.built_with {built}"
        assert all(v and v != "not installed" for v in built.values())


def test_rebuild_extra_pins_the_anny_that_built_the_shipped_body():
    import tomllib
    from pathlib import Path

    from simlidar.body.arrays import read_smpl_npz
    from simlidar.body.loader import builtin_path

    want = read_smpl_npz(builtin_path("open")).meta["built_with"]["anny"]
    extras = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    for extra in ("test", "build-body"):
        assert f"anny=={want}" in extras[extra], f"[{extra}] must pin anny=={want}: {extras[extra]}"


@pytest.mark.slow
def test_rebuild_matches_shipped_open_body(tmp_path):
    from importlib.metadata import version

    pytest.importorskip("anny")
    from simlidar.body.arrays import read_smpl_npz, write_open_npz
    from simlidar.body.build_open import build_open_body
    from simlidar.body.loader import builtin_path

    shipped = read_smpl_npz(builtin_path("open"))
    want, have = shipped.meta["built_with"]["anny"], version("anny")
    if have != want:
        pytest.fail(f"the shipped open body was built with anny {want}, this environment has anny {have}: "
                    f"pip install 'anny=={want}' to check the rebuild (docs/BODY.md)")
    small = build_open_body(samples=200, seed=1)
    write_open_npz(tmp_path / "open.npz", small)
    again = read_smpl_npz(tmp_path / "open.npz")
    # the rig (grouped skin weights, faces) is phenotype-independent: identical
    np.testing.assert_array_equal(again.faces, shipped.faces)
    np.testing.assert_allclose(again.weights, shipped.weights, atol=1e-6)
    # template (the PCA mean) and regressed joints agree within a few mm from 200 other samples
    assert np.abs(again.v_template - shipped.v_template).max() < 0.02
    ja, js = again.j_regressor @ again.v_template, shipped.j_regressor @ shipped.v_template
    assert np.linalg.norm(ja - js, axis=1).max() < 0.02
    # the same height direction: first component's height change agrees in sign and size
    def dh(a):
        v = a.v_template + a.shapedirs[:, :, 0]
        return (v[:, 1].max() - v[:, 1].min()) - (a.v_template[:, 1].max() - a.v_template[:, 1].min())
    assert dh(again) > 0 and abs(dh(again) - dh(shipped)) < 0.02
    # deterministic: the same seed twice gives the same arrays
    twice = build_open_body(samples=200, seed=1)
    np.testing.assert_allclose(twice.v_template, small.v_template, atol=1e-9)
    np.testing.assert_allclose(twice.j_regressor, small.j_regressor, atol=1e-9)


def _anny_pair(quad, along_ac):
    """A quad's two triangles as anny emits them (``_split_quad1`` / ``_split_quad2``)."""
    a, b, c, d = quad
    return [[a, b, c], [c, d, a]] if along_ac else [[a, b, d], [d, b, c]]


def test_quads_are_split_the_same_way_whichever_way_anny_split_them():
    """The rebuild's faces cannot depend on the CPU: a quad whose diagonals tie (a square, and one
    whose diagonals differ by a few ulp, as on anny's symmetric mesh) comes out split along b-d
    whichever split the input had; a clear winner is split along its shorter diagonal."""
    from simlidar.body.build_open import canonical_triangles

    v = np.array([
        [0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],  # a unit square: an exact tie
        [0, 0, 1], [1, 0, 1], [1, 1 - 1e-15, 1], [0, 1, 1],  # a-c shorter by rounding only: a tie
        [0, 0, 2], [3, 0, 2], [3.2, 1, 2], [0, 1, 2],  # a-c (0-10) longer than b-d (9-11)
        [0, 0, 3], [1, 0, 3], [0.2, 1, 3], [0, 1, 3],  # a-c (12-14) shorter than b-d (13-15)
    ], dtype=np.float64)
    quads = [(0, 1, 2, 3), (4, 5, 6, 7), (8, 9, 10, 11), (12, 13, 14, 15)]
    want = np.array(sum((_anny_pair(q, along_ac=i == 3) for i, q in enumerate(quads)), []))
    for splits in ([True] * 4, [False] * 4, [True, False, True, False]):
        faces = np.array(sum((_anny_pair(q, s) for q, s in zip(quads, splits)), []))
        np.testing.assert_array_equal(canonical_triangles(faces, v), want)


def test_shipped_bodies_share_one_triangulation():
    """Both shipped bodies were re-split by the same rule from the same quads."""
    from simlidar.body.arrays import read_smpl_npz
    from simlidar.body.loader import builtin_path

    np.testing.assert_array_equal(read_smpl_npz(builtin_path("open")).faces, read_smpl_npz(builtin_path("open-child")).faces)
