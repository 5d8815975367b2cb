"""A simulated dataset reads back through wbtm.data with no warnings, holds the protocol split,
respects the grammar, and its ground truth matches what happens in the video."""

from __future__ import annotations

import warnings

import numpy as np

from wbtm.data import open_dataset
from wbtm.sim.generate import generate_video, plan_dataset, simulate
from wbtm.sim.scene import load_scene


def _open(out):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return open_dataset(out)


def test_reads_back_with_protocol_split(tiny_dataset):
    spec, out = tiny_dataset
    ds = _open(out)
    assert set(ds.scenes) == {"office", "kitchen"} and not ds.bad
    assert (out / "kitchen1").is_dir() and (out / "kitchen2").is_dir()
    assert (out / "kitchen_class").is_dir() and (out / "office_class").is_dir()
    for sp in spec.splits:
        sc = ds.scenes[sp.scene]
        assert len(sc.train) == sp.train_full + sp.train_forgotten
        assert len(sc.test) == sp.test_full + sp.test_forgotten
        assert sc.class_names == load_scene(sp.scene).class_names()
        n_forgot = {"train": 0, "test": 0}
        for part, names in (("train", sc.train), ("test", sc.test)):
            for name in names:
                v = ds.load(sp.scene, name)
                n_forgot[part] += v.annotations.forgotten is not None
                assert v.has_frames and v.rgb(0).shape == (54, 96, 3)
                assert v.depth(0).shape == (53, 64) and v.depth(0).dtype == np.uint16
        assert n_forgot == {"train": sp.train_forgotten, "test": sp.test_forgotten}
    cam = ds.camera
    assert (cam.color.width, cam.color.height) == (96, 54)
    assert (cam.depth.width, cam.depth.height) == (64, 53)
    assert ds.meta["generator"] == "wbtm.sim" and ds.meta["spec"]["noise_scale"] == 1.0


def test_labels_actions_and_forgotten_agree(tiny_dataset):
    _, out = tiny_dataset
    ds = _open(out)
    for env, sc in ds.scenes.items():
        scene = load_scene(env)
        orders = scene.grammar.fixed_orders()
        for name in sc.videos:
            v = ds.load(env, name)
            ann = v.annotations
            ids = [a.class_id for a in ann.actions]
            for a in ann.actions:           # spans cover exactly their label
                assert (v.labels[a.start:a.end] == a.class_id).all()
            assert set(np.unique(v.labels)) - {0} == set(ids)
            assert (v.labels != 0).sum() == sum(a.end - a.start for a in ann.actions)
            names = [scene.class_names()[i - 1] for i in ids]
            for x, y in orders:
                if x in names and y in names:
                    assert names.index(x) < names.index(y)
            f = ann.forgotten
            if f is not None:
                assert f.class_id not in ids                       # it really is missing
                fname = scene.class_names()[f.class_id - 1]
                assert scene.grammar.forgettable[fname] == f.object_name
                full = names[:f.position] + [fname] + names[f.position:]
                for x, y in orders:     # putting it back at its position restores the order
                    if x in full and y in full:
                        assert full.index(x) < full.index(y)
                box = np.array(f.last_frame_box)
                track = next(o for o in ann.objects if o.name == f.object_name)
                np.testing.assert_array_equal(box, track.color_boxes[-1])


