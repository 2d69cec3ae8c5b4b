r"""A global first guess for a half: Hybrid A* over the loader's own motion (issue 26).

IPOPT is local: from a guess through an obstacle, or on the wrong side of one, it fails or finds a
poorer plan. This search decides where the cusp goes and finds a path wherever one exists at its
resolution, collision-free by the machine's outline (:mod:`wl_drake.model.outline`).

Motion. Nodes are rear-axle states reached by motion primitives (:mod:`wl_drake.planning.search_motion`):
arcs of ``primitive_length`` forward or reverse whose articulation moves linearly by up to
``max_level_change`` levels of ``articulation_step`` (exact in eq. 1, sampled every ``collision_step``),
and articulations at rest by up to ``rest_level_change`` levels (eq. 1 at v = 0 turns the rear body
about its axle). A node's bin is its cell on the grid ``(xy_resolution, heading_resolution_deg,
articulation level, direction)``; a bin is expanded once. The cost ``g`` is time (s)::

    g = sum of  length / min(v_max, gdot_max length / |delta gamma|)  (* reverse_factor when reversing)
        + |delta gamma| / gdot_max per articulation at rest (+ rest_penalty after driving)
        + cusp_penalty per change of direction

Two trees (:mod:`wl_drake.planning.search_tree`). One grows from the start forward in time, its first
primitive in ``start_direction``; one from the goal backward in time, arriving in ``goal_direction``.
With ``single_direction_trees`` (the default) each drives only its own direction: the half has one cusp,
where the trees join, as the loading cycle's halves (reverse from the pile or the truck, then forward).
They grow in turn, ``batch`` nodes at a time, each best-first on ``g + tree_weight h`` with ``h`` the
pose distance to the other tree's closed nodes::

    h = min over those nodes n of ( |p - p_n| + R_min |phi - phi_n| ) / v_max,   phi = theta + F(gamma)

(R_min the turning radius at gamma_max; ``phi`` is what an articulation at rest keeps, so the trees may
join at different articulations). They join where a closed node of each is within ``join_distance`` in
x_r and y_r and ``join_heading_deg`` in phi: the start tree's path is bent linearly in arc length over its
last ``blend_length`` onto the goal tree's node at the start tree's articulation, the machine articulates
at rest to the goal tree's, and drives the goal tree's path to the goal. The path ends at the goal
exactly; the bend (at most the join tolerance) is the one place it is not exactly eq. (1).

Region. A node is kept only where its rear axle is in a cell 8-connected to the start's over the cells it
may be in (labelled once per half): a rear frame at clearance >= D keeps
its axle at >= D + r from every obstacle, r = min(rear_overhang, width / 2, L_r) the largest disk about the
axle inside the frame, so a cell whose centre is closer than that less its half diagonal is blocked for
every heading and articulation. The grid spans the bounding box of start, goal and obstacles widened by
``region_margin``: the search is finite, and a goal walled off is known before it starts.

Clearance. Every sample of every primitive keeps each frame at signed distance >= D (the site's
``outline_safety_distance``) from every obstacle and the bucket >= D from those it may not enter. A body
point moves at most ``collision_step (1 + r_max kappa_max)`` between samples (r_max the bucket edge's
distance from the rear axle), so between samples the frames keep at least D less that.
"""

from __future__ import annotations

import functools
import math
from dataclasses import astuple, dataclass

import numpy as np

from wl_drake.errors import PlanningError
from wl_drake.model import Rectangle, VehicleParams, checks, signed_distance, wrap_angle
from wl_drake.planning.search_motion import OutlineChecker, articulation_heading, invariant, make_primitives
from wl_drake.planning.search_path import SearchPath, time_profile
from wl_drake.planning.search_tree import Tree


