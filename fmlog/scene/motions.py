"""Moving obstacles: each one's pose as a function of time (the problem format's `motions` section).

Sits beside the static scene at the start of the data flow: a dynamic scenario (`fmlog.scene.scenarios`)
is a static problem plus `Motions`, and a closed-loop session (`fmlog.session`) asks
`Motions.obstacles_at(t_s)` for the true moving obstacles at any time. Three kinds of moving obstacle:

- `RigidMotion`: one primitive (box, cylinder, sphere) following pose waypoints (t_s, position_m,
  quat_wxyz), interpolated per segment with a time scaling s(u), u = (t - t_i) / (t_{i+1} - t_i):
  "linear" s = u, or "min_jerk" s = 10u^3 - 15u^4 + 6u^5 (zero velocity and acceleration at every
  waypoint); positions p_i + s (p_{i+1} - p_i), orientations slerped with the same s. Before the first
  waypoint it rests at the first pose, after the last at the last. `appear_s`: absent before that time.
- `CapsuleChain`: a chain of capsules (a human arm: upper arm, forearm, hand) through P points following
  point waypoints (t_s, points_m (P, 3)), each point interpolated as above. Capsule i spans points i and
  i+1 with radius radii_m[i]; as primitives it is a cylinder (axis = the segment) and a sphere at each
  end, whose union is exactly the capsule. The parts are named `<name>/<segment>` (+ `/a`, `/b` for the
  end spheres).
- `DropOnPlan`: an obstacle that appears on the robot's current plan mid-motion. It has no fixed place:
  at `at_s` the session resolves it (`resolve`) at the tool position its current plan reaches at
  at_s + lead_s; it appears `fall_height_m` above that point and falls onto it in `fall_s` (min-jerk),
  then stays. Resolved, it is a `RigidMotion` (recorded with the session).

Units: seconds and metres in the robot base frame, quaternions wxyz. `to_dict` / `motions_from_dict`
write and validate the JSON (`fmlog.scene.io` documents the section).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace

import numpy as np

from fmlog.errors import ProblemError
from fmlog.rotations import is_unit_quaternion, quat_wxyz_from_z_to
from fmlog.scene.types import OBSTACLE_KINDS, Obstacle

INTERPOLATIONS = ("linear", "min_jerk")
MOTION_KINDS = ("rigid", "capsule_chain", "drop_on_plan")
MAX_DURATION_S = 600.0
MAX_WAYPOINTS = 1_000
_USED_SIZES = {"box": 3, "cylinder": 2, "sphere": 1}


def time_scaling(u: np.ndarray, interpolation: str) -> np.ndarray:
    """s(u) on [0, 1] of an interpolation ("linear" u, "min_jerk" 10u^3 - 15u^4 + 6u^5)."""
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    return u if interpolation == "linear" else u**3 * (10.0 + u * (-15.0 + 6.0 * u))


def _segment(times_s: np.ndarray, t_s: float, interpolation: str) -> tuple[int, float]:
    """(i, s): t_s lies in waypoint segment i (clamped to the ends), at time scaling s in [0, 1]."""
    if t_s <= times_s[0] or len(times_s) == 1:
        return 0, 0.0
    if t_s >= times_s[-1]:
        return len(times_s) - 2, 1.0
    i = int(np.searchsorted(times_s, t_s, side="right") - 1)
    u = (t_s - times_s[i]) / (times_s[i + 1] - times_s[i])
    return i, float(time_scaling(u, interpolation))


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    d = float(np.dot(q0, q1))
    if d < 0.0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + s * (q1 - q0)
    else:
        th = math.acos(d)
        q = (math.sin((1 - s) * th) * q0 + math.sin(s * th) * q1) / math.sin(th)
    return q / np.linalg.norm(q)


@dataclass(frozen=True)
class Shape:
    """A primitive's kind and size (as for obstacles: box full extents, cylinder (r, h, 0), sphere (r, 0, 0))."""

    kind: str
    size_m: tuple[float, float, float]


