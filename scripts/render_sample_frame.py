"""Render one frame of a simulated video (colour, depth, skeleton overlay) for the README.

Usage: python scripts/render_sample_frame.py [out.png] [--scene office|kitchen] [--seed N]
Writes docs/images/sim_frame.png by default. Generates in memory only (no dataset is written).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from wbtm.data import BONES
from wbtm.sim.generate import VideoPlan, generate_video
from wbtm.sim.spec import SceneSplit, SimSpec


def overlay(img: np.ndarray, uv: np.ndarray, state: np.ndarray, scale: float) -> None:
    for a, b in BONES:
        if np.isfinite(uv[[a, b]]).all():
            pa = tuple(int(round(x * scale)) for x in uv[a])
            pb = tuple(int(round(x * scale)) for x in uv[b])
            cv2.line(img, pa, pb, (0, 230, 255), 2, cv2.LINE_AA)
    for j in range(25):
        if np.isfinite(uv[j]).all():
            c = (0, 255, 0) if state[j] == 2 else (0, 0, 255)     # BGR: tracked green, inferred red
            cv2.circle(img, tuple(int(round(x * scale)) for x in uv[j]), 3, c, -1, cv2.LINE_AA)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", nargs="?", default="docs/images/sim_frame.png")
    ap.add_argument("--scene", default="office")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--index", type=int, default=0)
    args = ap.parse_args()
    spec = SimSpec(seed=args.seed, splits=[SceneSplit(args.scene, 1, 0, 0, 0)],
                   duration_scale=0.5, color_size=(960, 540), depth_size=(512, 424),
                   n_jobs=1, progress=False)
    folder = "kitchen1" if args.scene == "kitchen" else args.scene
    g = generate_video(spec, VideoPlan(args.scene, folder, args.index, "sample", "train", False))
    v = g.video
    # a frame in the middle of the longest action, with the body tracked
    c, s, e = max(g.performance.spans, key=lambda x: x[2] - x[1])
    f = (s + e) // 2
    for i, frame in enumerate(g.frames):
        if i == f:
            rgb, depth = frame
            break
    h = 424
    colour = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    sc = h / colour.shape[0]
    colour = cv2.resize(colour, (int(colour.shape[1] * sc), h), interpolation=cv2.INTER_AREA)
    d = cv2.applyColorMap(cv2.convertScaleAbs(depth, alpha=255.0 / 4500), cv2.COLORMAP_TURBO)
    d[depth == 0] = 0
    skel = cv2.cvtColor(cv2.convertScaleAbs(depth, alpha=255.0 / 4500), cv2.COLOR_GRAY2BGR)
    uv = v.camera.to_depth_pixels(v.joints[f].astype(np.float64))
    overlay(skel, uv, v.joint_state[f], 1.0)
    uvc = v.camera.to_color_pixels(v.joints[f].astype(np.float64))
    overlay(colour, uvc, v.joint_state[f], sc)
    for o in v.annotations.objects:
        b = o.color_boxes[f]
        if np.isfinite(b).all():
            p0 = (int(b[0] * sc), int(b[1] * sc))
            p1 = (int(b[2] * sc), int(b[3] * sc))
            cv2.rectangle(colour, p0, p1, (255, 80, 255) if o.held[f] else (200, 200, 200), 1)
    name = g.scene.class_names()[c - 1]
    for img, text in ((colour, f"colour: {name} (frame {f})"), (d, "depth (mm)"),
                      (skel, "skeleton: tracked / inferred")):
        cv2.putText(img, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2,
                    cv2.LINE_AA)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), np.hstack([colour, d, skel]))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
