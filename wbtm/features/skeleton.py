"""Human-skeleton-trajectory features (Wu et al. CVPR 2015, with orientation normalisation).

Per frame: the main person's 25 joints are gap-filled in time, moved to the spine base,
divided by the body size and rotated into a body-centred frame, and the cosines of the angles
between connected body parts (every pair of bones that share a joint) are taken. Per clip:
the pose at the clip's first, middle and last frames, plus the motion (distance of every joint
and every cosine to the previous frame) and offset (to the clip's first frame) features of
every later frame, concatenated.

Pure, vectorised numpy; no I/O, no image data, no dictionaries.

Body-centred frame (docs/design.md, *Skeleton features in a body-centred frame*: without it,
dictionaries encode the camera view):
``up`` is the video's mean spine direction (SpineBase -> SpineShoulder), so a tilted camera
does not matter and bending forward still shows; ``lateral`` is the mean of the hip and
shoulder left-to-right vectors of the frame (moving-averaged over ``yaw_smoothing`` frames),
made orthogonal to ``up``; ``forward = lateral x up``. Body size is the video's median
SpineBase-SpineShoulder distance. The features are then exactly invariant to translating,
scaling and rotating the whole recording (any rotation, the vertical axis included).

Missing data: a joint is observed where it is finite and tracked (or inferred, unless
``use_inferred`` is False). Unobserved joints are linearly interpolated in time between
observed frames and held constant beyond the first/last observation; a joint never observed
in the video takes its parent's position. A video with no observed joint at all gives zero
features (and ``NormalizedSkeleton.valid`` False). No feature is ever NaN.

Shapes: T frames, J = 25 joints, A = 29 joint angles, C clips, L clip length.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
from scipy.ndimage import uniform_filter1d

from wbtm.data.skeleton import BONES, NUM_JOINTS
from wbtm.features.clips import Clips, clip_frame_index
from wbtm.features.spec import SkeletonSpec

__all__ = ["ANGLE_TRIPLES", "NormalizedSkeleton", "fill_joints", "normalize_skeleton",
           "frame_features", "clip_features", "clip_feature_dim", "frame_feature_dim"]

_SPINE_BASE, _SPINE_SHOULDER = 0, 20
_SHOULDER_L, _SHOULDER_R, _HIP_L, _HIP_R = 4, 8, 12, 16


def _angle_triples() -> np.ndarray:
    """(A, 3) int: (joint, end1, end2) for every pair of bones sharing ``joint``."""
    nbrs: dict[int, list[int]] = {j: [] for j in range(NUM_JOINTS)}
    for p, c in BONES:
        nbrs[p].append(c)
        nbrs[c].append(p)
    out = [(j, a, b) for j in range(NUM_JOINTS) for a, b in combinations(sorted(nbrs[j]), 2)]
    return np.array(out, dtype=np.int64)


ANGLE_TRIPLES = _angle_triples()
"""(A, 3) joint-angle definitions: the angle at ``joint`` between the bones to ``end1`` and
``end2``."""

_PARENT = {c: p for p, c in BONES}


@dataclass(frozen=True, eq=False)
class NormalizedSkeleton:
    """One video's body-normalised skeleton.

    Attributes
    ----------
    joints : (T, J, 3) float32
        Joints in the body-centred frame, in units of body size.
    cosines : (T, A) float32
        Cosines of the joint angles of ``ANGLE_TRIPLES``.
    observed : (T, J) bool
        Where the joint was observed (not interpolated).
    filled : (T, J, 3) float64
        Gap-filled joints in camera space, metres (used to find the hands in the images).
    scale : float
        Body size in metres.
    valid : bool
        False when no joint was observed in the whole video (all features are then zero).
    """

    joints: np.ndarray
    cosines: np.ndarray
    observed: np.ndarray
    filled: np.ndarray
    scale: float
    valid: bool

    @property
    def num_frames(self) -> int:
        return int(self.joints.shape[0])


def _fill_time(values: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation along axis 0 of ``values`` (T, N, D) where ``ok`` (T, N) is False.

    Returns the filled values and (N,) whether each series had any observation.
    """
    t = values.shape[0]
    idx = np.arange(t)[:, None]
    prev = np.maximum.accumulate(np.where(ok, idx, -1), axis=0)
    nxt = np.minimum.accumulate(np.where(ok, idx, t)[::-1], axis=0)[::-1]
    has = ok.any(axis=0)
    prev_c = np.where(prev < 0, nxt, prev).clip(0, t - 1)
    nxt_c = np.where(nxt >= t, prev, nxt).clip(0, t - 1)
    cols = np.arange(values.shape[1])[None, :]
    vp, vn = values[prev_c, cols], values[nxt_c, cols]
    span = (nxt_c - prev_c).astype(np.float64)
    w = np.where(span > 0, (idx - prev_c) / np.where(span > 0, span, 1.0), 0.0)
    out = vp + w[..., None] * (vn - vp)
    out = np.where(ok[..., None], values, out)
    out[:, ~has] = 0.0
    return out, has


