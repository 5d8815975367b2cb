"""The feature-extraction spec: every setting that changes the corpus (and so its cache key).

Frozen dataclasses of plain typed fields; they double as the Hydra schema of ``conf/features``.
This module holds settings only: it computes nothing and touches no file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field

__all__ = ["SkeletonSpec", "ObjectSpec", "FeaturesSpec", "spec_hash"]


@dataclass(frozen=True)
class SkeletonSpec:
    """Human-skeleton-trajectory features (Wu et al. 2015, plus orientation normalisation).

    Attributes
    ----------
    use_inferred : bool
        Keep Kinect's *inferred* joints (state 1) as observations; False treats them like
        untracked joints and interpolates them in time from tracked frames.
    rotate : bool
        Rotate every frame into a body-centred frame (up = the video's mean spine direction,
        lateral = hips and shoulders, yaw per frame) so that features do not encode the camera
        view. False keeps camera axes (translation and scale normalisation only).
    yaw_smoothing : int
        Width in frames of the moving average applied to the hip/shoulder lateral axis before
        the per-frame yaw is taken (1 = none); damps Kinect's hip jitter.
    """

    use_inferred: bool = True
    rotate: bool = True
    yaw_smoothing: int = 5


@dataclass(frozen=True)
class ObjectSpec:
    """Interactive-object-trajectory pipeline (RGB-D, per video once; clips derive from it).

    Distances in metres; pixel sizes are pixels of the working grid (the depth image resized to
    ``work_width`` columns, colour registered onto it); ``hand_distance_px`` is given for a
    256-column grid and scaled with ``work_width``. See ``wbtm.features.objects`` for the steps.
    Pixels within ``body_radius_m`` of a limb bone, ``torso_radius_m`` of a torso or head bone
    or ``hand_radius_m`` of a hand bone are the person, not an object; so are the pixels up to
    ``person_margin_m`` beyond the limb and torso radii that are connected to them without a
    depth edge (0 margin: radii only), except within ``hand_radius_m + person_margin_m`` of the
    hands, where a held object touches the arm. A candidate needs ``min_region_px`` pixels
    farther than ``hand_radius_m + hand_margin_m`` from the hand bones (the hand joints' error),
    else it is the hand. ``enabled`` False gives skeleton-only corpora. ``color_reduce`` decodes
    JPEG frames at 1/2, 1/4 or 1/8 size (never below 1.5 x ``work_width`` columns): full-HD
    decoding alone costs more than a 30 fps budget. ``background`` ``mog2`` or ``knn``;
    ``background_learning_rate`` -1 = OpenCV's automatic rate. ``superpixel`` ``slic`` or
    ``felzenszwalb`` (``superpixel_size_px`` = mean superpixel area). A candidate region grows
    over connected non-person pixels within ``grow_depth_m`` of its median depth (0 = no
    growing). A depth edge is a 3 x 3 depth range steeper than ``depth_edge_slope`` (depth
    change over lateral distance: 2 is a surface at 63 degrees to the view; relative to the
    pixel footprint, so the same at any range). A track is carried by
    ORB (``orb_features``) + RANSAC (``ransac_threshold_px``, ``min_inliers``) and snapped to a
    candidate with IoU >= ``match_iou``; it ends after ``max_track_gap`` unsupported frames. A
    candidate left over by that association continues an unsupported track whose box centre
    is within ``link_distance`` box diagonals of its own (similar box area; 0 = no linking),
    so that an object lost for a few frames is not split into a second track. A
    clip's object is the track covering >= ``min_clip_coverage`` of it that is closest to the
    hands (tracks of small objects break up often, and a track that took the object up again
    late in the clip is the best evidence of it in the clip's last frame, where the box is
    read: 3 of 20 frames are enough); with
    ``clip_prefer_end`` only tracks that reach the clip's last frame (where its box is read)
    compete when there is one;
    ``superpixel_size_px`` 30 keeps a small object at 3 to 4 m several superpixels wide on a
    256-column grid. ``descriptor_size``: crops are resized to this square;
    ``descriptor_frames`` > 0 concatenates that many evenly spaced frames of the clip instead of
    all of them.
    """


    enabled: bool = True
    work_width: int = 256
    color_reduce: int = 4
    hand_reach_m: float = 0.35
    hand_distance_m: float = 0.25
    hand_distance_px: float = 40.0
    body_radius_m: float = 0.11
    torso_radius_m: float = 0.2
    hand_radius_m: float = 0.04
    hand_margin_m: float = 0.03
    person_margin_m: float = 0.08
    depth_edge_slope: float = 2.0
    depth_max_m: float = 4.5
    superpixel: str = "slic"
    superpixel_size_px: int = 30
    slic_compactness: float = 10.0
    felzenszwalb_scale: float = 50.0
    background: str = "mog2"
    background_history: int = 300
    background_threshold: float = 16.0
    background_learning_rate: float = -1.0
    min_foreground_fraction: float = 0.3
    min_region_px: int = 12
    grow_depth_m: float = 0.1
    max_region_fraction: float = 0.5
    orb_features: int = 150
    ransac_threshold_px: float = 3.0
    min_inliers: int = 6
    match_iou: float = 0.2
    max_track_gap: int = 5
    link_distance: float = 1.0
    min_clip_coverage: float = 0.15
    clip_prefer_end: bool = True
    descriptor_size: int = 32
    descriptor_frames: int = 0


@dataclass(frozen=True)
class FeaturesSpec:
    """Clips, features, dictionaries and how to compute them.

    Attributes
    ----------
    clip_length, clip_step : int
        Frames per clip and stride between clip starts (paper: 20 and 1).
    n_human_words, n_object_words : int
        Dictionary sizes (paper: 500 each).
    kmeans_iters, kmeans_batch, kmeans_max_samples : int
        Lloyd iterations, rows per distance batch, and the most training clips sampled (without
        replacement, seeded) to fit a dictionary; step-1 clips are near duplicates, so a sample
        loses little. 0 = use every training clip.
    kmeans_tol : float
        Stop when the relative drop of the inertia falls below this.
    standardize : bool
        Z-score every feature dimension with the training clips' mean and std before k-means.
    human_pca_dims, object_pca_dims : int
        Project the (standardised) clip features onto this many principal components of the
        training clips before k-means (0 = no projection). Consecutive frames' motion features
        are strongly correlated, so a few hundred dimensions carry little beyond the first
        hundred, and k-means++ and Lloyd get ~15x cheaper.
    n_jobs : int
        Worker processes for extraction across videos (1 = in this process).
    seed : int
        Seed for k-means (k-means++ and the sample of training clips).
    device : str
        Torch device for k-means (``cpu`` or ``cuda``); extraction always runs on the CPU.
    """

    clip_length: int = 20
    clip_step: int = 1
    n_human_words: int = 500
    n_object_words: int = 500
    kmeans_iters: int = 50
    kmeans_batch: int = 8192
    kmeans_max_samples: int = 60000
    kmeans_tol: float = 1e-4
    standardize: bool = True
    human_pca_dims: int = 128
    object_pca_dims: int = 64
    n_jobs: int = 1
    seed: int = 0
    device: str = "cpu"
    skeleton: SkeletonSpec = field(default_factory=SkeletonSpec)
    objects: ObjectSpec = field(default_factory=ObjectSpec)

    def __post_init__(self) -> None:
        checks = [("clip_length", self.clip_length, 2), ("clip_step", self.clip_step, 1),
                  ("n_human_words", self.n_human_words, 1),
                  ("n_object_words", self.n_object_words, 1),
                  ("kmeans_iters", self.kmeans_iters, 1), ("kmeans_batch", self.kmeans_batch, 1),
                  ("kmeans_max_samples", self.kmeans_max_samples, 0), ("n_jobs", self.n_jobs, 1)]
        for name, value, low in checks:
            if int(value) < low:
                raise ValueError(f"features.{name} must be >= {low}, found {value}")
        if self.objects.superpixel not in ("slic", "felzenszwalb"):
            raise ValueError("features.objects.superpixel must be 'slic' or 'felzenszwalb', "
                             f"found {self.objects.superpixel!r}")
        if self.objects.background not in ("mog2", "knn"):
            raise ValueError("features.objects.background must be 'mog2' or 'knn', "
                             f"found {self.objects.background!r}")
        if self.objects.link_distance < 0:
            raise ValueError("features.objects.link_distance must be >= 0 (0 = no linking), "
                             f"found {self.objects.link_distance}")
        if self.objects.color_reduce not in (1, 2, 4, 8):
            raise ValueError("features.objects.color_reduce must be 1, 2, 4 or 8, "
                             f"found {self.objects.color_reduce}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> FeaturesSpec:
        d = dict(d)
        sk = SkeletonSpec(**d.pop("skeleton", {}))
        ob = ObjectSpec(**d.pop("objects", {}))
        return cls(**d, skeleton=sk, objects=ob)


# Settings that change no feature value: left out of the cache key.
_NOT_IN_KEY = ("n_jobs", "device")
# Incremented whenever the code computes different features from the same settings, so that cached
# features of an earlier release are recomputed (2: orientation bins found without arctan2).
ALGORITHM_VERSION = 2


def spec_hash(spec: FeaturesSpec, part: str = "all") -> str:
    """Stable hex digest of the settings that change the results, and of ``ALGORITHM_VERSION``.

    ``part`` ``"video"``: only what per-video extraction depends on (clips, skeleton and object
    settings), so dictionary settings can change without re-extracting; ``"all"``: everything
    but ``n_jobs`` and ``device``.
    """
    d = spec.to_dict()
    for k in _NOT_IN_KEY:
        d.pop(k)
    if part == "video":
        d = {k: d[k] for k in ("clip_length", "clip_step", "skeleton", "objects")}
    elif part != "all":
        raise ValueError(f"part must be 'video' or 'all', found {part!r}")
    d["algorithm"] = ALGORITHM_VERSION
    blob = json.dumps(d, sort_keys=True, separators=(",", ":")).encode()
    return hashlib.sha256(blob).hexdigest()[:16]
