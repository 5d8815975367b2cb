"""Kinect v2 tracking artefacts on clean skeletons: inferred joints, slowly varying pose-dependent
errors, jitter, hand glitches, lost frames and bodies leaving the field of view.

Levels follow a real Watch-n-Patch recording (docs/data-format.md, *A real recording, measured*):
about 76% of joints tracked and 24% inferred, median bone-length coefficient of variation about
0.16, right-hand speed median about 0.05 m per frame (90th percentile 0.28), spine-base speed about
0.013 m per frame while working, jitter of a still joint about 2 mm. Pure functions of arrays and a
numpy Generator; knows nothing of scenes, rendering or files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbtm.data.camera import Intrinsics

__all__ = ["NoiseParams", "track_skeleton", "skeleton_statistics", "MAIN_BONES"]

# Joint groups (Kinect v2 JointType order).
_CORE = [0, 1, 2, 20]
_HEAD = [3]
_SHOULDERS = [4, 8, 12, 16]
_ELBOWS_KNEES = [5, 9, 13, 17]
_WRISTS = [6, 10]
_HANDS = [7, 11]
_TIPS = [21, 22, 23, 24]
_ANKLES_FEET = [14, 15, 18, 19]
_HAND_CHAIN = [6, 7, 10, 11, 21, 22, 23, 24]
_LEG_CHAIN = [12, 13, 14, 15, 16, 17, 18, 19]

# Bones over which the coefficient of variation is reported (limbs and spine, no hand tips).
MAIN_BONES: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 20), (20, 2), (2, 3), (20, 4), (4, 5), (5, 6), (6, 7), (20, 8), (8, 9),
    (9, 10), (10, 11), (0, 12), (12, 13), (13, 14), (0, 16), (16, 17), (17, 18),
)


@dataclass(frozen=True)
class NoiseParams:
    """Tracking-noise knobs; ``scale`` multiplies every error amplitude (0: clean skeletons).

    inferred_rate : target share of inferred joints on an unoccluded body (occlusion and the
        image border add more). sys_* : sd per axis (m) of the slowly varying, pose-dependent
        error of tracked joints; decorrelation after ``sys_length`` metres of joint motion.
    jitter : sd per axis (m) of frame-to-frame noise of a tracked joint. glitch_rate : chance
        per frame that a hand joint jumps (misdetected hand) by ``glitch_size`` metres.
    lost_rate : chance per frame that a burst of untracked frames starts.
    """

    scale: float = 1.0
    inferred_rate: float = 0.04
    inferred_run: float = 10.0
    sys_core: float = 0.0105
    sys_limb: float = 0.018
    sys_hand: float = 0.015
    sys_length: float = 0.05
    inferred_gain: float = 2.5
    jitter: float = 0.0008
    hand_jitter: float = 0.004
    body_coupling: float = 0.8
    glitch_rate: float = 0.065
    glitch_size: tuple[float, float] = (0.12, 0.5)
    lost_rate: float = 0.004
    lost_run: tuple[int, int] = (1, 6)


def _base_rates(rate: float) -> np.ndarray:
    p = np.zeros(25)
    rel = {tuple(_CORE): 0.15, tuple(_HEAD): 0.2, tuple(_SHOULDERS): 0.5,
           tuple(_ELBOWS_KNEES): 0.9, tuple(_WRISTS): 1.2, tuple(_HANDS): 1.6,
           tuple(_TIPS): 2.2, tuple(_ANKLES_FEET): 1.7}
    for js, r in rel.items():
        p[list(js)] = r
    return np.clip(p * rate / p.mean(), 0, 0.9)


def track_skeleton(cam_joints: np.ndarray, rng: np.random.Generator, params: NoiseParams,
                   depth: Intrinsics, occluded: np.ndarray | None = None,
                   outside: np.ndarray | None = None,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Turn a clean camera-space skeleton into what a Kinect v2 reports.

    Parameters
    ----------
    cam_joints : (T, 25, 3) clean camera-space metres.
    occluded : (T, 25) bool, joints hidden behind furniture (become inferred more often).
    outside : (T,) bool, frames where the person is out of the room (body not tracked).

    Returns
    -------
    joints : (T, 25, 3) float64 noisy positions (NaN in untracked frames)
    tracked : (T,) bool
    states : (T, 25) int8, 2 tracked, 1 inferred, 0 in untracked frames
    """
    x = np.asarray(cam_joints, dtype=np.float64)
    t = x.shape[0]
    k = float(params.scale)
    occ = np.zeros((t, 25), bool) if occluded is None else np.asarray(occluded, bool)
    uv = depth.project(x)
    in_view = ((uv[..., 0] >= 0) & (uv[..., 0] < depth.width) & (uv[..., 1] >= 0)
               & (uv[..., 1] < depth.height) & (x[..., 2] > 0.5) & (x[..., 2] < 4.5))
    tracked = in_view[:, 0] & in_view[:, 1] & (in_view.sum(1) >= 10)
    if outside is not None:
        tracked &= ~np.asarray(outside, bool)
    # lost-frame bursts
    f = 0
    while f < t:
        if rng.random() < params.lost_rate * k:
            n = int(rng.integers(params.lost_run[0], params.lost_run[1] + 1))
            tracked[f:f + n] = False
            f += n
        f += 1
    # self-occlusion: joints well behind the chest (far side of a body seen side-on)
    behind = x[..., 2] > (x[:, 20:21, 2] + 0.12)
    # inferred state: two-state Markov chain per joint with a time-varying stationary rate
    base = _base_rates(params.inferred_rate) if k > 0 else np.zeros(25)
    p = np.clip(base[None, :] + 0.55 * occ + 0.3 * behind + 0.7 * ~in_view, 0, 0.97)
    p = p * (k > 0)
    run = max(params.inferred_run, 1.0)
    inf = np.zeros((t, 25), bool)
    cur = rng.random(25) < p[0]
    u = rng.random((t, 25))
    for i in range(t):
        leave = 1.0 / run
        enter = np.clip(p[i] * leave / np.maximum(1 - p[i], 1e-3), 0, 1)
        cur = np.where(cur, u[i] >= leave, u[i] < enter)
        inf[i] = cur
    # slowly varying, motion-dependent error
    sd = np.full(25, params.sys_limb)
    sd[_CORE + _HEAD + [4, 8, 12, 16]] = params.sys_core
    sd[_HAND_CHAIN] = params.sys_hand
    speed = np.zeros((t, 25))
    speed[1:] = np.linalg.norm(np.diff(x, axis=0), axis=-1)
    # the whole body's estimate shifts when the hands move (Kinect fits all joints at once)
    speed = speed + params.body_coupling * np.clip(speed[:, _HANDS].mean(1, keepdims=True) - 0.004,
                                                   0, None)
    # micro-motions (sway) barely change the fit; a joint that moves re-fits its error
    rho = np.exp(-(np.clip(speed - 0.0015, 0, None) + 2e-5) / params.sys_length)
    z2 = np.clip(x[..., 2] / 2.0, 0.5, 2.5) ** 2
    err = np.zeros((t, 25, 3))
    e = rng.standard_normal((25, 3)) * sd[:, None]
    eps = rng.standard_normal((t, 25, 3))
    prev_inf = inf[0]
    for i in range(t):
        r = rho[i]
        jump = inf[i] & ~prev_inf                  # a joint that becomes inferred is re-guessed
        r = np.where(jump, 0.3, r)
        s_i = sd * np.where(inf[i], params.inferred_gain, 1.0)
        e = r[:, None] * e + np.sqrt(1 - r ** 2)[:, None] * s_i[:, None] * eps[i]
        err[i] = e
        prev_inf = inf[i]
    err *= np.sqrt(z2)[..., None]
    jit_sd = np.full(25, params.jitter)
    jit_sd[_HAND_CHAIN] = params.hand_jitter
    jit = (rng.standard_normal((t, 25, 3)) * jit_sd[None, :, None]
           * np.where(inf, 2.0, 1.0)[..., None])
    out = x + k * (err + jit)
    # hand glitches: the hand joints jump for one to three frames (hand misdetected)
    for hand_group in ([10, 11, 23, 24], [6, 7, 21, 22]):
        g = 0
        while g < t:
            rate = params.glitch_rate * k * (2.0 if inf[g, hand_group[1]] else 1.0)
            if rng.random() < rate:
                n = int(rng.integers(1, 4))
                d = rng.standard_normal(3)
                d *= rng.uniform(*params.glitch_size) / max(np.linalg.norm(d), 1e-9)
                for j, wgt in zip(hand_group, (0.35, 1.0, 1.0, 0.8), strict=True):
                    out[g:g + n, j] += wgt * d
                g += n
            g += 1
    states = np.where(inf, 1, 2).astype(np.int8)
    states[~tracked] = 0
    out[~tracked] = np.nan
    return out, tracked, states