@dataclass(frozen=True)
class RigidMotion:
    """One primitive on pose waypoints: times_s (W,) increasing, positions_m (W, 3), quats_wxyz (W, 4)."""

    name: str
    shape: Shape
    times_s: tuple[float, ...]
    positions_m: tuple[tuple[float, float, float], ...]
    quats_wxyz: tuple[tuple[float, float, float, float], ...]
    interpolation: str = "min_jerk"
    appear_s: float | None = None  # absent before this time (None: always present)

    kind = "rigid"

    def obstacles_at(self, t_s: float) -> tuple[Obstacle, ...]:
        if self.appear_s is not None and t_s < self.appear_s:
            return ()
        times = np.asarray(self.times_s)
        i, s = _segment(times, float(t_s), self.interpolation)
        j = min(i + 1, len(times) - 1)
        p = np.asarray(self.positions_m[i]) + s * (np.asarray(self.positions_m[j]) - np.asarray(self.positions_m[i]))
        q = _slerp(self.quats_wxyz[i], self.quats_wxyz[j], s)
        return (Obstacle(self.shape.kind, self.shape.size_m, tuple(float(x) for x in p),
                         tuple(float(x) for x in q), self.name),)

    def names(self) -> tuple[str, ...]:
        return (self.name,)

    def max_speed_m_s(self) -> float:
        """Peak speed of the centre [m/s] (min-jerk: 1.875 x the segment's mean speed)."""
        peak = 1.0 if self.interpolation == "linear" else 1.875
        t, p = np.asarray(self.times_s), np.asarray(self.positions_m)
        if len(t) < 2:
            return 0.0
        return float(np.max(peak * np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)))


@dataclass(frozen=True)
class CapsuleChain:
    """Capsules through P points on point waypoints: times_s (W,), points_m (W, P, 3), radii_m (P-1,)."""

    name: str
    segments: tuple[str, ...]  # (P-1,) capsule names, e.g. ("upper_arm", "forearm", "hand")
    radii_m: tuple[float, ...]
    times_s: tuple[float, ...]
    points_m: tuple[tuple[tuple[float, float, float], ...], ...]
    interpolation: str = "min_jerk"

    kind = "capsule_chain"

    def points_at(self, t_s: float) -> np.ndarray:
        """(P, 3) [m]: the chain's points at t_s."""
        times = np.asarray(self.times_s)
        pts = np.asarray(self.points_m, dtype=np.float64)
        i, s = _segment(times, float(t_s), self.interpolation)
        j = min(i + 1, len(times) - 1)
        return pts[i] + s * (pts[j] - pts[i])

    def capsules_at(self, t_s: float) -> list[tuple[str, np.ndarray, np.ndarray, float]]:
        """[(segment name, p0 (3,), p1 (3,), radius)] at t_s."""
        p = self.points_at(t_s)
        return [(n, p[k], p[k + 1], float(r)) for k, (n, r) in enumerate(zip(self.segments, self.radii_m))]

    def obstacles_at(self, t_s: float) -> tuple[Obstacle, ...]:
        out = []
        for seg, p0, p1, r in self.capsules_at(t_s):
            base = f"{self.name}/{seg}"
            length = float(np.linalg.norm(p1 - p0))
            if length > 1e-6:
                out.append(Obstacle("cylinder", (r, length, 0.0), tuple(float(x) for x in (p0 + p1) / 2),
                                    tuple(float(x) for x in quat_wxyz_from_z_to(np.asarray(p1 - p0, float)[None])[0]), base))
            for end, c in (("a", p0), ("b", p1)):
                out.append(Obstacle("sphere", (r, 0.0, 0.0), tuple(float(x) for x in c), (1.0, 0.0, 0.0, 0.0),
                                    f"{base}/{end}"))
        return tuple(out)

    def names(self) -> tuple[str, ...]:
        return tuple(n for seg in self.segments for n in (f"{self.name}/{seg}", f"{self.name}/{seg}/a",
                                                          f"{self.name}/{seg}/b"))

    def max_speed_m_s(self) -> float:
        """Peak speed of any chain point [m/s]."""
        peak = 1.0 if self.interpolation == "linear" else 1.875
        t, p = np.asarray(self.times_s), np.asarray(self.points_m)
        if len(t) < 2:
            return 0.0
        return float(np.max(peak * np.linalg.norm(np.diff(p, axis=0), axis=2) / np.diff(t)[:, None]))


