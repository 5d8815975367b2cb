"""Rendering: depth pixels lie on the scene's surfaces, the person appears where the skeleton
projects, screens change with the monitor state, and the renderer writes no files."""

from __future__ import annotations

import numpy as np

from wbtm.data import KinectCamera
from wbtm.sim.generate import generate_video, plan_dataset
from wbtm.sim.render import scene_boxes


def _on_surface(p: np.ndarray, scene, tol: float = 0.03) -> np.ndarray:
    """(N, 3) world points -> (N,) bool: within tol of a room plane or a box face."""
    r = scene.room
    d = np.minimum.reduce([np.abs(p[:, 0] - r["x"][0]), np.abs(p[:, 0] - r["x"][1]),
                           np.abs(p[:, 1]), np.abs(p[:, 1] - r["height"]),
                           np.abs(p[:, 2] - r["z"][0]), np.abs(p[:, 2] - r["z"][1])])
    ok = d < tol
    for lo, hi, _, _ in scene_boxes(scene):
        inside = ((p > lo - tol) & (p < hi + tol)).all(1)
        near_face = (np.minimum(np.abs(p - lo), np.abs(p - hi)) < tol).any(1)
        ok |= inside & near_face
    return ok


def test_background_depth_lies_on_scene_surfaces(make_spec):
    spec = make_spec(noise_scale=0.0, depth_noise_mm=0.0, color_size=(96, 54),
                     depth_size=(64, 53))
    plan = plan_dataset(spec)[0]
    g = generate_video(spec, plan)
    rgb, depth = next(g.frames)
    assert rgb.shape == (54, 96, 3) and rgb.dtype == np.uint8
    assert depth.shape == (53, 64) and depth.dtype == np.uint16
    cam = g.video.camera
    pts = cam.point_cloud(depth).reshape(-1, 3)
    good = np.isfinite(pts).all(1)
    world = g.pose.to_world(pts[good])
    # leave out the person (points near the skeleton's bones) and the small objects
    joints = g.performance.joints[0]
    near = np.linalg.norm(world[:, None] - joints[None], axis=-1).min(1) < 0.3
    for name, pos in g.performance.obj_pos.items():
        if g.scene.object(name).movable:
            near |= np.linalg.norm(world - pos[0], axis=1) < 0.3
    on = _on_surface(world[~near], g.scene)
    assert (~near).sum() > 1000
    assert on.mean() > 0.99, on.mean()


def test_person_is_drawn_where_the_skeleton_projects(make_spec):
    spec = make_spec(noise_scale=0.0, depth_noise_mm=0.0, color_noise=0.0)
    plan = plan_dataset(spec)[1]
    g = generate_video(spec, plan)
    cam = g.video.camera
    clean = g.pose.to_camera(g.performance.joints)
    checked = 0
    for f, (_, depth) in enumerate(g.frames):
        if f % 7 or g.performance.outside[f]:
            continue
        uv = cam.to_depth_pixels(clean[f, 1])        # SpineMid
        u, v = int(round(uv[0])), int(round(uv[1]))
        if not (0 <= u < cam.depth.width and 0 <= v < cam.depth.height):
            continue
        z = depth[v, u] / 1000.0
        if z == 0:
            continue
        # the torso surface (or something in front of it) is at most 0.25 m nearer than the
        # joint, never behind it
        assert clean[f, 1, 2] - 0.3 < z < clean[f, 1, 2] + 0.05, (f, z, clean[f, 1, 2])
        checked += 1
    assert checked >= 5


def test_full_resolution_camera_is_the_published_calibration(make_spec):
    from wbtm.sim.generate import dataset_camera

    cam = dataset_camera(make_spec(color_size=(1920, 1080), depth_size=(512, 424)))
    assert cam == KinectCamera()
    half = dataset_camera(make_spec(color_size=(960, 540), depth_size=(256, 212)))
    assert abs(half.depth.fx - KinectCamera().depth.fx / 2) < 1e-9


