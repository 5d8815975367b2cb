"""Motion: turns a planned activity into per-frame body poses, labels and object states.

Each action phase is animated from the scene file's keyframes (hand targets, lean, crouch,
sitting, head, wiggles, grasp/release events) with per-instance variation in timing and targets;
walks between places are generated from the subject's gait. Pure computation on a numpy
Generator: no tracking noise (``wbtm.sim.noise``), no cameras, no images, no files.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbtm.sim.body import HAND_POSES, PoseTracks, Subject, forward_kinematics
from wbtm.sim.grammar import Activity
from wbtm.sim.scene import ActionClass, Phase, SceneDef

__all__ = ["Performance", "perform", "MotionParams"]

_FPS = 30.0


@dataclass(frozen=True)
class MotionParams:
    """Knobs of the motion generator.

    duration_scale : multiplies every action's duration (the small preset uses short videos).
    variation : spread of keyframe timing and targets between instances (0: identical).
    fidget_prob : chance of an unlabelled distractor movement (hand to face, reach into the void)
        between two actions; makes label-0 frames look like actions.
    idle_frames : (min, max) unlabelled frames between two actions.
    """

    duration_scale: float = 1.0
    variation: float = 1.0
    fidget_prob: float = 0.3
    idle_frames: tuple[int, int] = (4, 24)


@dataclass
class Performance:
    """The clean (noise-free) performance of one video.

    joints : (T, 25, 3) world metres; labels : (T,) int16 class ids; spans : list of
    (class_id, start, end); outside : (T,) bool, the person has left the room;
    obj_pos : name -> (T, 3) centres; obj_visible, obj_held : name -> (T,) bool;
    obj_hand : name -> (T,) int8 (-1 none, 0 right, 1 left); screen_on : name -> (T,) bool.
    """

    joints: np.ndarray
    labels: np.ndarray
    spans: list[tuple[int, int, int]]
    outside: np.ndarray
    obj_pos: dict[str, np.ndarray]
    obj_visible: dict[str, np.ndarray]
    obj_held: dict[str, np.ndarray]
    obj_hand: dict[str, np.ndarray]
    screen_on: dict[str, np.ndarray]
    subject: Subject
    actions: list[str] = field(default_factory=list)

    def truncated(self, t: int) -> Performance:
        """The first ``t`` frames (spans clipped, spans starting later dropped)."""
        cut = lambda d: {k: v[:t] for k, v in d.items()}  # noqa: E731
        return Performance(self.joints[:t], self.labels[:t],
                           [(c, s, min(e, t)) for c, s, e in self.spans if s < t],
                           self.outside[:t], cut(self.obj_pos), cut(self.obj_visible),
                           cut(self.obj_held), cut(self.obj_hand), cut(self.screen_on),
                           self.subject, list(self.actions))


def _smooth_interp(tau: np.ndarray, pts: list[tuple[float, np.ndarray]]) -> np.ndarray:
    """Piecewise smoothstep interpolation through (time, value) points, held at the ends."""
    ts = np.array([p[0] for p in pts])
    vs = np.array([np.asarray(p[1], dtype=float) for p in pts])
    idx = np.clip(np.searchsorted(ts, tau, side="right") - 1, 0, len(ts) - 1)
    nxt = np.clip(idx + 1, 0, len(ts) - 1)
    span = ts[nxt] - ts[idx]
    u = np.where(span > 0, (tau - ts[idx]) / np.where(span > 0, span, 1.0), 0.0)
    u = np.clip(u, 0.0, 1.0)
    s = u * u * (3 - 2 * u)
    if vs.ndim == 1:
        return vs[idx] + (vs[nxt] - vs[idx]) * s
    return vs[idx] + (vs[nxt] - vs[idx]) * s[:, None]


def _smooth_noise(rng: np.random.Generator, n: int, k: int, width: float) -> np.ndarray:
    """(n, k) zero-mean unit-variance noise smoothed over about ``width`` frames."""
    m = n + int(6 * width) + 2
    w = rng.standard_normal((m, k))
    x = np.arange(-int(3 * width), int(3 * width) + 1)
    ker = np.exp(-0.5 * (x / max(width, 1e-3)) ** 2)
    ker /= np.sqrt((ker ** 2).sum())
    out = np.stack([np.convolve(w[:, i], ker, mode="valid")[:n] for i in range(k)], -1)
    return out


def _angle_to(a: float, b: float) -> float:
    return a + (b - a + np.pi) % (2 * np.pi) - np.pi


class _Builder:
    def __init__(self, scene: SceneDef, subject: Subject, rng: np.random.Generator,
                 params: MotionParams, performed: tuple[str, ...]):
        self.sc, self.sub, self.rng, self.p = scene, subject, rng, params
        self.chunks: list[dict] = []
        self.events: list[tuple] = []   # (frame, kind, object, hand, pos, hidden)
        self.t = 0
        wa = scene.walk_area
        self.root = (np.array(scene.start, dtype=float) if rng.random() < 0.25 else
                     np.array([rng.uniform(*wa["x"]), rng.uniform(*wa["z"])]))
        self.yaw = float(rng.uniform(-np.pi, np.pi))
        self.crouch = self.sit = self.lean = self.head = 0.0
        self.phase = 0.0
        self.rel = [np.array(HAND_POSES["rest"]), self._mirror(HAND_POSES["rest"])]
        self.world = [np.zeros(3), np.zeros(3)]
        self.w = [0.0, 0.0]
        self.objects = {}
        for o in scene.objects:
            holder = -1
            if o.start_in_hand_when and o.start_in_hand_when in performed:
                holder = self._hand_index(o.start_hand)
            self.objects[o.name] = {"pos": np.array(o.home), "holder": holder,
                                    "hidden": o.hidden_at_home and holder < 0}
            if holder >= 0:
                self.rel[holder] = self._named("carry", holder)
        self.screens = {o.name: o.screen.get("start", "off") == "on"
                        for o in scene.objects if o.screen}

    # ------------------------------------------------------------------------------- helpers
    @staticmethod
    def _mirror(v) -> np.ndarray:
        v = np.array(v, dtype=float)
        v[1] = -v[1]
        return v

    def _hand_index(self, h: str) -> int:
        i = 0 if h == "R" else 1
        return 1 - i if self.sub.left_handed else i

    def _named(self, name: str, side: int) -> np.ndarray:
        v = np.array(HAND_POSES[name], dtype=float)
        return v if side == 0 else self._mirror(v)

    def _holding(self, side: int) -> bool:
        return any(o["holder"] == side for o in self.objects.values())

    def _emit(self, n: int, label: int, **tracks) -> None:
        ch = {"n": n, "label": label}
        ch.update(tracks)
        self.chunks.append(ch)
        self.t += n

    def _const(self, n: int) -> dict:
        return dict(root=np.tile(self.root, (n, 1)), yaw=np.full(n, self.yaw),
                    crouch=np.full(n, self.crouch), sit=np.full(n, self.sit),
                    lean=np.full(n, self.lean), head=np.full(n, self.head),
                    gait_phase=np.full(n, self.phase), gait_amp=np.zeros(n),
                    hand_rel=np.stack([np.tile(r, (n, 1)) for r in self.rel]),
                    hand_world=np.stack([np.tile(w, (n, 1)) for w in self.world]),
                    hand_w=np.stack([np.full(n, w) for w in self.w]),
                    wiggle=np.zeros((2, n, 3)))

    def _set_end(self, tr: dict) -> None:
        self.root = tr["root"][-1].copy()
        self.yaw = float(tr["yaw"][-1])
        for k in ("crouch", "sit", "lean", "head"):
            setattr(self, k, float(tr[k][-1]))
        self.phase = float(tr["gait_phase"][-1])
        self.rel = [tr["hand_rel"][i][-1].copy() for i in range(2)]
        self.world = [tr["hand_world"][i][-1].copy() for i in range(2)]
        self.w = [float(tr["hand_w"][i][-1]) for i in range(2)]

    # --------------------------------------------------------------------------------- walks
    def idle(self, n: int, label: int = 0, fidget: bool = False) -> None:
        tr = self._const(n)
        if fidget and n >= 12:
            side = int(self.rng.integers(0, 2))
            if not self._holding(side):
                goal = np.array([self.rng.uniform(0.1, 0.5), self.rng.uniform(-0.35, 0.1),
                                 self.rng.uniform(-0.1, 0.65)])
                if side == 1:
                    goal = self._mirror(goal)
                tau = (np.arange(n) + 1) / n
                tr["hand_rel"][side] = _smooth_interp(
                    tau, [(0.0, self.rel[side]), (0.45, goal), (0.6, goal), (1.0, self.rel[side])])
                tr["hand_w"][side] = _smooth_interp(tau, [(0.0, self.w[side]), (0.3, 0.0),
                                                          (1.0, 0.0)])
        self._emit(n, label, **tr)
        self._set_end(tr)

    def stand_up(self, label: int) -> None:
        n = int(18 / self.sub.speed)
        tau = (np.arange(n) + 1) / n
        tr = self._const(n)
        tr["sit"] = _smooth_interp(tau, [(0.0, self.sit), (1.0, 0.0)])
        tr["lean"] = _smooth_interp(tau, [(0.0, self.lean), (0.5, 0.35), (1.0, 0.05)])
        self._hands_to_body(tr, tau)
        self._emit(n, label, **tr)
        self._set_end(tr)

    def _hands_to_body(self, tr: dict, tau: np.ndarray) -> None:
        for side in range(2):
            goal = self._named("carry" if self._holding(side) else "rest", side)
            tr["hand_rel"][side] = _smooth_interp(tau, [(0.0, self.rel[side]), (0.5, goal)])
            tr["hand_w"][side] = _smooth_interp(tau, [(0.0, self.w[side]), (0.4, 0.0)])

    def walk_to(self, goal_xz, face_xz, label: int, outside: bool = False) -> None:
        if self.sit > 0.05:
            self.stand_up(label)
        goal = np.array(goal_xz, dtype=float)
        if outside:   # go through the nearest wall point first (the door)
            r = self.sc.room
            inside = np.array([np.clip(goal[0], r["x"][0] + 0.45, r["x"][1] - 0.45),
                               np.clip(goal[1], r["z"][0] + 0.45, r["z"][1] - 0.45)])
            self.walk_to(inside, goal, label)
        d = goal - self.root
        dist = float(np.linalg.norm(d))
        face = np.array(face_xz, dtype=float) - goal
        face_yaw = float(np.arctan2(face[0], face[1])) if np.linalg.norm(face) > 1e-6 else self.yaw
        face_yaw = _angle_to(self.yaw, face_yaw)
        v = self.sub.walk_speed / _FPS
        if dist < 0.12:
            n = int(8 + 12 * abs(face_yaw - self.yaw) / np.pi) + 1
            tau = (np.arange(n) + 1) / n
            tr = self._const(n)
            tr["root"] = self.root + np.outer(tau, d)
            tr["yaw"] = _smooth_interp(tau, [(0.0, self.yaw), (1.0, face_yaw)])
        else:
            heading = _angle_to(self.yaw, float(np.arctan2(d[0], d[1])))
            face_yaw = _angle_to(heading, face_yaw)
            n_turn = int(6 + 8 * abs(heading - self.yaw) / np.pi)
            n_move = max(int(np.ceil(dist / (0.8 * v))), 6)
            n = n_turn + n_move
            speed = np.minimum.reduce([np.ones(n_move), (np.arange(n_move) + 1) / (0.2 * n_move),
                                       (n_move - np.arange(n_move)) / (0.2 * n_move)])
            prog = np.concatenate([np.zeros(n_turn), np.cumsum(speed) / speed.sum()])
            tau = (np.arange(n) + 1) / n
            tr = self._const(n)
            tr["root"] = self.root + np.outer(prog, d)
            t_turn = n_turn / n
            tr["yaw"] = _smooth_interp(tau, [(0.0, self.yaw), (t_turn + 0.1, heading),
                                             (0.8, heading), (1.0, face_yaw)])
            amp = np.clip(np.minimum((tau - t_turn) / 0.12, (1.0 - tau) / 0.12), 0, 1)
            tr["gait_amp"] = amp
            step = 0.68 * self.sub.scale
            tr["gait_phase"] = self.phase + np.pi * prog * dist / step
            tr["crouch"] = _smooth_interp(tau, [(0.0, self.crouch), (0.3, 0.0)])
            tr["lean"] = _smooth_interp(tau, [(0.0, self.lean), (0.3, 0.06), (0.85, 0.06),
                                              (1.0, 0.0)])
            tr["head"] = _smooth_interp(tau, [(0.0, self.head), (0.3, 0.1)])
        self._hands_to_body(tr, tau)
        self._emit(n, label, **tr)
        self._set_end(tr)

    # ------------------------------------------------------------------------------- actions
    def _resolve(self, action: ActionClass, side: int, v) -> tuple[str, np.ndarray]:
        var = self.p.variation
        if isinstance(v, str) and v in HAND_POSES:
            return "rel", self._named(v, side) + self.rng.normal(0, 0.02 * var, 3)
        if isinstance(v, (list, tuple)):
            vec = np.array(v, dtype=float)
            if self.sub.left_handed:
                vec = self._mirror(vec)
            return "rel", vec + self.rng.normal(0, 0.02 * var, 3)
        if v == "obj":
            o = self.objects[action.object]
            pos = np.array(self.sc.object(action.object).home) if o["holder"] >= 0 else o["pos"]
            return "world", pos + self.rng.normal(0, 0.01 * var, 3)
        if isinstance(v, str) and v.startswith("pt:"):
            return "world", np.array(self.sc.points[v[3:]]) + self.rng.normal(0, 0.015 * var, 3)
        raise ValueError(f"scene {self.sc.name!r}: action {action.name}: bad hand target {v!r}")

    def do_phase(self, action: ActionClass, ph: Phase, label: int) -> None:
        lo, hi = ph.frames
        n = int(round(self.rng.uniform(lo, hi) * self.p.duration_scale / self.sub.speed))
        n = max(n, 8)
        tau = (np.arange(n) + 1) / n
        var = self.p.variation
        keys = list(ph.keys)
        ts = np.array([float(k["t"]) for k in keys])
        if len(ts) > 2:
            jit = ts[1:-1] + self.rng.normal(0, 0.02 * var, len(ts) - 2)
            ts[1:-1] = np.clip(np.sort(jit), 0.01, 0.99)
        tr = self._const(n)
        scal = {k: [(0.0, getattr(self, k))] for k in ("crouch", "sit", "lean", "head")}
        hands = {s: {"rel": [(0.0, self.rel[s])], "world": [], "w": [(0.0, self.w[s])]}
                 for s in range(2)}
        wiggles = []
        for t, k in zip(ts, keys, strict=True):
            frame = self.t + min(int(round(t * n)), n - 1)
            for name in scal:
                if name in k:
                    gain = self.rng.uniform(1 - 0.2 * var, 1 + 0.2 * var)
                    scal[name].append((t, float(k[name]) * gain if name != "sit"
                                       else float(k[name])))
            for h in ("R", "L"):
                if h in k:
                    side = self._hand_index(h)
                    kind, vec = self._resolve(action, side, k[h])
                    hands[side][kind].append((t, vec))
                    hands[side]["w"].append((t, 1.0 if kind == "world" else 0.0))
            if "wiggle" in k:
                wiggles.append((t, k["wiggle"]))
            if "grasp" in k:
                side = self._hand_index(k["grasp"])
                o = self.objects[action.object]
                if o["holder"] < 0:
                    o["holder"], o["hidden"] = side, False
                    self.events.append((frame, "grasp", action.object, side, None, False))
            if "release" in k:
                side = self._hand_index(k["release"])
                o = self.objects[action.object]
                if o["holder"] == side:
                    to = k.get("to", "home")
                    obj = self.sc.object(action.object)
                    if to == "home":
                        pos, hidden = np.array(obj.home), obj.hidden_at_home
                    else:
                        pos = np.array(self.sc.points[str(to)[3:]])
                        pos = pos + np.array([0.0, obj.size[1] / 2 - 0.02, 0.0])
                        hidden = False
                    hidden = hidden or bool(k.get("hide", False))
                    o.update(pos=pos, holder=-1, hidden=hidden)
                    self.events.append((frame, "release", action.object, side, pos, hidden))
            if k.get("contact"):
                self.events.append((frame, "contact", action.object, -1, None, False))
            for obj_name, state in (k.get("set") or {}).items():
                target = action.object if obj_name == "screen" else obj_name
                on = str(state) in ("on", "True", "true")
                self.screens[target] = on
                self.events.append((frame, "screen", target, -1, None, on))
        for name, pts in scal.items():
            tr[name] = _smooth_interp(tau, pts)
        for s in range(2):
            h = hands[s]
            tr["hand_rel"][s] = _smooth_interp(tau, h["rel"])
            if h["world"]:
                first = h["world"][0][1] if self.w[s] < 0.5 else self.world[s]
                tr["hand_world"][s] = _smooth_interp(tau, [(0.0, first)] + h["world"])
            tr["hand_w"][s] = _smooth_interp(tau, h["w"])
        sec = np.arange(n) / _FPS
        for t0, wg in wiggles:
            t1 = next((t for t in ts if t > t0), 1.0)
            win = np.clip((tau - t0) / max(t1 - t0, 1e-6), 0, 1)
            env = np.sin(np.pi * win) ** 0.5 * ((tau >= t0) & (tau <= t1))
            amp = np.array(wg.get("amp", [0.02, 0.02, 0.02]), dtype=float)
            amp = amp * self.rng.uniform(1 - 0.3 * var, 1 + 0.3 * var, 3)
            hz = float(wg.get("hz", 1.0)) * self.rng.uniform(1 - 0.2 * var, 1 + 0.2 * var)
            ph = self.rng.uniform(0, 2 * np.pi, 3)
            osc = amp * np.sin(2 * np.pi * hz * sec[:, None] + ph) * env[:, None]
            which = wg.get("hand", "R")
            sides = (0, 1) if which == "B" else (self._hand_index(which),)
            for s in sides:
                tr["wiggle"][s] += osc * (1 if s == 0 else np.array([1, -1, 1]))
        self._emit(n, label, **tr)
        self._set_end(tr)

    def do_action(self, action: ActionClass) -> tuple[int, int]:
        start = self.t
        for ph in action.phases:   # walking to a phase's place is part of the action (as labelled
            # in the real data: approaching the fridge belongs to fetch-from-fridge)
            if ph.place == "wander":
                wa = self.sc.walk_area
                goal = (self.rng.uniform(*wa["x"]), self.rng.uniform(*wa["z"]))
                ang = self.rng.uniform(-np.pi, np.pi)
                self.walk_to(goal, (goal[0] + np.sin(ang), goal[1] + np.cos(ang)), action.id)
            else:
                pl = self.sc.places[ph.place]
                if np.linalg.norm(np.array(pl.stand) - self.root) > 0.12 or pl.outside:
                    self.walk_to(pl.stand, pl.face, action.id, outside=pl.outside)
            self.do_phase(action, ph, action.id)
        return start, self.t




def _concat(chunks: list[dict]) -> tuple[PoseTracks, np.ndarray]:
    cat = {k: np.concatenate([c[k] for c in chunks], axis=0 if k not in
                             ("hand_rel", "hand_world", "hand_w", "wiggle") else 1)
           for k in ("root", "yaw", "crouch", "sit", "lean", "head", "gait_phase",
                     "gait_amp", "hand_rel", "hand_world", "hand_w", "wiggle")}
    labels = np.concatenate([np.full(c["n"], c["label"], np.int16) for c in chunks])
    return PoseTracks(**cat), labels


def perform(scene: SceneDef, activity: Activity, subject: Subject, rng: np.random.Generator,
            params: MotionParams = MotionParams()) -> Performance:
    """Animate ``activity`` by ``subject`` in ``scene`` (clean motion, world coordinates)."""
    b = _Builder(scene, subject, rng, params, activity.actions)
    b.idle(int(rng.integers(5, 20)))
    spans = []
    for i, name in enumerate(activity.actions):
        act = scene.action(name)
        if i > 0 or rng.random() < 0.5:
            b.idle(int(rng.integers(*params.idle_frames)), fidget=rng.random() < params.fidget_prob)
        s, e = b.do_action(act)
        spans.append((act.id, s, e))
    b.idle(int(rng.integers(8, 20)))
    tr, labels = _concat(b.chunks)
    r = scene.room
    outside = ((tr.root[:, 0] < r["x"][0]) | (tr.root[:, 0] > r["x"][1])
               | (tr.root[:, 1] < r["z"][0]) | (tr.root[:, 1] > r["z"][1]))
    if outside[-1]:   # the person has left: the recording stops a few frames later
        inside = np.flatnonzero(~outside)
        t = int(min(len(labels), (inside[-1] + 1 if inside.size else 0)
                    + int(rng.integers(3, 10))))
        tr = PoseTracks(**{k: (v[:, :t] if v.ndim >= 2 and k in ("hand_rel", "hand_world",
                                                                 "hand_w", "wiggle")
                               else v[:t]) for k, v in vars(tr).items()})
        labels = labels[:t]
        spans = [(c, s, min(e, t)) for c, s, e in spans if s < t]
    t = labels.shape[0]
    # natural sway: slow wandering of pelvis, lean and head
    sw = _smooth_noise(rng, t, 4, 20.0)
    still = 1.0 - np.clip(tr.gait_amp, 0, 1)
    tr.root = tr.root + subject.sway * sw[:, :2] * still[:, None]
    tr.lean = tr.lean + 0.025 * sw[:, 2]
    tr.head = tr.head + 0.06 * sw[:, 3]
    joints = forward_kinematics(subject, tr)
    outside = ((tr.root[:, 0] < r["x"][0]) | (tr.root[:, 0] > r["x"][1])
               | (tr.root[:, 1] < r["z"][0]) | (tr.root[:, 1] > r["z"][1]))
    # objects: replay the events over the frames
    obj_pos, obj_vis, obj_held, obj_hand, screens = {}, {}, {}, {}, {}
    hand_joint = (11, 7)
    for o in scene.objects:
        pos = np.tile(np.array(o.home), (t, 1))
        vis = np.ones(t, bool)
        hand = np.full(t, -1, np.int8)
        held = np.zeros(t, bool)
        holder = -1
        if o.start_in_hand_when and o.start_in_hand_when in activity.actions:
            holder = b._hand_index(o.start_hand)
        state_pos, hidden = np.array(o.home), o.hidden_at_home and holder < 0
        evs = sorted((e for e in b.events if e[2] == o.name), key=lambda e: e[0])
        ei = 0
        on = bool(o.screen and o.screen.get("start", "off") == "on")
        scr = np.zeros(t, bool)
        for f in range(t):
            while ei < len(evs) and evs[ei][0] <= f:
                _, kind, _, side, p, flag = evs[ei]
                if kind == "grasp":
                    holder, hidden = side, False
                elif kind == "release":
                    holder, state_pos, hidden = -1, p, flag
                elif kind == "contact":
                    held[max(0, f - 6): f + 6] = True
                elif kind == "screen":
                    on = flag
                ei += 1
            if holder >= 0:
                pos[f] = joints[f, hand_joint[holder]] - np.array([0.0, 0.3 * o.size[1], 0.0])
                held[f] = True
                hand[f] = holder
            else:
                pos[f] = state_pos
            vis[f] = not hidden
            scr[f] = on
        obj_pos[o.name], obj_vis[o.name], obj_held[o.name], obj_hand[o.name] = pos, vis, held, hand
        if o.screen:
            screens[o.name] = scr
    return Performance(joints=joints, labels=labels, spans=spans, outside=outside,
                       obj_pos=obj_pos, obj_visible=obj_vis, obj_held=obj_held,
                       obj_hand=obj_hand, screen_on=screens, subject=subject,
                       actions=list(activity.actions))
