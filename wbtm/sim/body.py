"""Simulated people: subject sizes and styles, and forward kinematics of the 25-joint Kinect v2
skeleton from a few pose tracks (pelvis, heading, lean, head, sitting, gait, hand targets).

Pure array functions, vectorised over frames. World frame: metres, y up, right-handed; a body
facing ``f`` has its left at ``l = up x f``. Knows nothing of actions, cameras or files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Subject", "sample_subject", "PoseTracks", "forward_kinematics", "body_axes",
           "HAND_POSES", "bone_lengths"]

# Named hand poses for the right hand: (forward, left, up relative to the pelvis), metres for a
# 1.75 m person; the left hand mirrors "left".
HAND_POSES = {
    "rest": (0.05, -0.22, -0.15),
    "carry": (0.28, -0.18, 0.08),
    "chest": (0.28, -0.07, 0.33),
    "mouth": (0.12, -0.03, 0.6),
}


@dataclass(frozen=True)
class Subject:
    """One performer: body size (``scale`` = height / 1.75 m, per-segment factors) and style."""

    height: float
    scale: float
    # length factors: spine, neck/head, shoulders, upper arm, forearm, thigh, shin
    segment: tuple[float, ...]
    speed: float                 # action tempo (>1 faster)
    walk_speed: float            # m/s
    left_handed: bool
    sway: float                  # body sway amplitude, metres
    clothes: tuple[tuple[int, int, int], ...]  # shirt, trousers, skin, hair


def sample_subject(rng: np.random.Generator, variation: float = 1.0) -> Subject:
    """Draw a subject; ``variation`` scales how much sizes and styles spread (0: identical)."""
    v = float(variation)
    h = 1.74 + v * rng.uniform(-0.17, 0.17)
    seg = tuple(float(1.0 + v * rng.uniform(-0.05, 0.05)) for _ in range(7))
    shirts = [(180, 40, 40), (40, 80, 160), (60, 130, 70), (200, 200, 200), (30, 30, 30),
              (220, 160, 40), (120, 60, 140)]
    trousers = [(30, 30, 60), (60, 60, 60), (90, 70, 50), (20, 20, 20), (40, 60, 100)]
    skins = [(230, 190, 160), (200, 150, 110), (140, 95, 65), (245, 210, 185)]
    hairs = [(30, 20, 15), (90, 60, 30), (180, 150, 90), (20, 20, 20)]
    pick = lambda xs: xs[int(rng.integers(0, len(xs)))]  # noqa: E731
    return Subject(
        height=float(h), scale=float(h / 1.75), segment=seg,
        speed=float(np.exp(v * rng.uniform(-0.22, 0.22))),
        walk_speed=float(1.2 + v * rng.uniform(-0.25, 0.25)),
        left_handed=bool(rng.random() < 0.15 * min(v, 1.0)),
        sway=float(0.006 + 0.01 * v * rng.random()),
        clothes=(pick(shirts), pick(trousers), pick(skins), pick(hairs)))


@dataclass
class PoseTracks:
    """Per-frame pose parameters, all (T,) or (T, k) float64.

    root : (T, 2) pelvis position on the floor (x, z) when standing; yaw : heading (rad, facing
    ``(sin yaw, 0, cos yaw)``); crouch (m), sit (0..1), lean (rad forward), head (rad down);
    gait_phase (rad), gait_amp (0..1); hand_rel : (2, T, 3) body-frame targets (R, L) as
    (forward, left, up above pelvis); hand_world : (2, T, 3) world targets; hand_w : (2, T)
    blend weights (0 body-frame, 1 world); wiggle : (2, T, 3) body-frame offsets.
    """

    root: np.ndarray
    yaw: np.ndarray
    crouch: np.ndarray
    sit: np.ndarray
    lean: np.ndarray
    head: np.ndarray
    gait_phase: np.ndarray
    gait_amp: np.ndarray
    hand_rel: np.ndarray
    hand_world: np.ndarray
    hand_w: np.ndarray
    wiggle: np.ndarray


def body_axes(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T,) heading -> forward (T, 3) and left (T, 3) unit vectors."""
    f = np.stack([np.sin(yaw), np.zeros_like(yaw), np.cos(yaw)], -1)
    left = np.stack([f[:, 2], np.zeros_like(yaw), -f[:, 0]], -1)
    return f, left


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-9)