def fill_joints(joints: np.ndarray, states: np.ndarray | None = None,
                use_inferred: bool = True) -> tuple[np.ndarray, np.ndarray, bool]:
    """Gap-fill one person's joints in time.

    Parameters
    ----------
    joints : (T, J, 3) camera-space metres, NaN where untracked.
    states : (T, J) Kinect tracking states (0 untracked, 1 inferred, 2 tracked) or None (all 2).
    use_inferred : keep inferred joints as observations.

    Returns
    -------
    filled : (T, J, 3) float64, no NaN.
    observed : (T, J) bool.
    valid : bool, whether any joint was observed at all.
    """
    x = np.asarray(joints, dtype=np.float64)
    if x.ndim != 3 or x.shape[1:] != (NUM_JOINTS, 3):
        raise ValueError(f"joints must be (T, {NUM_JOINTS}, 3), found {x.shape}")
    ok = np.isfinite(x).all(axis=-1)
    if states is not None:
        st = np.asarray(states).astype(np.int64)
        if st.shape != ok.shape:
            raise ValueError(f"joint states must be {ok.shape}, found {st.shape}")
        ok &= st >= (1 if use_inferred else 2)
    if not ok.any():
        return np.zeros_like(x), ok, False
    filled, has = _fill_time(np.where(ok[..., None], x, 0.0), ok)
    if not has[_SPINE_BASE]:
        filled[:, _SPINE_BASE] = filled[:, has].mean(axis=1)
        has[_SPINE_BASE] = True
    for p, c in BONES:  # parents come first in BONES
        if not has[c]:
            filled[:, c] = filled[:, p]
            has[c] = True
    return filled, ok, True


def _unit(v: np.ndarray, eps: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, eps), n[..., 0] > eps


def _body_rotations(x: np.ndarray, smoothing: int) -> np.ndarray:
    """(T, 3, 3) rotations whose rows are the body's lateral, up and forward axes."""
    t = x.shape[0]
    up, ok = _unit((x[:, _SPINE_SHOULDER] - x[:, _SPINE_BASE]).mean(axis=0))
    if not ok:
        up = np.array([0.0, 1.0, 0.0])
    lat = (x[:, _HIP_R] - x[:, _HIP_L]) + (x[:, _SHOULDER_R] - x[:, _SHOULDER_L])
    if smoothing > 1:
        lat = uniform_filter1d(lat, size=int(smoothing), axis=0, mode="nearest")
    lat = lat - (lat @ up)[:, None] * up[None, :]
    lat, ok = _unit(lat, 1e-6)
    if not ok.all():
        if ok.any():
            lat, _ = _fill_time(lat[:, None, :], ok[:, None])
            lat = _unit(lat[:, 0])[0]
        else:
            helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
            lat = np.broadcast_to(_unit(helper - (helper @ up) * up)[0], (t, 3)).copy()
    fwd = np.cross(lat, np.broadcast_to(up, lat.shape))
    return np.stack([lat, np.broadcast_to(up, lat.shape), fwd], axis=1)


