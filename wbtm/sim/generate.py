"""Generating simulated recordings and whole datasets in the Watch-n-Patch layout.

:func:`generate_video` builds one in-memory :class:`~wbtm.data.video.Video` (skeletons, labels,
object boxes, forgotten-action annotations) and a lazy iterator of its frames; :func:`simulate`
writes a dataset (both scenes, class tables, splits, metadata) through ``wbtm.data`` only, in
parallel across videos. Per-video seeds come from the master seed, the scene and the video index,
so files do not depend on the number of workers or their scheduling.
"""

from __future__ import annotations

import logging
import zlib
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from wbtm.data import (
    ActionSpan,
    Annotations,
    Forgotten,
    KinectCamera,
    ObjectTrack,
    Video,
    write_class_names,
    write_dataset_meta,
    write_split,
    write_video,
)
from wbtm.data.errors import DataError
from wbtm.sim.body import sample_subject
from wbtm.sim.grammar import Activity, sample_activity
from wbtm.sim.motion import MotionParams, Performance, perform
from wbtm.sim.noise import NoiseParams, track_skeleton
from wbtm.sim.render import Renderer, RenderParams, object_corners, scene_boxes, segments_blocked
from wbtm.sim.scene import SceneDef, load_scene
from wbtm.sim.spec import SimSpec, validate_spec
from wbtm.sim.views import CameraPose, camera_pose