def skeleton_statistics(joints: np.ndarray, states: np.ndarray,
                        walking: np.ndarray | None = None,
                        clean: np.ndarray | None = None) -> dict[str, float]:
    """The statistics of docs/data-format.md, *A real recording, measured*, of one skeleton
    sequence.

    joints (T, 25, 3) with NaN where untracked, states (T, 25); ``walking`` (T,) marks frames
    where the person walks (spine-base speed is reported for working and walking separately);
    with the ``clean`` (T, 25, 3) skeleton, the jitter of still joints is reported too: the
    median frame-to-frame change of SpineBase, SpineMid and SpineShoulder in frames where the
    clean body barely moves (mean joint speed under 1.5 mm per frame), both raw
    (``still_joint_speed``) and of the tracking error alone (``still_jitter``).
    """
    ok = np.isfinite(joints).all(axis=(1, 2))
    st = states[ok]
    out = {"tracked_share": float((st == 2).mean()) if st.size else float("nan"),
           "inferred_share": float((st == 1).mean()) if st.size else float("nan")}
    b = np.asarray(MAIN_BONES)
    lens = np.linalg.norm(joints[:, b[:, 1]] - joints[:, b[:, 0]], axis=-1)[ok]
    cv = np.nanstd(lens, axis=0) / np.nanmean(lens, axis=0)
    out["bone_cv_median"] = float(np.median(cv))
    both = ok[1:] & ok[:-1]
    v = np.linalg.norm(np.diff(joints, axis=0), axis=-1)[both]
    out["hand_right_speed_median"] = float(np.median(v[:, 11]))
    out["hand_right_speed_p90"] = float(np.percentile(v[:, 11], 90))
    if walking is not None:
        wk = np.asarray(walking, bool)[1:][both]
        if (~wk).any():
            out["spine_base_speed_working"] = float(np.median(v[~wk, 0]))
        if wk.any():
            out["spine_base_speed_walking_p90"] = float(np.percentile(v[wk, 0], 90))
    else:
        out["spine_base_speed_median"] = float(np.median(v[:, 0]))
    if clean is not None:
        c = np.asarray(clean, dtype=np.float64)
        vc = np.linalg.norm(np.diff(c, axis=0), axis=-1)
        still = both & (vc.mean(1) < 0.0015)
        core = [0, 1, 20]
        if still.any():
            dv = np.diff(joints - c, axis=0)
            out["still_joint_speed"] = float(np.median(
                np.linalg.norm(np.diff(joints, axis=0), axis=-1)[still][:, core]))
            out["still_jitter"] = float(np.median(np.linalg.norm(dv, axis=-1)[still][:, core]))
    return out
