"""Scene files: places, furniture, objects, action classes with their motions, and the grammar.

A scene is data (``wbtm/sim/scenes/<name>.yaml``, or any file passed as a split's ``scene``);
this module parses and validates it into frozen dataclasses. It knows nothing of bodies,
rendering or files other than the scene file.

Schema (world metres, floor y = 0, y up): ``name``, ``folders`` (scene folders on disk; videos
alternate), ``mirror_folders`` (folders whose room is the x-mirrored layout), ``class_table_size``,
``room`` {x, z, height, floor, floor_texture, wall, ceiling}, ``walk_area`` {x, z}, ``start``
[x, z], ``views`` [{pos, look}], ``furniture`` [{name, center, size, color, texture}], ``points``
{name: [x, y, z]}, ``places`` {name: {stand: [x, z], face: [x, z], outside}}, ``objects``
[{name, shape box|cylinder, size, color, texture, home, movable, hidden_at_home,
start_in_hand {when, hand}, screen {face, on, off, start}}], ``actions`` [{id, name, object,
phases: [{place (a place or ``wander``), frames: [min, max], keys: [...]}]}] and ``grammar``
{chains [{actions, p}], free [{action, p}], final [{action, p}], min_actions, max_actions,
forgettable {action: object}}. A key has ``t`` (0..1) and any of ``R``/``L`` (a named body pose
rest|carry|chest|mouth, a body-frame [forward, left, up-above-pelvis], ``obj`` or ``pt:NAME``),
``lean``, ``crouch``, ``sit``, ``head``, ``grasp``/``release`` (R|L, with ``to`` home|pt:NAME and
``hide``), ``contact``, ``set`` {screen: on|off}, ``wiggle`` {hand R|L|B, amp, hz}.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "SceneError", "Furniture", "SceneObject", "Place", "Phase", "ActionClass", "Chain",
    "Grammar", "SceneDef", "load_scene", "builtin_scene_path", "BUILTIN_SCENES",
]

BUILTIN_SCENES = ("office", "kitchen")
_HANDS = ("R", "L", "B")
_KEY_FIELDS = {"t", "R", "L", "lean", "crouch", "sit", "head", "grasp", "release", "to",
               "contact", "set", "wiggle", "hide"}


class SceneError(ValueError):
    """A scene file is malformed; the message names the file and the offending entry."""


@dataclass(frozen=True)
class Furniture:
    name: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    color: tuple[int, int, int]
    texture: str = "plain"


@dataclass(frozen=True)
class SceneObject:
    """An object the person interacts with. ``movable`` objects can be held; appliances not."""

    name: str
    shape: str
    size: tuple[float, float, float]
    color: tuple[int, int, int]
    home: tuple[float, float, float]
    texture: str = "plain"
    movable: bool = True
    hidden_at_home: bool = False
    start_in_hand_when: str = ""
    start_hand: str = "L"
    screen: dict | None = None


@dataclass(frozen=True)
class Place:
    stand: tuple[float, float]
    face: tuple[float, float]
    outside: bool = False


@dataclass(frozen=True)
class Phase:
    """One part of an action performed at one place: duration range (frames) and keyframes."""

    place: str
    frames: tuple[int, int]
    keys: tuple[dict, ...]


@dataclass(frozen=True)
class ActionClass:
    id: int
    name: str
    object: str
    phases: tuple[Phase, ...]


@dataclass(frozen=True)
class Chain:
    actions: tuple[str, ...]
    p: float


@dataclass(frozen=True)
class Grammar:
    """Chains co-occur in a fixed order and interleave; free actions go anywhere; final ones last.

    ``forgettable`` maps an action name to the object whose box marks it when it is forgotten.
    """

    chains: tuple[Chain, ...]
    free: tuple[tuple[str, float], ...]
    final: tuple[tuple[str, float], ...]
    min_actions: int
    max_actions: int
    forgettable: dict[str, str] = field(default_factory=dict)

    def fixed_orders(self) -> list[tuple[str, str]]:
        """All (earlier, later) pairs implied by the chains."""
        pairs = []
        for c in self.chains:
            for i, a in enumerate(c.actions):
                pairs.extend((a, b) for b in c.actions[i + 1:])
        return pairs


@dataclass(frozen=True)
class SceneDef:
    name: str
    folders: tuple[str, ...]
    mirror_folders: tuple[str, ...]
    class_table_size: int
    room: dict
    walk_area: dict
    start: tuple[float, float]
    views: tuple[dict, ...]
    furniture: tuple[Furniture, ...]
    points: dict[str, tuple[float, float, float]]
    places: dict[str, Place]
    objects: tuple[SceneObject, ...]
    actions: tuple[ActionClass, ...]
    grammar: Grammar
    source: str = ""

    def action(self, name: str) -> ActionClass:
        for a in self.actions:
            if a.name == name:
                return a
        raise KeyError(f"scene {self.name!r} has no action {name!r}")

    def object(self, name: str) -> SceneObject:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(f"scene {self.name!r} has no object {name!r}")

    def class_names(self) -> tuple[str, ...]:
        """The class table: entry i names class id i + 1, '' where the id is unused."""
        names = [""] * self.class_table_size
        for a in self.actions:
            names[a.id - 1] = a.name
        return tuple(names)

    def mirrored(self) -> SceneDef:
        """The same scene mirrored in x (a second room with the same furniture)."""
        def mx(p):
            return (-p[0], *p[1:])

        room = dict(self.room)
        room["x"] = [-self.room["x"][1], -self.room["x"][0]]
        room["wall"] = [int(0.85 * c + 30) for c in self.room["wall"]]
        room["floor"] = [int(c * 0.8) for c in self.room["floor"]]
        wa = dict(self.walk_area)
        wa["x"] = [-self.walk_area["x"][1], -self.walk_area["x"][0]]
        objs = []
        for o in self.objects:
            scr = None
            if o.screen is not None:
                scr = dict(o.screen)
                scr["face"] = {"-x": "+x", "+x": "-x"}.get(scr["face"], scr["face"])
            objs.append(SceneObject(o.name, o.shape, o.size, o.color, mx(o.home), o.texture,
                                    o.movable, o.hidden_at_home, o.start_in_hand_when,
                                    o.start_hand, scr))
        return SceneDef(
            self.name, self.folders, self.mirror_folders, self.class_table_size, room, wa,
            mx(self.start), tuple({"pos": list(mx(v["pos"])), "look": list(mx(v["look"]))}
                                  for v in self.views),
            tuple(Furniture(f.name, mx(f.center), f.size, f.color, f.texture)
                  for f in self.furniture),
            {k: mx(v) for k, v in self.points.items()},
            {k: Place(mx(p.stand), mx(p.face), p.outside) for k, p in self.places.items()},
            tuple(objs), self.actions, self.grammar, self.source + " (mirrored)")


def builtin_scene_path(name: str) -> Path:
    return Path(__file__).parent / "scenes" / f"{name}.yaml"


def _tuple(where: str, x: Any, n: int, kind=float) -> tuple:
    if not isinstance(x, (list, tuple)) or len(x) != n:
        raise SceneError(f"{where}: expected a list of {n} numbers, found {x!r}")
    try:
        return tuple(kind(v) for v in x)
    except (TypeError, ValueError):
        raise SceneError(f"{where}: expected numbers, found {x!r}") from None


def _req(where: str, d: Any, key: str) -> Any:
    if not isinstance(d, dict) or key not in d:
        raise SceneError(f"{where}: missing required entry {key!r}")
    return d[key]


def _screen(where: str, name: str, scr: Any) -> dict | None:
    """Normalise a screen entry (YAML 1.1 reads the keys on/off as booleans)."""
    if scr is None:
        return None
    out = {}
    for k, v in dict(scr).items():
        k = {True: "on", False: "off"}.get(k, k)
        v = {True: "on", False: "off"}.get(v, v) if k == "start" else v
        out[str(k)] = v
    for k in ("on", "off", "face"):
        if k not in out:
            raise SceneError(f"{where}: object {name}.screen: missing {k!r}")
    return out


def load_scene(path_or_name: str | Path) -> SceneDef:
    """Load and validate a scene file (a path, or the name of a built-in scene)."""
    p = Path(path_or_name)
    if not p.suffix and str(path_or_name) in BUILTIN_SCENES:
        p = builtin_scene_path(str(path_or_name))
    if not p.is_file():
        raise SceneError(f"{p}: scene file not found "
                         f"(built-in scenes: {', '.join(BUILTIN_SCENES)})")
    try:
        doc = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise SceneError(f"{p}: not valid YAML ({exc})") from None
    w = str(p)
    furniture = tuple(
        Furniture(str(_req(w, f, "name")), _tuple(f"{w}: furniture {f.get('name')}.center",
                                                  f["center"], 3),
                  _tuple(f"{w}: furniture {f.get('name')}.size", _req(w, f, "size"), 3),
                  _tuple(f"{w}: furniture {f.get('name')}.color", _req(w, f, "color"), 3, int),
                  str(f.get("texture", "plain")))
        for f in doc.get("furniture", []))
    points = {str(k): _tuple(f"{w}: points.{k}", v, 3) for k, v in doc.get("points", {}).items()}
    places = {}
    for k, v in _req(w, doc, "places").items():
        places[str(k)] = Place(_tuple(f"{w}: places.{k}.stand", _req(w, v, "stand"), 2),
                               _tuple(f"{w}: places.{k}.face", _req(w, v, "face"), 2),
                               bool(v.get("outside", False)))
    objects = []
    for o in _req(w, doc, "objects"):
        name = str(_req(w, o, "name"))
        shape = str(o.get("shape", "box"))
        if shape not in ("box", "cylinder"):
            raise SceneError(f"{w}: object {name}: shape must be box or cylinder, found {shape!r}")
        sih = o.get("start_in_hand") or {}
        objects.append(SceneObject(
            name, shape, _tuple(f"{w}: object {name}.size", _req(w, o, "size"), 3),
            _tuple(f"{w}: object {name}.color", _req(w, o, "color"), 3, int),
            _tuple(f"{w}: object {name}.home", _req(w, o, "home"), 3),
            str(o.get("texture", "plain")), bool(o.get("movable", True)),
            bool(o.get("hidden_at_home", False)), str(sih.get("when", "")),
            str(sih.get("hand", "L")), _screen(w, name, o.get("screen"))))
    obj_names = {o.name for o in objects}
    size = int(_req(w, doc, "class_table_size"))
    actions, ids = [], set()
    for a in _req(w, doc, "actions"):
        name = str(_req(w, a, "name"))
        aid = int(_req(w, a, "id"))
        if not 1 <= aid <= size or aid in ids:
            raise SceneError(f"{w}: action {name}: id {aid} is outside 1..{size} or repeated")
        ids.add(aid)
        obj = str(a.get("object", "") or "")
        if obj and obj not in obj_names:
            raise SceneError(f"{w}: action {name}: unknown object {obj!r}")
        phases = []
        for ph in _req(w, a, "phases"):
            place = str(_req(f"{w}: action {name}", ph, "place"))
            if place != "wander" and place not in places:
                raise SceneError(f"{w}: action {name}: unknown place {place!r} "
                                 f"(known: {', '.join(sorted(places))}, wander)")
            keys = tuple(dict(k) for k in _req(f"{w}: action {name}", ph, "keys"))
            for k in keys:
                bad = set(k) - _KEY_FIELDS
                if bad:
                    raise SceneError(f"{w}: action {name}: unknown key fields {sorted(bad)}")
                for hand in ("R", "L"):
                    v = k.get(hand)
                    if isinstance(v, str) and v.startswith("pt:") and v[3:] not in points:
                        raise SceneError(f"{w}: action {name}: unknown point {v!r}")
                for ev in ("grasp", "release"):
                    if ev in k and k[ev] not in ("R", "L"):
                        raise SceneError(f"{w}: action {name}: {ev} must be R or L")
                if "wiggle" in k and k["wiggle"].get("hand", "R") not in _HANDS:
                    raise SceneError(f"{w}: action {name}: wiggle hand must be R, L or B")
            ts = [float(_req(f"{w}: action {name} key", k, "t")) for k in keys]
            if ts != sorted(ts) or ts[0] != 0.0 or ts[-1] != 1.0:
                raise SceneError(f"{w}: action {name}: key times must rise from 0 to 1, "
                                 f"found {ts}")
            fr = _tuple(f"{w}: action {name}.frames", _req(w, ph, "frames"), 2, int)
            phases.append(Phase(place, fr, keys))
        actions.append(ActionClass(aid, name, obj, tuple(phases)))
    names = {a.name for a in actions}
    g = _req(w, doc, "grammar")

    def check(n, what):
        if n not in names:
            raise SceneError(f"{w}: grammar.{what}: unknown action {n!r}")
        return n

    chains = tuple(Chain(tuple(check(str(x), "chains") for x in c["actions"]), float(c["p"]))
                   for c in g.get("chains", []))
    free = tuple((check(str(x["action"]), "free"), float(x["p"])) for x in g.get("free", []))
    final = tuple((check(str(x["action"]), "final"), float(x["p"])) for x in g.get("final", []))
    forget = {}
    for k, v in (g.get("forgettable") or {}).items():
        check(str(k), "forgettable")
        if v not in obj_names:
            raise SceneError(f"{w}: grammar.forgettable.{k}: unknown object {v!r}")
        forget[str(k)] = str(v)
    grammar = Grammar(chains, free, final, int(g.get("min_actions", 2)),
                      int(g.get("max_actions", 7)), forget)
    folders = tuple(str(f) for f in doc.get("folders", [doc["name"]]))
    views = tuple(dict(v) for v in _req(w, doc, "views"))
    if not views:
        raise SceneError(f"{w}: views: at least one camera view is needed")
    return SceneDef(
        name=str(_req(w, doc, "name")), folders=folders,
        mirror_folders=tuple(str(f) for f in doc.get("mirror_folders", [])),
        class_table_size=size, room=dict(_req(w, doc, "room")),
        walk_area=dict(_req(w, doc, "walk_area")), start=_tuple(f"{w}: start", doc["start"], 2),
        views=views, furniture=furniture, points=points, places=places,
        objects=tuple(objects), actions=tuple(actions), grammar=grammar, source=w)