@dataclass(frozen=True)
class DropOnPlan:
    """An obstacle dropped onto the robot's current plan: resolved by the session at `at_s`."""

    name: str
    shape: Shape
    at_s: float
    lead_s: float  # lands where the current plan's tool0 is at at_s + lead_s
    fall_s: float
    fall_height_m: float

    kind = "drop_on_plan"

    def resolve(self, landing_m) -> RigidMotion:
        """The rigid motion of this drop onto landing_m (3,) [m]: appears above it at at_s, lands at at_s + fall_s."""
        p = tuple(float(x) for x in np.asarray(landing_m, float))
        top = (p[0], p[1], p[2] + self.fall_height_m)
        ident = (1.0, 0.0, 0.0, 0.0)
        return RigidMotion(self.name, self.shape, (self.at_s, self.at_s + self.fall_s), (top, p), (ident, ident),
                           "min_jerk", appear_s=self.at_s)

    def obstacles_at(self, t_s: float) -> tuple[Obstacle, ...]:
        return ()  # nowhere until resolved

    def names(self) -> tuple[str, ...]:
        return (self.name,)

    def max_speed_m_s(self) -> float:
        return 1.875 * self.fall_height_m / self.fall_s


Moving = RigidMotion | CapsuleChain | DropOnPlan


@dataclass(frozen=True)
class Motions:
    """The `motions` section: the scenario's name, how long a session of it lasts, its moving obstacles."""

    scenario: str
    duration_s: float
    moving: tuple[Moving, ...] = field(default_factory=tuple)

    def obstacles_at(self, t_s: float) -> tuple[Obstacle, ...]:
        """The moving obstacles present at t_s (an unresolved DropOnPlan: none)."""
        return tuple(o for m in self.moving for o in m.obstacles_at(t_s))

    def unresolved(self) -> tuple[DropOnPlan, ...]:
        return tuple(m for m in self.moving if isinstance(m, DropOnPlan))

    def with_resolved(self, name: str, motion: RigidMotion) -> "Motions":
        """A copy with moving obstacle `name` replaced by `motion`."""
        return replace(self, moving=tuple(motion if m.name == name else m for m in self.moving))

    def max_speed_m_s(self) -> float:
        return max((m.max_speed_m_s() for m in self.moving), default=0.0)


# ---- JSON -------------------------------------------------------------------------------------------
def _num(x) -> float:
    return float(x)


def _pose_list(v) -> list[float]:
    return [float(x) for x in v]


def motion_to_dict(m: Moving) -> dict:
    d: dict = {"name": m.name, "kind": m.kind}
    if isinstance(m, CapsuleChain):
        d.update(interpolation=m.interpolation, segments=list(m.segments), radii_m=_pose_list(m.radii_m),
                 waypoints=[{"t_s": _num(t), "points_m": [_pose_list(p) for p in pts]}
                            for t, pts in zip(m.times_s, m.points_m)])
        return d
    d["shape"] = {"kind": m.shape.kind, "size_m": _pose_list(m.shape.size_m)}
    if isinstance(m, DropOnPlan):
        d.update(at_s=_num(m.at_s), lead_s=_num(m.lead_s), fall_s=_num(m.fall_s), fall_height_m=_num(m.fall_height_m))
        return d
    d.update(interpolation=m.interpolation, appear_s=None if m.appear_s is None else _num(m.appear_s),
             waypoints=[{"t_s": _num(t), "position_m": _pose_list(p), "quat_wxyz": _pose_list(q)}
                        for t, p, q in zip(m.times_s, m.positions_m, m.quats_wxyz)])
    return d


def motions_to_dict(motions: Motions) -> dict:
    return {"scenario": motions.scenario, "duration_s": float(motions.duration_s),
            "moving": [motion_to_dict(m) for m in motions.moving]}


