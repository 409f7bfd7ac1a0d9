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