@dataclass(frozen=True)
class SearchSettings:
    """Resolution, motion, costs and limits of the first-guess search (module docstring)."""

    xy_resolution: float = 0.5
    """Cell size of the node bins (m)."""
    heading_resolution_deg: float = 5.0
    """Heading bin width (deg)."""
    articulation_step: float = 0.1
    """Spacing of the articulation levels (rad)."""
    max_level_change: int = 2
    """Levels a primitive may move the articulation by (-)."""
    primitive_length: float = 1.5
    """Arc length of a primitive (m); above the cell's diagonal, so a primitive leaves its cell."""
    collision_step: float = 0.25
    """Arc length between the samples checked for clearance (m)."""
    rest_level_change: int = 4
    """Levels an articulation at rest may move by (-); 0: none. At rest eq. (1) turns the rear body by
    -F(delta gamma) about the rear axle, which is how a loader leaves a pose close to a pile."""
    rest_penalty: float = 2.0
    """Cost of stopping to articulate at rest (s), besides its time |delta gamma| / gdot_max."""
    integration_step: float = 0.05
    """Midpoint substep of the primitives' integration (m)."""
    cusp_penalty: float = 4.0
    """Cost of a change of direction (s): about stopping from and regaining a speed at a_max."""
    reverse_factor: float = 1.0
    """Multiplier of a reversing primitive's time (-)."""
    tree_weight: float = 2.0
    """Weight of each tree's heuristic, the pose distance to the other tree (-); above 1 trades
    optimality for fewer expansions."""
    heuristic_targets: int = 64
    """Most of the other tree's closed nodes the heuristic measures against (an even subsample) (-)."""
    region_margin: float = 10.0
    """The search region: the bounding box of start, goal and obstacles widened by this (m)."""
    join_distance: float = 1.5
    """The trees join where a node of each is within this in x_r and in y_r (m) ... (1.5 since 2026-12-24:
    at 0.75 the quarry's trees met only after the start's had reversed to (4.0, 2.5), and the free-time
    halves from that path were 13.6-13.8 s against the shortest search's 12.4-14.0 s; at 1.5 they reverse
    to (5.6, 4.9), 12.4 s each; the default site's halves are the same.)"""
    join_heading_deg: float = 8.0
    """... and within this in theta + F(gamma) (deg), the heading an articulation at rest keeps."""
    single_direction_trees: bool = True
    """Each tree drives only its own direction (the start's, the goal's): one cusp, where they join."""
    blend_length: float = 3.0
    """Arc length over which the start tree's path is bent onto the goal tree's where they join (m)."""
    batch: int = 16
    """Nodes each tree closes and expands at once (-): the primitives of a batch are placed and checked in
    one vectorised call."""
    max_expansions: int = 20000
    """Nodes expanded before the search gives up (-)."""
    start_direction: int = -1
    """Direction of the first primitive: -1 reverse (both halves leave pile and truck reversing), +1, 0 any."""
    goal_direction: int = 1
    """Direction of the last primitive into the goal: +1 forward (both halves arrive forward), -1."""

    def validate(self) -> None:
        """Raise ValueError naming the first field out of its range."""
        checks.positive(
            self,
            "xy_resolution",
            "heading_resolution_deg",
            "articulation_step",
            "primitive_length",
            "collision_step",
            "integration_step",
        )
        checks.nonnegative(self, "cusp_penalty", "region_margin", "tree_weight")
        checks.nonnegative(self, "blend_length", "join_distance", "join_heading_deg", "rest_penalty")
        checks.integer_in(self, "rest_level_change", 0, 100)
        for name in ("max_level_change", "batch", "heuristic_targets", "max_expansions"):
            checks.integer_in(self, name, 1, 10**7)
        if self.start_direction not in (-1, 0, 1):
            raise ValueError(f"start_direction: must be -1, 0 or 1, got {self.start_direction!r}")
        if self.goal_direction not in (-1, 1):
            raise ValueError(f"goal_direction: must be -1 or 1, got {self.goal_direction!r}")


@functools.lru_cache(maxsize=16)
def _primitives(vehicle_key: tuple, settings: SearchSettings):
    return make_primitives(VehicleParams(*vehicle_key), settings)