def test_object_boxes_inside_image_and_around_the_holding_hand(make_spec):
    spec = make_spec()
    cam_checked = 0
    for plan in plan_dataset(spec)[:6]:
        g = generate_video(spec, plan)
        cam = g.video.camera
        for o in g.video.annotations.objects:
            for boxes, intr in ((o.color_boxes, cam.color), (o.depth_boxes, cam.depth)):
                ok = np.isfinite(boxes).all(1)
                b = boxes[ok]
                assert (b[:, 0] >= 0).all() and (b[:, 2] <= intr.width - 1).all()
                assert (b[:, 1] >= 0).all() and (b[:, 3] <= intr.height - 1).all()
                assert (b[:, 2] > b[:, 0]).all() and (b[:, 3] > b[:, 1]).all()
            hand = g.performance.obj_hand[o.name]
            held = hand >= 0
            if not held.any():
                continue
            # the clean hand joint that holds the object projects inside (or at) its box
            joints = g.pose.to_camera(g.performance.joints)
            uv = cam.to_color_pixels(joints[np.arange(len(hand)), np.where(hand == 1, 7, 11)])
            b = o.color_boxes
            f = held & np.isfinite(b).all(1) & np.isfinite(uv).all(1) \
                & (uv[:, 0] > 0) & (uv[:, 0] < cam.color.width - 1) \
                & (uv[:, 1] > 0) & (uv[:, 1] < cam.color.height - 1)
            margin = 2.0
            inside = ((uv[f, 0] >= b[f, 0] - margin) & (uv[f, 0] <= b[f, 2] + margin)
                      & (uv[f, 1] >= b[f, 1] - margin) & (uv[f, 1] <= b[f, 3] + margin))
            assert inside.all(), (o.name, plan.name, (~inside).sum())
            cam_checked += int(f.sum())
    assert cam_checked > 20


def test_interaction_actions_hold_their_object(make_spec):
    """During fetch/put-back actions the action's object is held for part of the span."""
    spec = make_spec()
    for plan in plan_dataset(spec)[:8]:
        g = generate_video(spec, plan)
        scene = load_scene(plan.scene)
        for cid, s, e in g.performance.spans:
            act = next(a for a in scene.actions if a.id == cid)
            if not act.object or not any("grasp" in k or "release" in k
                                         for ph in act.phases for k in ph.keys):
                continue
            assert g.performance.obj_held[act.object][s:e].any(), (act.name, plan.name)


def test_same_seed_gives_byte_identical_files(tmp_path, make_spec):
    from wbtm.sim.spec import SceneSplit

    kw = dict(splits=[SceneSplit("office", 1, 0, 0, 1)], duration_scale=0.12, max_actions=3)
    a, b = tmp_path / "a", tmp_path / "b"
    simulate(make_spec(n_jobs=1, **kw), a)
    simulate(make_spec(n_jobs=2, **kw), b)
    fa = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    fb = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    assert fa == fb and len(fa) > 10
    for rel in fa:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
    c = tmp_path / "c"
    simulate(make_spec(seed=4, **kw), c)
    body = sorted((a / "office").iterdir())[0].name
    assert (c / "office" / body / "body.mat").read_bytes() != \
        (a / "office" / body / "body.mat").read_bytes()


def test_skeleton_only_mode_writes_no_images(tmp_path, make_spec):
    from wbtm.sim.spec import SceneSplit

    out = simulate(make_spec(render=False, splits=[SceneSplit("kitchen", 1, 0, 0, 1)]), tmp_path)
    ds = _open(out)
    name = ds.scenes["kitchen"].train[0]
    v = ds.load("kitchen", name)
    assert not v.has_frames and v.rgb(0) is None
    assert v.annotations.objects and v.num_frames > 50


def test_refuses_a_foreign_non_empty_folder(tmp_path, make_spec):
    import pytest

    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not empty"):
        simulate(make_spec(), tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_replaces_an_earlier_dataset_only_with_overwrite(tmp_path, make_spec, caplog):
    import logging

    import pytest

    from wbtm.data import DataError
    from wbtm.sim.spec import SceneSplit

    spec = make_spec(render=False, splits=[SceneSplit("office", 1, 0, 0, 1)])
    simulate(spec, tmp_path)
    files = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    with pytest.raises(DataError, match=r"not empty: it holds a simulated dataset \(2 videos: "
                                        r"office 2\); pass overwrite=true"):
        simulate(make_spec(render=False, seed=9, splits=[SceneSplit("office", 1, 0, 0, 0)]),
                 tmp_path)
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == files
    with caplog.at_level(logging.WARNING, logger="wbtm.sim.generate"):
        simulate(make_spec(render=False, seed=9, splits=[SceneSplit("office", 1, 0, 0, 0)]),
                 tmp_path, overwrite=True)
    assert "replacing the simulated dataset there (2 videos: office 2)" in caplog.text
    assert len(list((tmp_path / "office").iterdir())) == 1  # no stale recording left beside it