__all__ = ["VideoPlan", "GeneratedVideo", "plan_dataset", "generate_video", "simulate",
           "dataset_camera", "object_boxes"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class VideoPlan:
    """One video to generate: scene, folder on disk, index, folder name, split, forgotten?"""

    scene: str
    folder: str
    index: int
    name: str
    split: str
    forget: bool


@dataclass
class GeneratedVideo:
    """A generated recording: the Video, the clean performance and the camera used."""

    video: Video
    performance: Performance
    activity: Activity
    pose: CameraPose
    scene: SceneDef
    frames: Iterator[tuple[np.ndarray, np.ndarray]] | None


def dataset_camera(spec: SimSpec) -> KinectCamera:
    """The Kinect calibration at the spec's image sizes."""
    return KinectCamera().resized(tuple(spec.depth_size), tuple(spec.color_size))


def _scene_seed(name: str) -> int:
    return zlib.crc32(name.encode())


def _video_name(scene_seed: int, index: int) -> str:
    s = 8 * 3600 + (scene_seed % 997) * 11 + 41 * index
    s %= 24 * 3600
    return f"data_{s // 3600:02d}-{s // 60 % 60:02d}-{s % 60:02d}"


def plan_dataset(spec: SimSpec) -> list[VideoPlan]:
    """The videos of a dataset: names, folders and splits (a pure function of the spec)."""
    plans = []
    for sp in spec.splits:
        scene = load_scene(sp.scene)
        ss = _scene_seed(scene.name)
        kinds = (["train"] * (sp.train_full + sp.train_forgotten)
                 + ["test"] * (sp.test_full + sp.test_forgotten))
        forget = ([False] * sp.train_full + [True] * sp.train_forgotten
                  + [False] * sp.test_full + [True] * sp.test_forgotten)
        order = np.random.default_rng([spec.seed, ss, 7]).permutation(len(kinds))
        names = set()
        for i, k in enumerate(order):
            name = _video_name(ss, i)
            if name in names:
                raise ValueError(f"sim: scene {scene.name!r} has too many videos for unique names")
            names.add(name)
            folder = scene.folders[i % len(scene.folders)]
            plans.append(VideoPlan(sp.scene, folder, i, name, kinds[k], forget[k]))
    return plans


def object_boxes(scene: SceneDef, perf: Performance, pose: CameraPose, camera: KinectCamera,
                 visible: dict[str, np.ndarray] | None = None) -> tuple[ObjectTrack, ...]:
    """Per-frame boxes of every object in colour and depth pixels (NaN where not in view), with
    ``visible`` (:meth:`~wbtm.sim.render.Renderer.object_visibility`; objects it leaves out,
    the fixed ones, get None)."""
    tracks = []
    for o in scene.objects:
        corners = object_corners(o, perf.obj_pos[o.name])            # (T, 8, 3)
        pc = pose.to_camera(corners)
        boxes = {}
        for kind, proj, intr in (("color", camera.to_color_pixels, camera.color),
                                 ("depth", camera.to_depth_pixels, camera.depth)):
            uv = proj(pc)
            ok = perf.obj_visible[o.name] & (pc[..., 2] > 0.3).all(1)
            b = np.stack([uv[..., 0].min(1), uv[..., 1].min(1), uv[..., 0].max(1),
                          uv[..., 1].max(1)], -1)
            b[:, [0, 2]] = np.clip(b[:, [0, 2]], 0, intr.width - 1)
            b[:, [1, 3]] = np.clip(b[:, [1, 3]], 0, intr.height - 1)
            ok &= (b[:, 2] - b[:, 0] >= 1) & (b[:, 3] - b[:, 1] >= 1)
            b[~ok] = np.nan
            boxes[kind] = b.astype(np.float32)
        tracks.append(ObjectTrack(o.name, boxes["color"], boxes["depth"],
                                  perf.obj_held[o.name].astype(bool),
                                  (visible or {}).get(o.name)))
    return tuple(tracks)


def _motion_params(spec: SimSpec) -> MotionParams:
    return MotionParams(duration_scale=spec.duration_scale, variation=spec.motion_variation,
                        fidget_prob=spec.fidget_prob)


def generate_video(spec: SimSpec, plan: VideoPlan, scene: SceneDef | None = None
                   ) -> GeneratedVideo:
    """Generate one recording in memory; frames are rendered lazily (None if not rendering)."""
    base = scene or load_scene(plan.scene)
    geom = base.mirrored() if plan.folder in base.mirror_folders else base
    rng = np.random.default_rng([int(spec.seed), _scene_seed(base.name), int(plan.index)])
    activity = sample_activity(base.grammar, rng, forget=plan.forget,
                               max_actions=spec.max_actions)
    subject = sample_subject(rng, spec.subject_variation)
    perf = perform(geom, activity, subject, rng, _motion_params(spec))
    view = geom.views[int(rng.integers(0, len(geom.views)))]
    pose = camera_pose(view, rng, spec.view_jitter)
    camera = dataset_camera(spec)
    cam_joints = pose.to_camera(perf.joints)
    # a person who walks out of view at the end (leaving) ends the recording a few frames later
    uv = camera.depth.project(cam_joints[:, 0])
    seen = ((uv[:, 0] >= 0) & (uv[:, 0] < camera.depth.width) & (uv[:, 1] >= 0)
            & (uv[:, 1] < camera.depth.height) & ~perf.outside)
    if not seen[-1] and seen.any():
        last = int(np.flatnonzero(seen)[-1]) + 1 + int(rng.integers(3, 10))
        if last < len(seen):
            perf = perf.truncated(last)
            cam_joints = cam_joints[:last]
    t = cam_joints.shape[0]
    boxes = scene_boxes(geom)
    origin = np.broadcast_to(pose.position, (t * 25, 3))
    occluded = segments_blocked(origin, perf.joints.reshape(-1, 3), boxes).reshape(t, 25)
    noise = NoiseParams(scale=spec.noise_scale, inferred_rate=spec.inferred_rate)
    joints, tracked, states = track_skeleton(cam_joints, rng, noise, camera.depth,
                                             occluded=occluded, outside=perf.outside)
    slot = int(rng.integers(0, 6))
    bodies = np.full((t, 6, 25, 3), np.nan, np.float32)
    bodies[:, slot] = joints
    body_tracked = np.zeros((t, 6), bool)
    body_tracked[:, slot] = tracked
    body_states = np.zeros((t, 6, 25), np.int8)
    body_states[:, slot] = states
    renderer = visible = None
    if spec.render:
        rp = RenderParams(color_size=tuple(spec.color_size), depth_size=tuple(spec.depth_size),
                          depth_noise=spec.depth_noise_mm, color_noise=spec.color_noise)
        renderer = Renderer(geom, pose, camera, rp, rng)
        visible = renderer.object_visibility(perf)
    objects = object_boxes(geom, perf, pose, camera, visible)
    forgotten = None
    if activity.forgotten:
        act = base.action(activity.forgotten)
        obj_name = base.grammar.forgettable[activity.forgotten]
        track = next(o for o in objects if o.name == obj_name)
        forgotten = Forgotten(act.id, activity.position, obj_name,
                              tuple(float(x) for x in track.color_boxes[-1]))
    ann = Annotations(actions=tuple(ActionSpan(c, s, e) for c, s, e in perf.spans),
                      forgotten=forgotten, objects=objects)
    video = Video.from_arrays(plan.name, base.name, bodies, body_tracked, body_states,
                              labels=perf.labels, camera=camera, annotations=ann)
    frames = renderer.frames(perf) if renderer is not None else None
    return GeneratedVideo(video, perf, activity, pose, geom, frames)


_SCENE_CACHE: dict[str, SceneDef] = {}


def _write_one(args: tuple[SimSpec, VideoPlan, str]) -> dict:
    spec, plan, out = args
    scene = _SCENE_CACHE.get(plan.scene)
    if scene is None:
        scene = _SCENE_CACHE[plan.scene] = load_scene(plan.scene)
    g = generate_video(spec, plan, scene)
    write_video(out, g.video, frames=g.frames, scene_folder=plan.folder,
                jpeg_quality=spec.jpeg_quality)
    return {"name": plan.name, "scene": scene.name, "folder": plan.folder, "split": plan.split,
            "frames": g.video.num_frames, "actions": list(g.activity.actions),
            "forgotten": g.activity.forgotten}


def _prepare_output(out: Path, overwrite: bool) -> None:
    """Refuse a non-empty ``out``; with ``overwrite``, an earlier simulated dataset there is
    removed first, saying what it held (so that no stale recordings of another configuration
    stay beside the new ones). A folder that holds anything else is never touched."""
    import json
    import shutil

    if not out.exists():
        return
    if not out.is_dir():
        raise DataError(f"{out}: output path exists and is not a folder")
    entries = [p for p in out.iterdir() if not p.name.startswith(".")]
    if not entries:
        return
    meta = out / "wbtm_dataset.json"
    try:
        doc = json.loads(meta.read_text()) if meta.is_file() else {}
    except ValueError:
        doc = {}
    if not isinstance(doc, dict) or doc.get("generator") != "wbtm.sim":
        raise DataError(f"{out}: folder is not empty and holds no earlier wbtm.sim dataset; "
                        "choose an empty or new folder")
    held = _held_videos(doc)
    if not overwrite:
        raise DataError(f"{out}: folder is not empty: it holds a simulated dataset ({held}); "
                        "pass overwrite=true to replace it, or choose an empty or new folder")
    log.warning("%s: replacing the simulated dataset there (%s)", out, held)
    for p in entries:
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink()


def _held_videos(meta: dict) -> str:
    """``"12 videos: office 7, kitchen 5"`` from a simulated dataset's metadata."""
    counts: dict[str, int] = {}
    for v in meta.get("videos", []):
        counts[str(v.get("scene"))] = counts.get(str(v.get("scene")), 0) + 1
    total = sum(counts.values())
    return f"{total} videos: " + ", ".join(f"{k} {n}" for k, n in counts.items()) if total \
        else "no videos recorded"


def simulate(spec: SimSpec, out: str | Path, overwrite: bool = False) -> Path:
    """Write a simulated dataset to ``out`` (created if needed) and return its path.

    Layout as the real Watch-n-Patch download: ``office/``, ``kitchen1/``, ``kitchen2/`` with
    ``data_HH-MM-SS`` recordings, labels under ``<scene>_class/``, ``<scene>_classname.mat``,
    ``<scene>_split.mat``, plus wbtm's ``wbtm_dataset.json`` (calibration at the generated
    resolution, the spec and difficulty knobs). Videos are generated in ``spec.n_jobs``
    processes; the files do not depend on it. ``out`` must be empty or new; an earlier simulated
    dataset there is replaced only with ``overwrite`` (anything else is never touched).

    Raises
    ------
    DataError
        ``out`` is a file, a non-empty folder (without ``overwrite``), or a folder that holds
        something other than a simulated dataset.
    """
    spec = validate_spec(spec)
    out = Path(out)
    _prepare_output(out, overwrite)
    out.mkdir(parents=True, exist_ok=True)
    plans = plan_dataset(spec)
    jobs = [(spec, p, str(out)) for p in plans]
    results: list[dict] = []
    try:
        from tqdm.auto import tqdm
    except ImportError:   # pragma: no cover - tqdm is a dependency
        tqdm = None
    bar = tqdm(total=len(jobs), desc="simulating videos", unit="video",
               disable=not spec.progress) if tqdm else None
    if spec.n_jobs <= 1 or len(jobs) <= 1:
        for j in jobs:
            results.append(_write_one(j))
            if bar:
                bar.update(1)
    else:
        import multiprocessing as mp

        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
        with ProcessPoolExecutor(max_workers=spec.n_jobs, mp_context=ctx) as ex:
            for r in ex.map(_write_one, jobs, chunksize=1):
                results.append(r)
                if bar:
                    bar.update(1)
    if bar:
        bar.close()
    scenes = {}
    for sp in spec.splits:
        scene = load_scene(sp.scene)
        mine = [p for p in plans if p.scene == sp.scene]
        write_class_names(out, scene.name, scene.class_names())
        write_split(out, scene.name, [p.name for p in mine if p.split == "train"],
                    [p.name for p in mine if p.split == "test"])
        scenes[scene.name] = {
            "folders": list(scene.folders), "source": Path(scene.source).name,
            "forgettable": dict(scene.grammar.forgettable),
            "fixed_orders": [list(x) for x in scene.grammar.fixed_orders()]}
    # execution settings do not change the data: leave them out so the files do not depend on them
    spec_doc = {k: v for k, v in asdict(spec).items() if k not in ("n_jobs", "progress")}
    write_dataset_meta(out, dataset_camera(spec), {
        "generator": "wbtm.sim", "spec": spec_doc, "scenes": scenes,
        "videos": sorted(results, key=lambda r: (r["scene"], r["name"])),
        "noise": asdict(NoiseParams(scale=spec.noise_scale, inferred_rate=spec.inferred_rate)),
    })
    return out