class _Region:
    """The cells the rear axle may be in that connect to the start's (module docstring, Region)."""

    def __init__(self, start, goal, p: VehicleParams, obstacles: list[Rectangle], D: float, settings):
        pts = np.vstack([np.asarray(start[:2], float), np.asarray(goal[:2], float)] + [o.corners() for o in obstacles])
        self.res = res = settings.xy_resolution
        self.lo = pts.min(axis=0) - settings.region_margin
        hi = pts.max(axis=0) + settings.region_margin
        self.shape = shape = tuple(int(n) for n in np.ceil((hi - self.lo) / res).astype(int) + 1)
        gx, gy = np.meshgrid(*(self.lo[i] + res * np.arange(shape[i]) for i in range(2)), indexing="ij")
        cells = np.stack([gx, gy], axis=-1)
        radius = min(p.rear_overhang, 0.5 * p.width, p.L_r)
        free = np.ones(shape, bool)
        for o in obstacles:
            free &= signed_distance(cells, o) >= D + radius - res / math.sqrt(2.0)
        # The planner imports this module for its settings; scipy.ndimage's import is ~0.5 s.
        # Deferred: paid only when a search runs.
        from scipy.ndimage import label

        labels, _ = label(free, structure=np.ones((3, 3), int))
        self.inside = labels == labels[self._cell(start)]
        self.connected = bool(self.inside[self._cell(goal)]) and bool(labels[self._cell(start)])

    def _cell(self, q) -> tuple[int, int]:
        return tuple(int(round((q[k] - self.lo[k]) / self.res)) for k in range(2))

    def contains(self, q: np.ndarray) -> np.ndarray:
        """(B,) bool: rear-axle positions q (B, >= 2) in the start's connected cells."""
        i = np.round((q[:, 0] - self.lo[0]) / self.res).astype(int)
        j = np.round((q[:, 1] - self.lo[1]) / self.res).astype(int)
        ok = (i >= 0) & (i < self.shape[0]) & (j >= 0) & (j < self.shape[1])
        ok[ok] = self.inside[i[ok], j[ok]]
        return ok


def search_guess(
    start,
    goal,
    vehicle: VehicleParams,
    obstacles: list[Rectangle],
    *,
    outline_safety_distance: float = 0.5,
    settings: SearchSettings | None = None,
    name: str = "half",
) -> SearchPath:
    """The search's path from ``start`` to ``goal`` (rear-axle states (4,)), reversing first and arriving
    forward by default (module docstring).

    Raises :class:`PlanningError` naming ``name`` when start or goal do not keep the clearance, or when
    no path exists at the search's resolution (the goal walled off, the region or the expansion budget
    exhausted).
    """
    settings = settings or SearchSettings()
    settings.validate()
    p = vehicle
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    D = float(outline_safety_distance)
    checker = OutlineChecker(p, obstacles, D)
    for which, pose in (("start", start), ("goal", goal)):
        if not checker.clear(pose[None])[0]:
            raise PlanningError(f"search {name}: the {which} pose keeps less than {D:g} m from an obstacle")
    prims = _primitives(astuple(p), settings)
    region = _Region(start, goal, p, obstacles, D, settings)
    if not region.connected:
        raise PlanningError(f"search {name}: the goal cannot be reached from the start (walled off at the outline)")
    found = _search(start, goal, p, prims, checker, region, settings)
    if isinstance(found, str):
        raise PlanningError(
            f"search {name}: no path at the search's resolution ({settings.xy_resolution:g} m, "
            f"{settings.heading_resolution_deg:g} deg, D = {D:g} m): {found}"
        )
    states, direction, expansions = found
    t, u, speed = time_profile(states, direction, p)
    cusps = tuple(int(k) for k in np.flatnonzero(direction[1:] != direction[:-1]) + 1)
    return SearchPath(x=states, u=u, t=t, speed=speed, direction=direction, cusps=cusps, expansions=expansions)