def _cosines(x: np.ndarray) -> np.ndarray:
    j, a, b = ANGLE_TRIPLES.T
    va = x[:, a] - x[:, j]
    vb = x[:, b] - x[:, j]
    den = np.linalg.norm(va, axis=-1) * np.linalg.norm(vb, axis=-1)
    dot = (va * vb).sum(-1)
    return np.where(den > 1e-12, dot / np.where(den > 1e-12, den, 1.0), 1.0).clip(-1.0, 1.0)


def normalize_skeleton(joints: np.ndarray, states: np.ndarray | None = None,
                       spec: SkeletonSpec | None = None) -> NormalizedSkeleton:
    """Body-normalise one person's joints (see the module docstring).

    Parameters
    ----------
    joints : (T, J, 3) camera-space metres, NaN where untracked.
    states : (T, J) tracking states or None.
    spec : the skeleton settings (defaults if None).
    """
    spec = spec or SkeletonSpec()
    x, observed, valid = fill_joints(joints, states, spec.use_inferred)
    t = x.shape[0]
    if not valid:
        return NormalizedSkeleton(np.zeros((t, NUM_JOINTS, 3), np.float32),
                                  np.zeros((t, len(ANGLE_TRIPLES)), np.float32), observed, x,
                                  1.0, False)
    both = observed[:, _SPINE_BASE] & observed[:, _SPINE_SHOULDER]
    torso = np.linalg.norm(x[:, _SPINE_SHOULDER] - x[:, _SPINE_BASE], axis=-1)
    scale = float(np.median(torso[both] if both.any() else torso))
    if not scale > 1e-6:
        scale = 1.0
    centred = x - x[:, _SPINE_BASE:_SPINE_BASE + 1]
    if spec.rotate:
        rot = _body_rotations(x, spec.yaw_smoothing)
        centred = np.einsum("tij,tkj->tki", rot, centred)
    return NormalizedSkeleton((centred / scale).astype(np.float32),
                              _cosines(x).astype(np.float32), observed, x, scale, True)


def frame_feature_dim() -> int:
    """F: size of one frame's feature vector (normalised joints and joint-angle cosines)."""
    return NUM_JOINTS * 3 + len(ANGLE_TRIPLES)


def clip_feature_dim(clip_length: int) -> int:
    """Size of one clip's human-skeleton-trajectory feature vector for clips of ``clip_length``."""
    a = len(ANGLE_TRIPLES)
    return 3 * (NUM_JOINTS * 3 + a) + 2 * (clip_length - 1) * (NUM_JOINTS + a)


def frame_features(skel: NormalizedSkeleton) -> np.ndarray:
    """(T, F) float32 per-frame features: normalised joints (75) then cosines (A)."""
    t = skel.num_frames
    return np.concatenate([skel.joints.reshape(t, -1), skel.cosines], axis=1).astype(np.float32)


def clip_features(skel: NormalizedSkeleton, clips: Clips) -> np.ndarray:
    """(C, D) float32 human-skeleton-trajectory features of every clip.

    D = 3 (3J + A) + 2 (L - 1)(J + A): poses at the first, middle and last frames; then for
    frames 2..L, the per-joint distances and per-angle cosine differences to the previous frame
    (motion) and to the first frame (offset).
    """
    if clips.num_frames != skel.num_frames:
        raise ValueError(f"clips were cut for {clips.num_frames} frames, the skeleton has "
                         f"{skel.num_frames}")
    idx = clip_frame_index(clips)
    length = clips.length
    p = skel.joints[idx]
    a = skel.cosines[idx]
    c = idx.shape[0]
    key = [0, length // 2, length - 1]
    pose = np.concatenate([p[:, key].reshape(c, -1), a[:, key].reshape(c, -1)], axis=1)
    motion_x = np.linalg.norm(p[:, 1:] - p[:, :-1], axis=-1)
    motion_a = np.abs(a[:, 1:] - a[:, :-1])
    offset_x = np.linalg.norm(p[:, 1:] - p[:, :1], axis=-1)
    offset_a = np.abs(a[:, 1:] - a[:, :1])
    parts = [pose, motion_x.reshape(c, -1), motion_a.reshape(c, -1), offset_x.reshape(c, -1),
             offset_a.reshape(c, -1)]
    return np.concatenate(parts, axis=1).astype(np.float32)