def _err(where: str, fld: str, msg: str) -> ProblemError:
    return ProblemError(f'{where}: field "{fld}": {msg}')


def _finite(where: str, fld: str, v, low: float | None = None, high: float | None = None, strict: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _err(where, fld, f"{json.dumps(v)[:40]} is not a finite number")
    if low is not None and (v < low or (strict and v == low)):
        raise _err(where, fld, f"{v} must be {'>' if strict else '>='} {low}")
    if high is not None and v > high:
        raise _err(where, fld, f"{v} must be <= {high}")
    return float(v)


def _vec(where: str, fld: str, v, n: int, bound: float = 100.0) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise _err(where, fld, f"must be a list of {n} numbers, got {json.dumps(v)[:80]}")
    return tuple(_finite(where, f"{fld}[{i}]", x, -bound, bound) for i, x in enumerate(v))


def _keys(where: str, fld: str, d, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> None:
    if not isinstance(d, dict):
        raise _err(where, fld, "must be an object")
    unknown = sorted(set(d) - set(required) - set(optional))
    if unknown:
        raise _err(where, f"{fld}.{unknown[0]}", f"unknown field; allowed: {', '.join(required + optional)}")
    missing = [k for k in required if k not in d]
    if missing:
        raise _err(where, f"{fld}.{missing[0]}", "missing")


def _shape(where: str, fld: str, d) -> Shape:
    _keys(where, fld, d, ("kind", "size_m"))
    if d["kind"] not in OBSTACLE_KINDS:
        raise _err(where, f"{fld}.kind", f"{json.dumps(d['kind'])} is not one of {', '.join(OBSTACLE_KINDS)}")
    size = _vec(where, f"{fld}.size_m", d["size_m"], 3)
    used = _USED_SIZES[d["kind"]]
    if any(s <= 0 for s in size[:used]) or any(s != 0 for s in size[used:]):
        raise _err(where, f"{fld}.size_m", f"{d['kind']} needs {used} positive entries then zeros, got {list(size)}")
    return Shape(d["kind"], size)


def _times(where: str, fld: str, waypoints) -> tuple[float, ...]:
    if not isinstance(waypoints, list) or not 1 <= len(waypoints) <= MAX_WAYPOINTS:
        raise _err(where, fld, f"must be a list of 1..{MAX_WAYPOINTS} waypoints")
    times = []
    for i, w in enumerate(waypoints):
        if not isinstance(w, dict) or "t_s" not in w:
            raise _err(where, f"{fld}[{i}].t_s", "missing")
        times.append(_finite(where, f"{fld}[{i}].t_s", w["t_s"], 0.0, MAX_DURATION_S))
    bad = next((i for i in range(1, len(times)) if times[i] <= times[i - 1]), None)
    if bad is not None:
        raise _err(where, f"{fld}[{bad}].t_s", f"{times[bad]} is not after the previous waypoint's {times[bad - 1]}; "
                                              "times must increase")
    return tuple(times)


def _interp(where: str, fld: str, v) -> str:
    if v not in INTERPOLATIONS:
        raise _err(where, fld, f"{json.dumps(v)} is not one of {', '.join(INTERPOLATIONS)}")
    return v


def motion_from_dict(d, where: str, fld: str) -> Moving:
    if not isinstance(d, dict) or d.get("kind") not in MOTION_KINDS:
        got = json.dumps(d.get("kind") if isinstance(d, dict) else d)[:40]
        raise _err(where, f"{fld}.kind", f"{got} is not one of {', '.join(MOTION_KINDS)}")
    if not isinstance(d.get("name"), str) or not d["name"]:
        raise _err(where, f"{fld}.name", "must be a non-empty string")
    kind = d["kind"]
    if kind == "rigid":
        _keys(where, fld, d, ("name", "kind", "shape", "interpolation", "waypoints"), ("appear_s",))
        times = _times(where, f"{fld}.waypoints", d["waypoints"])
        pos, quats = [], []
        for i, w in enumerate(d["waypoints"]):
            _keys(where, f"{fld}.waypoints[{i}]", w, ("t_s", "position_m", "quat_wxyz"))
            pos.append(_vec(where, f"{fld}.waypoints[{i}].position_m", w["position_m"], 3))
            q = _vec(where, f"{fld}.waypoints[{i}].quat_wxyz", w["quat_wxyz"], 4)
            if not is_unit_quaternion(q):
                raise _err(where, f"{fld}.waypoints[{i}].quat_wxyz", f"norm {np.linalg.norm(q):.6g} is not 1 (unit, wxyz)")
            quats.append(q)
        appear = d.get("appear_s")
        appear = None if appear is None else _finite(where, f"{fld}.appear_s", appear, 0.0, MAX_DURATION_S)
        return RigidMotion(d["name"], _shape(where, f"{fld}.shape", d["shape"]), times, tuple(pos), tuple(quats),
                           _interp(where, f"{fld}.interpolation", d["interpolation"]), appear)
    if kind == "capsule_chain":
        _keys(where, fld, d, ("name", "kind", "interpolation", "segments", "radii_m", "waypoints"))
        segs = d["segments"]
        if not isinstance(segs, list) or not segs or not all(isinstance(s, str) and s for s in segs) \
                or len(set(segs)) != len(segs):
            raise _err(where, f"{fld}.segments", "must be a list of distinct non-empty names")
        radii = d["radii_m"]
        if not isinstance(radii, list) or len(radii) != len(segs):
            raise _err(where, f"{fld}.radii_m", f"must be a list of {len(segs)} radii (one per segment)")
        radii = tuple(_finite(where, f"{fld}.radii_m[{i}]", r, 0.0, 1.0, strict=True) for i, r in enumerate(radii))
        times = _times(where, f"{fld}.waypoints", d["waypoints"])
        pts = []
        for i, w in enumerate(d["waypoints"]):
            _keys(where, f"{fld}.waypoints[{i}]", w, ("t_s", "points_m"))
            p = w["points_m"]
            if not isinstance(p, list) or len(p) != len(segs) + 1:
                raise _err(where, f"{fld}.waypoints[{i}].points_m", f"must be a list of {len(segs) + 1} points")
            pts.append(tuple(_vec(where, f"{fld}.waypoints[{i}].points_m[{k}]", x, 3) for k, x in enumerate(p)))
        return CapsuleChain(d["name"], tuple(segs), radii, times, tuple(pts),
                            _interp(where, f"{fld}.interpolation", d["interpolation"]))
    _keys(where, fld, d, ("name", "kind", "shape", "at_s", "lead_s", "fall_s", "fall_height_m"))
    return DropOnPlan(d["name"], _shape(where, f"{fld}.shape", d["shape"]),
                      _finite(where, f"{fld}.at_s", d["at_s"], 0.0, MAX_DURATION_S),
                      _finite(where, f"{fld}.lead_s", d["lead_s"], 0.0, MAX_DURATION_S),
                      _finite(where, f"{fld}.fall_s", d["fall_s"], 0.0, 60.0, strict=True),
                      _finite(where, f"{fld}.fall_height_m", d["fall_height_m"], 0.0, 10.0))


def motions_from_dict(d, where: str, static_names=()) -> Motions:
    """Validate a `motions` section; names must be unique among themselves and the static obstacles."""
    fld = "motions"
    _keys(where, fld, d, ("scenario", "duration_s", "moving"))
    if not isinstance(d["scenario"], str) or not d["scenario"]:
        raise _err(where, f"{fld}.scenario", "must be a non-empty string")
    duration = _finite(where, f"{fld}.duration_s", d["duration_s"], 0.0, MAX_DURATION_S, strict=True)
    if not isinstance(d["moving"], list):
        raise _err(where, f"{fld}.moving", "must be a list of moving obstacles")
    moving = tuple(motion_from_dict(m, where, f"{fld}.moving[{i}]") for i, m in enumerate(d["moving"]))
    names = list(static_names) + [n for m in moving for n in m.names()]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise _err(where, fld, f"obstacle name {json.dumps(dup)} is used twice; names must be unique")
    return Motions(d["scenario"], duration, moving)