def _search(start, goal, p, prims, checker, region: _Region, settings: SearchSettings):
    """The trees grown in turn, each towards the other's closed nodes, until they join: (states (K, 4),
    direction (K - 1,), expansions), or the reason when the budget or a tree runs out."""
    vmax = p.v_max
    radius = p.min_turning_radius()
    tol = np.array([settings.join_distance, settings.join_distance, math.radians(settings.join_heading_deg)])
    targets = {}

    def towards(name):
        def to_go(q, d):
            # Pose distance to the nearest (of a subsample of) the other tree's closed nodes, the heading
            # error at the turning radius; inf outside the region.
            target = targets[name]
            inv = invariant(q, p)
            dist = np.hypot(inv[:, None, 0] - target[None, :, 0], inv[:, None, 1] - target[None, :, 1])
            turn = radius * np.abs(wrap_angle(inv[:, None, 2] - target[None, :, 2]))
            h = (dist + turn).min(axis=1) / vmax
            return np.where(region.contains(q), h, np.inf)

        return to_go

    a = Tree(start, +1, settings.start_direction, prims, checker, towards("a"), settings.tree_weight, p, settings)
    b = Tree(goal, -1, settings.goal_direction, prims, checker, towards("b"), settings.tree_weight, p, settings)

    def refresh(name, other: Tree):
        x = other.closed_invariants() if other.closed_ids else invariant(other.x[0][None], p)
        stride = max(1, len(x) // settings.heuristic_targets)
        targets[name] = x[::stride]

    refresh("a", b)
    refresh("b", a)
    # A tree that runs out of nodes ends the search: its root can only reach the states it closed, which
    # the other tree was steered towards and checked against while both grew.
    while a.expansions + b.expansions < settings.max_expansions and a.heap and b.heap:
        for tree, other, forward, name in ((a, b, True, "b"), (b, a, False, "a")):
            ids = tree.step(settings.batch)
            if not ids:
                continue
            refresh(name, tree)
            # Joins: a closed node of each tree within the join tolerance of each other.
            mine, theirs = invariant(np.array([tree.x[i] for i in ids]), p), other.closed_invariants()
            diff = np.abs(mine[:, None, :] - theirs[None, :, :])
            diff[..., 2] = np.abs(wrap_angle(diff[..., 2]))
            close = np.all(diff <= tol, axis=-1)
            order = np.argsort((diff[..., 0] + diff[..., 1] + radius * diff[..., 2])[close])
            for r, c in np.column_stack(np.nonzero(close))[order]:
                i, j = ids[r], other.closed_ids[c]
                ia, ib = (i, j) if forward else (j, i)
                x, dirs = _join(a, ia, b, ib, p, settings)
                if checker.clear(x[1:]).all():
                    return x, dirs, a.expansions + b.expansions
    for tree, pose in ((a, "start"), (b, "goal")):
        if not tree.heap:
            return (
                f"the {pose} pose's tree ran out after {tree.expansions} nodes (no way to leave it at the resolution)"
            )
    return f"{a.expansions + b.expansions} nodes expanded, the budget"


def _join(a: Tree, ia: int, b: Tree, ib: int, p: VehicleParams, settings) -> tuple[np.ndarray, np.ndarray]:
    """The path start -> node ia of tree a, bent onto the goal tree b's node ib at rest with ia's
    articulation, articulated at rest to ib's, -> goal."""
    xa, da = a.chain(ia)
    xb, db = b.chain(ib)
    xb, db = xb[::-1].copy(), db[::-1]
    # Headings within a bin's width modulo 2 pi: the goal tree's continued from the start tree's.
    xb[:, 2] += 2 * math.pi * round((xa[-1, 2] - xb[0, 2]) / (2 * math.pi))
    ga, gb = xa[-1, 3], xb[0, 3]
    n = max(1, math.ceil(abs(gb - ga) / settings.articulation_step * 2))
    gammas = np.linspace(ga, gb, n + 1)
    phi = xb[0, 2] + articulation_heading(gb, p)
    turn = np.column_stack(
        [np.full(n + 1, xb[0, 0]), np.full(n + 1, xb[0, 1]), phi - articulation_heading(gammas, p), gammas]
    )
    x = np.vstack([_blend(xa, turn[0], settings.blend_length), turn[1:], xb[1:]])
    # The articulation at rest keeps the direction of the piece before it (a cusp is at its end or start).
    dirs = np.concatenate([da, np.full(n, da[-1] if len(da) else db[0]), db]).astype(int)
    return x, dirs


def _blend(x: np.ndarray, target: np.ndarray, length: float) -> np.ndarray:
    """States x with the end error to ``target`` spread linearly in arc length over the last ``length`` (m),
    ending at the target."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(x[:, :2], axis=0).T))])
    weight = np.clip((s - (s[-1] - length)) / max(length, 1e-9), 0.0, 1.0)
    out = x + weight[:, None] * (target - x[-1])[None]
    out[-1] = target
    return out
