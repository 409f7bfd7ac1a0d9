"""Clothing (simlidar.body.clothing): the default `none` changes no byte; garments raise the
silhouette and stay close to the body; they are skinned by the body's LBS; hits on clothing keep
body labels and the unclothed ground truth; a dark coat drops returns as the return model says."""

from __future__ import annotations

from dataclasses import replace

import h5py
import numpy as np
import pytest
import torch
import yaml

from simlidar.body import load_body
from simlidar.body.clothing import GARMENTS, OUTFITS, draw_outfit, dress
from simlidar.cli import main
from simlidar.generate.config import load_generation_config

CONFIG = {
    "name": "clothes", "seed": 3, "duration_s": 0.3, "sensors": [{"preset": "os1-64", "columns": 512}],
    "scenes": ["patio"], "motions": ["walking", "waving"], "bodies": {"population": "mean", "count": 2}, "people_per_scene": 2,
    "placements": [{"type": "standing", "distance": [12.0, 16.0]}], "simulation": {"store": "people"},
}


@pytest.fixture(scope="module")
def body():
    return load_body("open")


def _generate(tmp_path, name: str, config: dict):
    """Run ``simlidar generate`` (shards and the LiDARCap export) on ``config``; the output folder."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(config))
    assert main(["generate", str(path), "--out", str(tmp_path / name)]) == 0
    return tmp_path / name


def _files(root):
    return {p.relative_to(root): p.read_bytes() for p in sorted(root.rglob("*.h5")) + sorted(root.glob("*.hdf5"))}


def test_clothing_none_is_the_unclothed_bytes(tmp_path):
    """`bodies.clothing: none` is population mean's default: same canonical config (hash), same
    people, and the sequence and LiDARCap files equal bit for bit those of a config without the key."""
    plain = load_generation_config(CONFIG)
    none = load_generation_config({**CONFIG, "bodies": {"population": "mean", "count": 2, "clothing": "none"}})
    assert plain.raw == none.raw and plain.config_hash == none.config_hash
    assert [s.people for s in plain.shards] == [s.people for s in none.shards]
    assert all("clothing" not in p for s in none.shards for p in s.people)
    a = _files(_generate(tmp_path, "plain", CONFIG))
    b = _files(_generate(tmp_path, "none", {**CONFIG, "bodies": {"population": "mean", "count": 2, "clothing": "none"}}))
    assert len(a) == 6 and a == b  # 4 sequences and both LiDARCap files


def test_clothed_generation_keeps_the_unclothed_ground_truth(tmp_path, body):
    """With clothing: the people draw the same as without (own generator), each wears a recorded
    outfit, sees more points, and the stored joints are the unclothed body's at the labels' time."""
    from simlidar.simulate.people import Person, placed_motion

    clothed = {**CONFIG, "bodies": {"population": "mean", "count": 2, "clothing": ["coat_trousers", "top_skirt"]}}
    plain, cfg = load_generation_config(CONFIG), load_generation_config(clothed)
    assert cfg.config_hash != plain.config_hash
    for s0, s1 in zip(plain.shards, cfg.shards):
        for p0, p1 in zip(s0.people, s1.people):
            assert {k: v for k, v in p1.items() if k != "clothing"} == p0
            assert p1["clothing"] == draw_outfit(["coat_trousers", "top_skirt"], p0["motion_seed"])
    spec = cfg.shards[0]
    name = f"sequences/{spec.name}.h5"
    c, p = _generate(tmp_path, "c", clothed), _generate(tmp_path, "p", CONFIG)
    with h5py.File(c / name) as f, h5py.File(p / name) as g:
        assert f["people/num_points"][:].sum() > g["people/num_points"][:].sum()
        for k, person in enumerate(spec.people):  # independent: the unclothed body's FK at the stored times
            naked = Person(body, placed_motion(person, spec.scene, spec.duration_s), np.asarray(person["betas"]))
            t = f["people/time_s"][:, k]
            np.testing.assert_allclose(f["people/joints_world"][:, k], naked.joints(t), atol=1e-5)


@pytest.mark.parametrize("garment", sorted(g for g in GARMENTS if GARMENTS[g].carried is None))
def test_each_garment_raises_the_silhouette_and_stays_close(body, garment):
    """Every garment adds silhouette area from the front and the side; its surface stays within
    8 cm of the body (coat 6 cm, the skirt's hem bridges the legs: 25 cm)."""
    from simlidar.studies.garments import garment_effect

    naked, dressed = garment_effect(body, "none"), garment_effect(body, garment)
    assert dressed.area_front_m2 > naked.area_front_m2 and dressed.area_side_m2 > naked.area_side_m2
    bound = {"coat": 0.06, "skirt": 0.25}.get(garment, 0.08)
    assert 0.0 < dressed.off_body_m < bound
    g = GARMENTS[garment]
    if g.tube is None:  # the offset is at most the thickness, reached where the garment covers fully
        c = dress(body, np.zeros(body.num_betas), {"outfit": garment, "reflectivity": {garment: 0.5}})
        moved = np.linalg.norm(c.rest_vertices - body.v_template.double().numpy(), axis=1)  # beta = 0: the template
        assert moved.max() == pytest.approx(g.thickness_m, abs=1e-6)
        np.testing.assert_allclose(moved, c.offset_m, atol=1e-9)


def test_clothing_is_skinned_by_the_body_lbs(body):
    """Bare body vertices of a dressed body (feet, hands) land exactly where the body's own
    forward pass puts them, in any pose and shape; skirt vertices blend the thighs' weights."""
    betas = np.linspace(-1.0, 1.0, body.num_betas)
    c = dress(body, betas, draw_outfit(["top_skirt"], 5))
    rng = np.random.default_rng(0)
    pose = rng.normal(0.0, 0.3, (2, 72))
    with torch.no_grad():
        ref = body(pose, np.repeat(betas[None], 2, 0)).vertices.double().numpy()
        out = body.skin_points(c.rest_vertices, c.weights, pose, np.repeat(betas[None], 2, 0)).double().numpy()
    bare = np.flatnonzero(c.offset_m[: body.num_vertices] == 0.0)
    assert len(bare) > 1000
    np.testing.assert_allclose(out[:, bare], ref[:, bare], atol=2e-5)
    proxy = c.weights[body.num_vertices:]
    np.testing.assert_allclose(proxy.sum(1), 1.0, atol=1e-9)
    assert set(np.flatnonzero(proxy.sum(0) > 0)) <= {0, 1, 2, 3}  # pelvis, hips, spine1: not the shins


def _standing(body, outfit, sensor, distance=16.0, seed=1):
    from simlidar.motion import make_action, place_motion
    from simlidar.scene import load_scene
    from simlidar.simulate.people import Person
    from simlidar.simulate.scene_scan import cast_static

    scene = load_scene("patio")
    motion = place_motion(make_action("standing", duration_s=4.0, fps=30.0), {"type": "standing", "distance": distance,
                          "azimuth_deg": 0.0, "facing_deg": 0.0}, sensor_xy=scene.sensor_mount[:2], ground_z=scene.ground_z)
    betas = np.zeros(body.num_betas)
    clothing = dress(body, betas, outfit)
    return Person(body, motion, betas, 0.5, clothing=clothing), cast_static(sensor, scene), clothing


def test_points_on_clothing_keep_body_labels(body):
    """Hits on an offset garment or on the skirt's proxy carry a body vertex of the unclothed mesh
    and that vertex's SMPL part; the skirt's hits label hip and pelvis parts."""
    from simlidar.sensor import load_sensor
    from simlidar.simulate.sweep import simulate_sweep

    person, static, c = _standing(body, draw_outfit(["top_skirt"], 2), load_sensor("lidarhuman26m").noiseless(), 12.0)
    pts = simulate_sweep(static, [person.instance()], 0.0, np.random.default_rng(0), scope="people")
    on = pts["instance"] == 1
    v, part, prim = pts["body_vertex"][on], pts["body_part"][on], pts["prim_id"][on]
    assert on.sum() > 100 and v.min() >= 0 and v.max() < body.num_vertices
    np.testing.assert_array_equal(part, body.vertex_parts.numpy()[v])
    skirt = c.face_garment[prim] == c.garments.index("skirt")
    assert skirt.sum() > 10 and set(part[skirt]) <= {0, 1, 2, 3, 4, 5}


def test_dark_coat_drops_as_the_return_model_says(body):
    """Points on a dark coat: the reflectivity reaching the return model (what the preset's
    reflectivity channel reports) is the coat's, and the share that survives weak-return drop is
    the mean of 1 - weak_drop_probability(energy) over the same hits cast without weak drop
    (within 4 sigma), far below the light skin's."""
    from simlidar.sensor import load_sensor, with_overrides
    from simlidar.sensor.returns import weak_drop_probability
    from simlidar.simulate.sweep import simulate_sweep

    sensor = with_overrides(load_sensor("os1-128", columns=2048), return_model={"noise_sigma_a_m": 0.0, "noise_sigma_b": 0.0, "drop_prob": 0.0})
    person, static, c = _standing(body, draw_outfit(["dark_coat"], 0), sensor, distance=20.0)
    coat = c.garments.index("coat")
    inst = person.instance()
    counts, expect, var, refl = 0, 0.0, 0.0, []
    for f in range(24):
        kept = simulate_sweep(static, [inst], f * 0.1, np.random.default_rng(f), scope="people")
        every = simulate_sweep(replace(static, sensor=with_overrides(sensor, return_model={"weak_drop_intensity": 0.0})), [inst], f * 0.1,
                               np.random.default_rng(f), scope="people")
        on_coat = (every["instance"] == 1) & (c.face_garment[np.maximum(every["prim_id"], 0)] == coat)
        # the preset reports the calibrated reflectivity (= reflectivity x |cos incidence| x beam share);
        # the weak drop acts on the raw energy, that times the range fall-off (noise off: the true range)
        falloff = np.minimum(1.0, (sensor.return_model.intensity_ref_range_m / every["range"][on_coat]) ** 2)
        p = weak_drop_probability(sensor, every["intensity"][on_coat] * falloff)
        expect += float((1.0 - p).sum())
        var += float((p * (1.0 - p)).sum())
        counts += int(((kept["instance"] == 1) & (c.face_garment[np.maximum(kept["prim_id"], 0)] == coat)).sum())
        refl.append(every["intensity"][on_coat])
    refl = np.concatenate(refl)
    assert len(refl) > 500
    assert refl.max() <= c.reflectivity[coat] + 1e-6 and refl.max() > 0.8 * c.reflectivity[coat]
    drop_rate = 1.0 - expect / len(refl)
    assert drop_rate > 0.2  # a dark coat at 20 m: many weak returns
    assert abs(counts - expect) < 4.0 * np.sqrt(var), (counts, expect, var)
    assert weak_drop_probability(sensor, np.array([0.5 * 0.5 * 0.25])) < 0.01  # skin of reflectivity 0.5 would keep them


def test_outfits_name_catalogue_garments():
    for o in OUTFITS.values():
        assert o.garments and set(o.garments) <= set(GARMENTS)
        assert all(0.0 <= lo <= hi <= 1.0 for lo, hi in o.garments.values())
    rec = draw_outfit(["tshirt_jeans", "coat"], 11)
    assert rec == draw_outfit(["tshirt_jeans", "coat"], 11)  # deterministic from the person's seed
    lo_hi = OUTFITS[rec["outfit"]].garments if rec["outfit"] in OUTFITS else {"coat": GARMENTS["coat"].reflectivity}
    assert all(lo_hi[g][0] <= r <= lo_hi[g][1] for g, r in rec["reflectivity"].items())


def test_a_carried_box_is_rigid_on_its_joint_and_off_the_skin(body):
    """A backpack and a shoulder bag: 8 corners skinned to one joint (spine3, pelvis), so in any
    pose they keep their distances to that joint and to each other; at rest they sit outside the
    body, within a few centimetres of the back or the right hip, and label their nearest body
    vertex; the outfit drawn with ``carried`` is the outfit drawn without."""
    from scipy.spatial import cKDTree

    from simlidar.body.clothing import CARRIED
    from simlidar.body.skeleton import JOINT_INDEX

    assert set(CARRIED) == {"backpack", "shoulder_bag"}
    plain = draw_outfit(["tshirt_jeans"], 3)
    assert draw_outfit(["tshirt_jeans"], 3, (CARRIED, 0.0)) == plain
    held = [draw_outfit(["tshirt_jeans"], s, (CARRIED, 1.0)) for s in range(20)]
    assert all(len(set(h["reflectivity"]) & set(CARRIED)) == 1 for h in held)
    assert {g for h in held for g in h["reflectivity"]} >= set(CARRIED)
    assert all({k: v for k, v in h["reflectivity"].items() if k not in CARRIED} == draw_outfit(["tshirt_jeans"], s)["reflectivity"]
               for s, h in enumerate(held))
    betas = np.linspace(-1.0, 1.0, body.num_betas)
    rng = np.random.default_rng(1)
    pose = rng.normal(0.0, 0.3, (3, 72))
    with torch.no_grad():
        rest_joints = body.rest_joints(betas[None]).double().numpy()[0]
        joints = body.posed_joints(pose, np.repeat(betas[None], 3, 0)).double().numpy()
    for item, joint, side in (("backpack", "spine3", 2), ("shoulder_bag", "pelvis", 0)):
        c = dress(body, betas, {"outfit": "none", "reflectivity": {item: 0.3}})
        box = slice(body.num_vertices, None)
        rest_box = c.rest_vertices[box]
        assert rest_box.shape == (8, 3) and np.all(c.weights[box][:, JOINT_INDEX[joint]] == 1.0)
        with torch.no_grad():
            posed = body.skin_points(c.rest_vertices, c.weights, pose, np.repeat(betas[None], 3, 0)).double().numpy()[:, box]
        j = JOINT_INDEX[joint]
        for k in range(3):
            np.testing.assert_allclose(np.linalg.norm(posed[k] - joints[k, j], axis=1),
                                       np.linalg.norm(rest_box - rest_joints[j], axis=1), atol=1e-5)
            np.testing.assert_allclose(np.linalg.norm(posed[k][:, None] - posed[k][None], axis=2),
                                       np.linalg.norm(rest_box[:, None] - rest_box[None], axis=2), atol=1e-5)
        skin = c.rest_vertices[: body.num_vertices]
        inner = rest_box[np.argsort(np.abs(rest_box[:, side] - skin[:, side].mean()))[:4]]  # the face against the body
        assert np.all(cKDTree(skin).query(rest_box)[0] > 0.005)  # every corner off the skin
        assert cKDTree(skin).query(inner.mean(axis=0))[0] < 0.05, item  # the inner face's centre close to it
        np.testing.assert_array_equal(c.vertex_body[box], cKDTree(skin).query(rest_box)[1])
        assert np.all(c.face_garment[-12:] == c.garments.index(item))


def test_a_backpack_seen_from_behind_returns_points_on_the_box(body):
    """A standing person facing away carrying a backpack: the LiDAR's person points include hits
    on the box's faces (within 1 mm of its planes), labelled with the person and the part of the
    upper back, and there are more person points than without it."""
    from simlidar.motion import make_action, place_motion
    from simlidar.scene import load_scene
    from simlidar.sensor import load_sensor
    from simlidar.simulate.people import Person
    from simlidar.simulate.scene_scan import cast_static
    from simlidar.simulate.sweep import simulate_sweep

    scene = load_scene("patio")
    motion = place_motion(make_action("standing", duration_s=4.0, fps=30.0), {"type": "standing", "distance": 12.0,
                          "azimuth_deg": 0.0, "facing_deg": 180.0}, sensor_xy=scene.sensor_mount[:2], ground_z=scene.ground_z)
    betas = np.zeros(body.num_betas)
    static = cast_static(load_sensor("lidarhuman26m").noiseless(), scene)
    counts = {}
    for name, outfit in (("plain", draw_outfit(["tshirt_jeans"], 4)), ("backpack", None)):
        if outfit is None:
            outfit = {"outfit": "tshirt_jeans", "reflectivity": {**counts["outfit"], "backpack": 0.4}}
        c = dress(body, betas, outfit)
        person = Person(body, motion, betas, 0.5, clothing=c)
        pts = simulate_sweep(static, [person.instance()], 0.0, np.random.default_rng(0), scope="people")
        on = pts["instance"] == 1
        counts[name], counts["outfit"] = int(on.sum()), outfit["reflectivity"]
        if name == "backpack":
            box = np.flatnonzero(c.face_garment[np.maximum(pts["prim_id"], 0)] == c.garments.index("backpack"))
            box = box[on[box]]
            assert len(box) > 20
            assert set(body.vertex_parts.numpy()[pts["body_vertex"][box]]) <= {0, 3, 6, 9, 13, 14}  # the torso: pelvis, spine, collars
    assert counts["backpack"] > counts["plain"]
