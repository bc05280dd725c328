"""Seven procedural scene families of densely arranged obstacles in the UR5e's reach.

Start of the data flow: `build_scene(env, rng)` returns the obstacles of one randomized scene
plus the target regions (boxes in which tool0 must lie) where starts and goals are drawn. Every
family stands on the table (top at z = 0) and keeps out of a 0.15 m radius cylinder around the
base axis. Families: 1 shelves/cubbies, 2 tabletop clutter, 3 dresser with open drawers,
4 cage of pillars, 5 beams over a table, 6 bins, 7 (held out, "unseen") a wall with openings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmlog.rotations import quat_wxyz_from_yaw
from fmlog.scene.types import Obstacle

FAMILY_NAMES = {1: "shelves", 2: "tabletop", 3: "dresser", 4: "pillars", 5: "beams", 6: "bins", 7: "wall"}
BASE_CLEARANCE_M = 0.15
_T = 0.02  # board / wall thickness [m]
_INTO = (1.0, 0.0, 0.0)  # approach along a unit's local x: away from the base, into the unit (horizontal)


@dataclass(frozen=True)
class Region:
    """An oriented box (yaw about z) in the base frame where tool0 may be placed.

    `approach` is the unit direction (base frame) tool0's z axis points along when a goal is placed
    here as a tool pose: into a shelf cell or through a window, down into a drawer or a bin."""

    centre_m: np.ndarray  # (3,)
    half_m: np.ndarray  # (3,)
    yaw_rad: float
    name: str
    approach: tuple[float, float, float] = (0.0, 0.0, -1.0)

    def contains(self, p_m: np.ndarray) -> np.ndarray:
        """p_m: (N, 3) -> (N,) bool."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        d = p_m - self.centre_m
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
        return np.all(np.abs(local) <= self.half_m, axis=1)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, 3) uniform points inside."""
        local = rng.uniform(-1, 1, (n, 3)) * self.half_m
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return self.centre_m + np.stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1], local[:, 2]], 1)


class _Frame:
    """A unit placed at azimuth `yaw` with its local origin at `origin` (local x points away from the base)."""

    def __init__(self, origin_xy, yaw: float):
        self.o = np.array([origin_xy[0], origin_xy[1], 0.0])
        self.yaw = yaw
        self.c, self.s = math.cos(yaw), math.sin(yaw)

    def world(self, p) -> np.ndarray:
        x, y, z = p
        return self.o + np.array([self.c * x - self.s * y, self.s * x + self.c * y, z])

    def box(self, name: str, size, centre, yaw: float = 0.0) -> Obstacle:
        return _box(name, size, self.world(centre), self.yaw + yaw)

    def region(self, name: str, centre, half, approach=(0.0, 0.0, -1.0)) -> Region:
        """A region in this frame; `approach` in frame axes (default straight down)."""
        ax, ay, az = approach
        world = (self.c * ax - self.s * ay, self.s * ax + self.c * ay, az)
        return Region(self.world(centre), np.asarray(half, float), self.yaw, name, tuple(float(v) for v in world))


def _box(name, size, centre, yaw=0.0) -> Obstacle:
    return Obstacle("box", tuple(float(v) for v in size), tuple(float(v) for v in centre), quat_wxyz_from_yaw(float(yaw)), name)


def table() -> Obstacle:
    """The table the robot stands on: a 2 m x 2 m slab whose top face is z = 0."""
    return Obstacle("box", (2.0, 2.0, 0.05), (0.0, 0.0, -0.025), (1.0, 0.0, 0.0, 0.0), "table")


def _radial_frame(rng: np.random.Generator, r_min: float, r_max: float) -> _Frame:
    yaw = rng.uniform(-math.pi, math.pi)
    r = rng.uniform(r_min, r_max)
    return _Frame((r * math.cos(yaw), r * math.sin(yaw)), yaw)


def _open_box(f: _Frame, name: str, centre, size) -> list[Obstacle]:
    """Bottom and walls of a box open at the top (a bin or a drawer); centre/size in the frame."""
    cx, cy, cz = centre
    sx, sy, sz = size
    parts = [f.box(f"{name}_bottom", (sx, sy, _T), (cx, cy, cz - sz / 2 + _T / 2))]
    for side, dx in (("near", -1), ("far", 1)):
        parts.append(f.box(f"{name}_{side}", (_T, sy, sz), (cx + dx * (sx - _T) / 2, cy, cz)))
    for side, dy in (("left", -1), ("right", 1)):
        parts.append(f.box(f"{name}_{side}", (sx, _T, sz), (cx, cy + dy * (sy - _T) / 2, cz)))
    return parts


def shelves(rng: np.random.Generator):
    f = _radial_frame(rng, 0.42, 0.55)  # origin at the shelf's front face centre
    width, depth = rng.uniform(0.75, 1.0), rng.uniform(0.3, 0.38)
    levels, columns = int(rng.integers(3, 5)), int(rng.integers(2, 4))
    level_h = rng.uniform(0.22, 0.28)
    z0 = rng.uniform(0.0, 0.12)
    obs, regions = [], []
    height = levels * level_h
    for i in range(levels + 1):
        obs.append(f.box(f"shelf_board{i}", (depth, width, _T), (depth / 2, 0, z0 + i * level_h)))
    for j in range(columns + 1):
        y = -width / 2 + j * width / columns
        obs.append(f.box(f"shelf_side{j}", (depth, _T, height), (depth / 2, y, z0 + height / 2)))
    obs.append(f.box("shelf_back", (_T, width, height), (depth, 0, z0 + height / 2)))
    if z0 > 0.03:
        obs.append(f.box("shelf_plinth", (depth, width, z0 - _T / 2), (depth / 2, 0, (z0 - _T / 2) / 2)))
    cw = width / columns
    for i in range(levels):
        for j in range(columns):
            zc = z0 + (i + 0.5) * level_h
            yc = -width / 2 + (j + 0.5) * cw
            regions.append(f.region(f"cell{i}{j}", (0.05 + depth * 0.2, yc, zc), (0.04, cw / 2 - 0.08, level_h / 2 - 0.07),
                                    approach=_INTO))
    return obs, regions


def tabletop(rng: np.random.Generator):
    obs, placed = [], []
    n = int(rng.integers(15, 21))
    while len(obs) < n:
        r, a = rng.uniform(0.28, 0.72), rng.uniform(-math.pi, math.pi)
        xy = np.array([r * math.cos(a), r * math.sin(a)])
        size = rng.uniform(0.05, 0.14)
        if any(np.linalg.norm(xy - p) < size + s + 0.05 for p, s in placed):
            continue
        h = rng.uniform(0.15, 0.42)
        if rng.random() < 0.5:
            obs.append(_box(f"clutter{len(obs)}", (2 * size, 2 * size * rng.uniform(0.6, 1), h), (*xy, h / 2), rng.uniform(0, math.pi)))
        else:
            obs.append(Obstacle("cylinder", (float(size), float(h), 0.0), (float(xy[0]), float(xy[1]), float(h / 2)), (1.0, 0, 0, 0), f"clutter{len(obs)}"))
        placed.append((xy, size))
    regions = []
    for k in range(10):
        a = rng.uniform(-math.pi, math.pi)
        f = _Frame((0.0, 0.0), a)
        regions.append(f.region(f"low{k}", (rng.uniform(0.35, 0.6), 0, 0.11), (0.08, 0.08, 0.05)))
    return obs, regions


def dresser(rng: np.random.Generator):
    f = _radial_frame(rng, 0.55, 0.65)  # origin at the dresser's front face
    width, depth = rng.uniform(0.6, 0.8), 0.4
    rows, row_h = 3, rng.uniform(0.17, 0.21)
    z0 = 0.04
    height = z0 + rows * row_h
    obs = [f.box("dresser_body", (depth, width, height), (depth / 2, 0, height / 2))]
    regions = []
    half_w = width / 2
    for col in range(2):
        yc = (col - 0.5) * half_w
        open_rows: list[int] = []
        for r in range(rows):  # never two open drawers on top of each other
            if rng.random() < 0.65 and (r - 1) not in open_rows:
                open_rows.append(r)
        for r in open_rows or [0]:
            pull = rng.uniform(0.25, 0.32)
            zc = z0 + (r + 0.5) * row_h
            dh = row_h - 0.04
            name = f"drawer{col}{r}"
            obs += _open_box(f, name, (-pull / 2, yc, zc), (pull, half_w - 0.02, dh))
            regions.append(f.region(name, (-pull / 2, yc, zc), (pull / 2 - 0.09, half_w / 2 - 0.09, dh / 2 - 0.02)))
    obs.append(f.box("dresser_mirror", (0.03, width, 0.35), (depth - 0.05, 0, height + 0.175)))
    return obs, regions


def pillars(rng: np.random.Generator):
    obs, placed = [], []
    n = int(rng.integers(12, 17))
    tries = 0
    while len(obs) < n and tries < 500:
        tries += 1
        r, a = rng.uniform(0.3, 0.75), rng.uniform(-math.pi, math.pi)
        xy = np.array([r * math.cos(a), r * math.sin(a)])
        if any(np.linalg.norm(xy - p) < 0.2 for p in placed):
            continue
        rad, h = rng.uniform(0.025, 0.045), rng.uniform(0.7, 1.1)
        obs.append(Obstacle("cylinder", (float(rad), float(h), 0.0), (float(xy[0]), float(xy[1]), float(h / 2)), (1.0, 0, 0, 0), f"pillar{len(obs)}"))
        placed.append(xy)
    for k in range(int(rng.integers(2, 4))):  # cross bars tying pairs of nearby pillars
        i, j = rng.choice(len(placed), 2, replace=False)
        d = placed[j] - placed[i]
        if np.linalg.norm(d) > 0.45:
            continue
        mid, z = (placed[i] + placed[j]) / 2, rng.uniform(0.3, 0.6)
        obs.append(_box(f"bar{k}", (float(np.linalg.norm(d)), 0.03, 0.03), (*mid, z), math.atan2(d[1], d[0])))
    regions = []
    for k in range(10):
        f = _Frame((0.0, 0.0), rng.uniform(-math.pi, math.pi))
        regions.append(f.region(f"gap{k}", (rng.uniform(0.4, 0.62), 0, rng.uniform(0.25, 0.6)), (0.06, 0.06, 0.08),
                                approach=_INTO))
    return obs, regions


def beams(rng: np.random.Generator):
    obs, regions = [], []
    n = int(rng.integers(3, 6))
    base_yaw = rng.uniform(-math.pi, math.pi)
    for k in range(n):
        a = base_yaw + k * 2 * math.pi / n + rng.uniform(-0.3, 0.3)
        d = rng.uniform(0.38, 0.55)  # beam axis at distance d from the base axis, perpendicular to azimuth a
        f = _Frame((d * math.cos(a), d * math.sin(a)), a)
        z, w = rng.uniform(0.2, 0.34), rng.uniform(0.08, 0.12)
        obs.append(f.box(f"beam{k}", (w, 0.9, 0.05), (0, 0, z)))
        for s in (-1, 1):
            obs.append(f.box(f"beam{k}_post{'lr'[s > 0]}", (0.05, 0.05, z - 0.025), (0, s * 0.42, (z - 0.025) / 2)))
        regions.append(f.region(f"under{k}", (0, rng.uniform(-0.12, 0.12), 0.5 * (z - 0.025) + 0.02), (w / 2 + 0.03, 0.12, max(0.02, 0.5 * (z - 0.025) - 0.09)),
                                approach=_INTO))
        obs.append(f.box(f"block{k}", (0.08, 0.08, 0.12), (0.18, rng.choice([-0.3, 0.3]), 0.06)))
    return obs, regions


def bins(rng: np.random.Generator):
    obs, regions = [], []
    n = int(rng.integers(4, 6))
    base_yaw = rng.uniform(-math.pi, math.pi)
    for k in range(n):
        a = base_yaw + k * 2 * math.pi / n + rng.uniform(-0.15, 0.15)
        f = _Frame((0.0, 0.0), a)
        sx, sy, sz = rng.uniform(0.28, 0.36), rng.uniform(0.28, 0.36), rng.uniform(0.26, 0.34)
        r = rng.uniform(0.45, 0.55)
        obs += _open_box(f, f"bin{k}", (r, 0, sz / 2), (sx, sy, sz))
        # tool0 low in the bin: the arm has to dip over the walls
        regions.append(f.region(f"bin{k}", (r, 0, 0.3 * sz + 0.02), (sx / 2 - 0.1, sy / 2 - 0.1, 0.08 * sz)))
    return obs, regions


def wall(rng: np.random.Generator):
    f = _radial_frame(rng, 0.38, 0.48)  # origin at the wall's near face; local y along the wall
    width, height = 1.4, rng.uniform(0.9, 1.1)
    n = int(rng.integers(2, 4))
    win_w, win_h = rng.uniform(0.3, 0.36), rng.uniform(0.3, 0.36)
    ys = np.linspace(-0.45, 0.45, n) + rng.uniform(-0.05, 0.05, n)
    zs = rng.uniform(0.25, 0.6, n)
    obs, regions = [], []
    edges = [-width / 2] + [e for y in ys for e in (y - win_w / 2, y + win_w / 2)] + [width / 2]
    for k in range(n + 1):  # full-height piers between windows
        y0, y1 = edges[2 * k], edges[2 * k + 1]
        obs.append(f.box(f"wall_pier{k}", (_T * 2, y1 - y0, height), (_T, (y0 + y1) / 2, height / 2)))
    for k, (y, z) in enumerate(zip(ys, zs)):
        lo, hi = z - win_h / 2, z + win_h / 2
        obs.append(f.box(f"wall_sill{k}", (_T * 2, win_w, lo), (_T, y, lo / 2)))
        obs.append(f.box(f"wall_lintel{k}", (_T * 2, win_w, height - hi), (_T, y, (hi + height) / 2)))
        regions.append(f.region(f"window{k}", (2 * _T + 0.08, y, z), (0.05, win_w / 2 - 0.09, win_h / 2 - 0.09),
                                approach=_INTO))
    obs.append(f.box("wall_shelf", (0.3, width, _T), (0.25, 0, rng.uniform(0.1, 0.2))))
    return obs, regions


BUILDERS = {1: shelves, 2: tabletop, 3: dresser, 4: pillars, 5: beams, 6: bins, 7: wall}


def build_scene(env: int, rng: np.random.Generator) -> tuple[tuple[Obstacle, ...], list[Region]]:
    """Obstacles (the table first) and target regions of one randomized scene of family `env`."""
    obs, regions = BUILDERS[env](rng)
    return (table(), *obs), regions