def _two_bone(a: np.ndarray, target: np.ndarray, l1: float, l2: float,
              pole: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Analytic two-bone IK: joint positions (middle, end) reaching toward ``target``."""
    d = target - a
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    dhat = d / np.maximum(dist, 1e-9)
    dist = np.clip(dist, abs(l1 - l2) + 1e-3, (l1 + l2) * 0.995)
    cos_a = np.clip((l1 ** 2 + dist ** 2 - l2 ** 2) / (2 * l1 * dist), -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a ** 2)
    perp = pole - (pole * dhat).sum(-1, keepdims=True) * dhat
    perp = _unit(perp)
    mid = a + l1 * (cos_a * dhat + sin_a * perp)
    end = a + dist * dhat
    return mid, end


def forward_kinematics(subject: Subject, tr: PoseTracks) -> np.ndarray:
    """Pose tracks -> (T, 25, 3) world joint positions in Kinect v2 JointType order."""
    s = subject.scale
    g = subject.segment
    t = tr.yaw.shape[0]
    up = np.array([0.0, 1.0, 0.0])
    f, left = body_axes(tr.yaw)
    sit = tr.sit[:, None]
    thigh, shin = 0.42 * s * g[5], 0.40 * s * g[6]
    ankle_h = 0.075 * s
    stand_h = thigh + shin + ankle_h + 0.04 * s - 0.01
    seat_h = 0.56
    bob = 0.018 * tr.gait_amp * np.abs(np.cos(tr.gait_phase))
    pel_y = (1 - tr.sit) * (stand_h - tr.crouch - bob) + tr.sit * seat_h
    ground = np.stack([tr.root[:, 0], np.zeros(t), tr.root[:, 1]], -1) - f * (0.2 * sit)
    base = ground + pel_y[:, None] * up
    lean = tr.lean[:, None] + 0.05 * sit
    u = np.cos(lean) * up + np.sin(lean) * f
    j = np.zeros((t, 25, 3))
    l_sm, l_ss, l_n, l_h = 0.26 * s * g[0], 0.22 * s * g[0], 0.07 * s * g[1], 0.13 * s * g[1]
    j[:, 0] = base
    j[:, 1] = base + l_sm * u
    j[:, 20] = base + (l_sm + l_ss) * u
    j[:, 2] = j[:, 20] + l_n * u
    hl = lean + tr.head[:, None]
    uh = np.cos(hl) * up + np.sin(hl) * f
    j[:, 3] = j[:, 2] + l_h * uh
    w_sh = 0.175 * s * g[2]
    up_arm, fore = 0.28 * s * g[3], 0.25 * s * g[4]
    hand_len, tip_len, thumb_len = 0.075 * s, 0.07 * s, 0.05 * s
    swing = 0.14 * tr.gait_amp * np.sin(tr.gait_phase)
    for side, (sh, el, wr, ha, tip, th) in enumerate(((8, 9, 10, 11, 23, 24),
                                                      (4, 5, 6, 7, 21, 22))):
        sgn = 1.0 if side == 1 else -1.0          # +1: left side of the body
        j[:, sh] = j[:, 20] + sgn * w_sh * left - 0.035 * s * u
        rel = tr.hand_rel[side] * s
        rel[:, 0] += (swing if side == 0 else -swing) * (1 - tr.hand_w[side])
        wig = tr.wiggle[side]
        rel = rel + wig
        hand_body = (ground + f * rel[:, :1] + left * rel[:, 1:2]
                     + up * (pel_y[:, None] + rel[:, 2:3]))
        wgt = tr.hand_w[side][:, None]
        target = (1 - wgt) * hand_body + wgt * (tr.hand_world[side] + f * wig[:, :1]
                                                + left * wig[:, 1:2] + up * wig[:, 2:3])
        d = _unit(target - j[:, sh])
        wrist_t = target - hand_len * d
        pole = -0.75 * up + 0.45 * sgn * left - 0.25 * f
        j[:, el], j[:, wr] = _two_bone(j[:, sh], wrist_t, up_arm, fore, pole)
        fd = _unit(j[:, wr] - j[:, el])
        j[:, ha] = j[:, wr] + hand_len * fd
        j[:, tip] = j[:, ha] + tip_len * fd
        j[:, th] = j[:, wr] + thumb_len * _unit(0.5 * fd + 0.5 * up - 0.45 * sgn * left)
    w_hip = 0.085 * s * g[2]
    for side, (hp, kn, an, ft) in enumerate(((16, 17, 18, 19), (12, 13, 14, 15))):
        sgn = 1.0 if side == 1 else -1.0
        j[:, hp] = base + sgn * w_hip * left - 0.045 * s * up
        ph = tr.gait_phase + (0.0 if side == 0 else np.pi)
        step = (0.3 * s * np.sin(ph) * tr.gait_amp)[:, None]
        lift = (0.09 * s * np.clip(np.cos(ph), 0, None) * tr.gait_amp)[:, None]
        stand_a = ground + sgn * 0.1 * s * left + f * (0.02 + step) + up * (ankle_h + lift)
        sit_a = ground + sgn * 0.13 * s * left + f * (0.62 * s) + up * ankle_h
        a_t = (1 - sit) * stand_a + sit * sit_a
        j[:, kn], j[:, an] = _two_bone(j[:, hp], a_t, thigh, shin, f + 0.1 * sgn * left)
        j[:, ft] = j[:, an] + f * (0.13 * s) - up * (0.05 * s)
    return j


def bone_lengths(joints: np.ndarray, bones: tuple[tuple[int, int], ...]) -> np.ndarray:
    """(T, 25, 3) joints -> (T, B) bone lengths."""
    b = np.asarray(bones)
    return np.linalg.norm(joints[:, b[:, 1]] - joints[:, b[:, 0]], axis=-1)