def test_same_generator_state_gives_identical_frames(make_spec):
    spec = make_spec()
    plan = plan_dataset(spec)[0]
    a = generate_video(spec, plan)
    b = generate_video(spec, plan)
    for (ra, da), (rb, db), _ in zip(a.frames, b.frames, range(5), strict=False):
        assert np.array_equal(ra, rb) and np.array_equal(da, db)


def _with_object_at(perf, name: str, pos: np.ndarray, outside: bool):
    """The performance with object ``name`` fixed at world ``pos`` in view and the person in
    (or out of) the room throughout; the other movable objects out of view."""
    from dataclasses import replace

    t = perf.labels.shape[0]
    shown = {k: np.full(t, k == name) for k in perf.obj_visible}
    return replace(perf, obj_pos={**perf.obj_pos, name: np.tile(pos, (t, 1))},
                   obj_visible=shown, outside=np.full(t, outside))


def test_object_visibility_is_the_share_of_the_object_the_depth_image_shows(make_spec):
    from wbtm.sim.generate import dataset_camera
    from wbtm.sim.render import Renderer, RenderParams

    spec = make_spec(noise_scale=0.0, depth_noise_mm=0.0, color_size=(192, 108),
                     depth_size=(128, 106))
    plan = next(p for p in plan_dataset(spec) if p.scene == "kitchen")
    g = generate_video(spec, plan)
    cup = g.scene.object("cup")
    perf = g.performance
    t = perf.labels.shape[0]
    render = Renderer(g.scene, g.pose, dataset_camera(spec), RenderParams(
        color_size=spec.color_size, depth_size=spec.depth_size, depth_noise=0.0),
        np.random.default_rng(0))
    # in open view, 1.2 m in front of the camera, nobody in the room: all of it
    ahead = g.pose.to_world(np.array([0.0, 0.0, 1.2]))
    seen = render.object_visibility(_with_object_at(perf, "cup", ahead, outside=True))
    np.testing.assert_array_equal(seen["cup"], np.ones(t, np.float32))
    assert set(seen) == {o.name for o in g.scene.objects if o.movable}
    assert not seen["milk"].any()                          # out of view: 0
    # 0.4 m straight behind the person's chest as the camera sees it: hidden
    chest = perf.joints[:, 1]
    ray = chest - g.pose.position
    behind = chest + 0.4 * ray / np.linalg.norm(ray, axis=1, keepdims=True)
    f = int(np.argmax(~perf.outside))
    hidden = render.object_visibility(_with_object_at(perf, "cup", behind[f], outside=False))
    assert hidden["cup"][f] < 0.05, hidden["cup"][f]
    # and the rendered depth agrees: at the cup's centre the camera sees the person, nearer
    _, depth = render.frame(_with_object_at(perf, "cup", behind[f], outside=False), f, 0)
    uv = g.video.camera.to_depth_pixels(g.pose.to_camera(behind[f]))
    z = depth[int(round(uv[1])), int(round(uv[0]))] / 1000.0
    assert 0 < z < g.pose.to_camera(behind[f])[2] - 0.3, z
    assert cup.movable


def test_generated_annotations_record_how_much_of_a_held_object_is_seen(make_spec):
    spec = make_spec(depth_size=(128, 106), color_size=(192, 108))
    held = []
    for plan in plan_dataset(spec):
        g = generate_video(spec, plan)
        movable = {o.name for o in g.scene.objects if o.movable}
        for o in g.video.annotations.objects:
            if o.name not in movable:
                assert o.visible is None       # drawn into the room once, not tracked
                continue
            assert o.visible.shape == (g.video.num_frames,) and o.visible.dtype == np.float32
            assert (o.visible >= 0).all() and (o.visible <= 1).all()
            put_away = ~g.performance.obj_visible[o.name]     # in the fridge, the cupboard
            assert (o.visible[put_away] == 0).all()
            held.append(o.visible[o.held])
    held = np.concatenate(held)
    # a held object is sometimes in full view and sometimes hidden by the hand or body
    assert held.size > 50 and held.max() > 0.6 and held.min() < 0.1, (held.size, held.max())
