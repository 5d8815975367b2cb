"""Round trips through the writer and reader, the real .mat nesting, and clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from tests.conftest import make_bodies
from wbtm.data import (
    ActionSpan,
    Annotations,
    DataError,
    DataWarning,
    Forgotten,
    KinectCamera,
    ObjectTrack,
    Video,
    load_video,
    matfile,
    open_dataset,
    write_class_names,
    write_split,
    write_video,
)


def _video(t=12, seed=0, labels=True, scene="kitchen"):
    b, tr, st = make_bodies(t, seed, other_every=3)
    lab = np.zeros(t, np.int16)
    lab[2:7], lab[7:] = 1, 8
    return Video.from_arrays("data_01-02-03", scene, b, tr, st, labels=lab if labels else None)


def _frames(t, h=16, w=24, seed=0):
    """Smooth colour frames (JPEG keeps them within a few levels) and random depth."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    for i in range(t):
        rgb = np.stack([xx * 8 + i, yy * 10, np.full_like(xx, 100 + 5 * i)], -1)
        yield (rgb.clip(0, 255).astype(np.uint8),
               rng.integers(0, 4500, (h // 2, w // 2), dtype=np.uint16))


def test_round_trip_skeleton_labels_frames_annotations(tmp_path):
    v0 = _video()
    t = v0.num_frames
    boxes = np.tile(np.array([1, 2, 5, 6], np.float32), (t, 1))
    ann = Annotations(actions=(ActionSpan(1, 2, 7), ActionSpan(8, 7, t)),
                      forgotten=Forgotten(2, 1, "milk", (1.0, 2.0, 5.0, 6.0)),
                      objects=(ObjectTrack("milk", boxes, boxes / 2, np.arange(t) % 2 == 0,
                                           np.linspace(0, 1, t, dtype=np.float32)),
                               ObjectTrack("cup", boxes, boxes / 2, np.zeros(t, bool))))
    v0 = Video.from_arrays(v0.name, v0.scene, v0.bodies, v0.body_tracked, v0.body_states,
                           v0.labels, annotations=ann)
    frames = list(_frames(t))
    d = write_video(tmp_path, v0, frames=iter(frames), scene_folder="kitchen1")
    assert d == tmp_path / "kitchen1" / "data_01-02-03"
    assert (tmp_path / "kitchen_class" / "data_01-02-03" / "gnd.mat").is_file()
    v1 = load_video(d)
    assert v1.scene == "kitchen" and v1.name == "data_01-02-03" and v1.num_frames == t
    np.testing.assert_allclose(v1.bodies, v0.bodies, atol=1e-6, equal_nan=True)
    np.testing.assert_array_equal(v1.body_tracked, v0.body_tracked)
    np.testing.assert_array_equal(v1.body_states, v0.body_states)
    assert v1.main_body == 2 and v1.joints.shape == (t, 25, 3)
    assert v1.joint_state.dtype == np.int8 and (v1.joint_state == v0.joint_state).all()
    np.testing.assert_array_equal(v1.labels, v0.labels)
    assert v1.has_frames
    # jpg is lossy: compare loosely; depth is exact
    assert np.abs(v1.rgb(3).astype(int) - frames[3][0].astype(int)).max() <= 12
    np.testing.assert_array_equal(v1.depth(3), frames[3][1])
    assert v1.depth(3).dtype == np.uint16
    assert v1.annotations.forgotten == ann.forgotten
    assert v1.annotations.actions == ann.actions
    np.testing.assert_array_equal(v1.annotations.objects[0].held, ann.objects[0].held)
    np.testing.assert_array_equal(v1.annotations.objects[0].visible, ann.objects[0].visible)
    assert v1.annotations.objects[1].visible is None   # not recorded: not invented


def test_skeleton_only_video_has_no_frames(tmp_path):
    d = write_video(tmp_path, _video(labels=False, scene="office"))
    v = load_video(d)
    assert not v.has_frames and v.rgb(0) is None and v.depth(0) is None and v.labels is None


def test_written_body_has_real_matlab_nesting(tmp_path):
    d = write_video(tmp_path, _video(t=5))
    raw = scipy.io.loadmat(d / "body.mat", squeeze_me=True, struct_as_record=False)["body"]
    assert raw.shape == (5, 6)
    assert raw[0, 1]._fieldnames == ["isBodyTracked"]  # untracked: no joints field at all
    tracked = raw[0, 2]
    assert set(tracked._fieldnames) == {"isBodyTracked", "joints"}
    j = tracked.joints[3]
    assert set(j._fieldnames) == {"trackingState", "camera", "color", "depth", "rotation",
                                  "pcloud"}
    raw2 = scipy.io.loadmat(d / "body.mat", squeeze_me=False, struct_as_record=False)["body"]
    j2 = raw2[0, 2][0, 0].joints[0, 3][0, 0]
    assert j2.camera.shape == (3, 1) and j2.pcloud.shape == (1, 3)  # column / row vectors
    assert raw2[0, 2][0, 0].joints.shape == (1, 25)


def test_written_class_table_has_the_released_variable_name(tmp_path):
    """The released ``kitchen_classname.mat`` holds a variable ``kitchen_classname`` (a 1 x N
    cell, empty entries at unused ids); a tool written for the real files reads it by name."""
    path = write_class_names(tmp_path, "kitchen", ["fetch-from-fridge", "", "pouring"])
    raw = scipy.io.loadmat(path)
    assert [k for k in raw if not k.startswith("__")] == ["kitchen_classname"]
    cell = raw["kitchen_classname"]
    assert cell.shape == (1, 3) and cell[0, 1].size == 0 and cell[0, 2][0] == "pouring"
    assert matfile.read_class_names(path) == ("fetch-from-fridge", "", "pouring")


def test_class_tables_of_earlier_wbtm_versions_still_read(tmp_path):
    cell = np.empty((1, 2), dtype=object)
    cell[0, 0], cell[0, 1] = "reading", np.zeros((1, 0))
    scipy.io.savemat(tmp_path / "office_classname.mat", {"classname": cell})
    assert matfile.read_class_names(tmp_path / "office_classname.mat") == ("reading", "")


def _real_style_body(path, t, tracked_slot=1, zero_pcloud=True):
    """A body.mat built independently of wbtm's writer, the way MATLAB stores the real files:
    uint8 flags, double vectors, an all-zero pcloud, pixel vectors as integers."""
    cam = KinectCamera()
    cell = np.empty((t, 6), dtype=object)
    rng = np.random.default_rng(1)
    truth = np.full((t, 25, 3), np.nan)
    for i in range(t):
        for s in range(6):
            if s != tracked_slot or i == t - 1:  # last frame: nobody tracked
                cell[i, s] = {"isBodyTracked": np.array([[0]], np.uint8)}
                continue
            joints = np.empty((1, 25), dtype=object)
            for k in range(25):
                xyz = np.array([rng.normal(0, .3), rng.normal(0, .4), 1.5 + rng.random()])
                truth[i, k] = xyz
                joints[0, k] = {
                    "trackingState": np.array([[2 if k % 4 else 1]], np.uint8),
                    "camera": xyz.reshape(3, 1),
                    "color": np.round(cam.to_color_pixels(xyz)).astype(np.int32).reshape(2, 1),
                    "depth": np.round(cam.to_depth_pixels(xyz)).astype(np.uint16).reshape(2, 1),
                    "rotation": np.zeros((4, 1), np.uint8),
                    "pcloud": np.zeros((1, 3), np.uint8) if zero_pcloud else xyz[None] * 1000,
                }
            cell[i, s] = {"isBodyTracked": np.array([[1]], np.uint8), "joints": joints}
    path.parent.mkdir(parents=True, exist_ok=True)
    scipy.io.savemat(path, {"body": cell})
    return truth


def test_reads_a_real_style_full_resolution_recording(tmp_path):
    """Layout of the published format: 1920x1080 jpg, 424x512 uint16 depth, gnd as uint8."""
    import cv2

    t = 4
    vdir = tmp_path / "office" / "data_12-00-01"
    truth = _real_style_body(vdir / "body.mat", t)
    for i in range(1, t + 1):
        (vdir / "rgbjpg").mkdir(parents=True, exist_ok=True)
        (vdir / "depth").mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(vdir / "rgbjpg" / f"{i:04d}.jpg"), np.full((1080, 1920, 3), 90, np.uint8))
        scipy.io.savemat(vdir / "depth" / f"{i:04d}.mat",
                         {"depth": np.full((424, 512), 1500, np.uint16)})
    (tmp_path / "office_class" / vdir.name).mkdir(parents=True)
    scipy.io.savemat(tmp_path / "office_class" / vdir.name / "gnd.mat",
                     {"gnd": np.array([[0], [42], [42], [43]], np.uint8)})
    names = [""] * 43
    names[41], names[42], names[0] = "turn-on-monitor", "turn-off-monitor", "reading"
    write_class_names(tmp_path, "office", names)
    scipy.io.savemat(tmp_path / "office_split.mat",
                     {"train_name": np.array([vdir.name], dtype=object), "test_name":
                      np.empty((0, 1), dtype=object)})
    ds = open_dataset(tmp_path)
    assert list(ds.scenes) == ["office"] and ds.bad == []
    sc = ds.scenes["office"]
    assert sc.train == (vdir.name,) and sc.test == ()
    assert len(sc.class_names) == 43 and sc.class_names[1] == ""
    v = ds.load("office", vdir.name)
    assert v.bodies.shape == (t, 6, 25, 3) and v.main_body == 1
    np.testing.assert_allclose(v.joints[:t - 1], truth[:t - 1], atol=1e-9)
    assert np.isnan(v.joints[t - 1]).all() and not v.body_tracked[t - 1].any()
    assert (v.joint_state[0, ::4] == 1).all() and (v.joint_state[0, 1] == 2)
    assert [sc.class_name(int(x)) for x in v.labels[1:]] == ["turn-on-monitor"] * 2 + [
        "turn-off-monitor"]
    assert v.rgb(0).shape == (1080, 1920, 3) and v.depth(0).shape == (424, 512)
    assert v.depth(0).dtype == np.uint16
    # the joints' own depth pixels agree with the camera model
    # (docs/data-format.md, *Camera calibration*)
    px = v.camera.to_depth_pixels(v.joints[0])
    assert np.abs(px - np.round(px)).max() <= 0.5


def test_one_frame_real_style_file_is_a_clear_error(tmp_path):
    vdir = tmp_path / "office" / "data_1"
    _real_style_body(vdir / "body.mat", 2)  # frame 2 untracked
    cell = scipy.io.loadmat(vdir / "body.mat")["body"][:1]
    scipy.io.savemat(vdir / "body.mat", {"body": cell})
    with pytest.raises(DataError, match=r"body\.mat: 1 frame"):
        load_video(vdir)


@pytest.mark.parametrize("case, match", [
    ("missing", "file not found"),
    ("corrupt", "not a readable MATLAB file"),
    ("wrong_var", "expected a variable 'body'"),
    ("transposed", r"must be T x 6, found 6 x 9 \(transposed\?\)"),
    ("untracked", "no body is tracked"),
])
def test_bad_body_files_name_the_file(tmp_path, case, match):
    vdir = tmp_path / "office" / "data_x"
    vdir.mkdir(parents=True)
    body = vdir / "body.mat"
    if case == "corrupt":
        body.write_bytes(b"MATLAB 5.0 garbage" * 3)
    elif case == "wrong_var":
        scipy.io.savemat(body, {"bodies": np.zeros(3)})
    elif case == "transposed":
        cell = np.empty((6, 9), dtype=object)
        cell[:] = [[{"isBodyTracked": np.uint8(0)}] * 9] * 6
        scipy.io.savemat(body, {"body": cell})
    elif case == "untracked":
        b, tr, st = make_bodies(5)
        matfile.write_body(body, b, np.zeros_like(tr), st)
    with pytest.raises(DataError, match=match) as err:
        load_video(vdir)
    assert str(vdir) in str(err.value)


def test_frame_count_mismatches(tmp_path):
    v = _video(t=6)
    d = write_video(tmp_path, v, frames=_frames(6))
    (d / "rgbjpg" / "0006.jpg").unlink()
    with pytest.raises(DataError, match="different frame numbers"):
        load_video(d)
    (d / "depth" / "0006.mat").unlink()
    with pytest.raises(DataError, match="body.mat has 6 frames but rgbjpg/ holds 5"):
        load_video(d)


def test_label_mismatch_and_unknown_ids(tmp_path):
    v = _video(t=6)
    d = write_video(tmp_path, v)
    gnd = tmp_path / "kitchen_class" / v.name / "gnd.mat"
    matfile.write_labels(gnd, np.zeros(5))
    with pytest.raises(DataError, match="5 labels for 6 frames"):
        load_video(d)
    matfile.write_labels(gnd, [0, 1, 1, 9, 9, 2])
    names = ("fetch-from-fridge", "put-back-to-fridge", "prepare-food", "")
    with pytest.raises(DataError, match=r"label ids \[9\] are not in the class table"):
        load_video(d, class_names=names)
    assert load_video(d, class_names=names + ("",) * 4 + ("x",)).labels[3] == 9


def test_gaps_in_frame_numbering_are_reported(tmp_path):
    v = _video(t=4)
    d = write_video(tmp_path, v, frames=_frames(4))
    for ext, sub in (("jpg", "rgbjpg"), ("mat", "depth")):
        (d / sub / f"0004.{ext}").rename(d / sub / f"0009.{ext}")
    with pytest.warns(DataWarning, match="1 gap"):
        v1 = load_video(d)
    assert list(v1.frame_numbers) == [1, 2, 3, 9] and v1.depth(3) is not None


def test_dataset_scan_reports_bad_videos_and_keeps_good_ones(tmp_path):
    good = _video(t=5, seed=1)
    write_video(tmp_path, good, scene_folder="kitchen1")
    bad = Video.from_arrays("data_bad", "kitchen", *make_bodies(5)[:2])
    d = write_video(tmp_path, bad, scene_folder="kitchen2")
    (d / "body.mat").write_bytes(b"not a mat file")
    (tmp_path / "kitchen2" / "data_nobody").mkdir()
    write_class_names(tmp_path, "kitchen", ["fetch-from-fridge", "", "", "", "", "", "", "pour"])
    write_split(tmp_path, "kitchen", [good.name, "data_bad"], ["data_missing"])
    with pytest.warns(DataWarning):
        ds = open_dataset(tmp_path)
    assert set(ds.scenes["kitchen"].videos) == {good.name, "data_bad"}
    assert any("data_nobody" in r for _, r in ds.bad)
    assert any("data_missing" in r for _, r in ds.bad)
    with pytest.warns(DataWarning, match="skipping bad recording"):
        loaded = list(ds.videos("kitchen", "train"))
    assert [v.name for v in loaded] == [good.name]
    assert any("not a readable MATLAB file" in r for _, r in ds.bad)


def test_no_scene_folders_is_an_error(tmp_path):
    (tmp_path / "random").mkdir()
    with pytest.raises(DataError, match="no scene folders"):
        open_dataset(tmp_path)


def test_recording_in_a_wbtm_dataset_takes_its_calibration(tmp_path):
    from wbtm.data import write_dataset_meta

    small = KinectCamera().resized(depth_size=(256, 212), color_size=(480, 270))
    write_dataset_meta(tmp_path, small, {"generator": "test"})
    d = write_video(tmp_path, _video(t=3))
    assert load_video(d).camera == small
    with pytest.warns(DataWarning, match="kitchen_split.mat: not found"):
        assert open_dataset(tmp_path).camera == small
    assert load_video(d, camera=KinectCamera()).camera == KinectCamera()
    (tmp_path / "wbtm_dataset.json").write_text("{not json")
    with pytest.raises(DataError, match="wbtm_dataset.json: malformed metadata"):
        load_video(d)
