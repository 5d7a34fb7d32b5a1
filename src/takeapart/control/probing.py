"""Pure functions of the explorer's probing (method.md §4): the probe directions, the clustering of their
outcomes into admissible directions, the spatial filter of the tangent, and a direction's name.

No robot here: each takes arrays in the explorer's scaled coordinates (a unit means a detectable motion
in every searched DOF; :mod:`takeapart.control.explorer`) and returns arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

__all__ = [
    "MIN_PROBES_3D",
    "angle_between",
    "cluster_directions",
    "describe_direction",
    "ends_on",
    "filter_tangent",
    "probe_directions",
]

FloatArray = NDArray[np.float64]


def filter_tangent(tangent: FloatArray, increment: FloatArray, gain: float) -> FloatArray:
    """The spatial filter of Eqs. 5 and 8: ``t ← normalize(t + λ (I − t tᵀ) Δs)``.

    ``tangent`` and ``increment`` are (k,) in scaled coordinates; ``gain`` λ per scaled unit. The
    projection keeps the filter from changing the norm; it turns t towards the motion.

    Unlike the frames of a recorded path (:mod:`takeapart.primitives.frames`), this filter is not
    re-initialised when the motion reverses (method.md §3): here t is the direction the explorer drives
    along, and an increment against it is the part bouncing off a wall or jittering at a stop (about
    1 % of the steps of a bulb run), which must not turn the follow around; a stop ends the follow.
    """
    along = float(tangent @ increment)
    t = tangent + gain * (increment - along * tangent)
    n = math.sqrt(float(t @ t))
    return t / n if n > 0.0 else tangent


MIN_PROBES_3D = 14
"""Fewest probes of a 3-DOF search: with 14 Fibonacci points every direction is within 42° of one."""


def probe_directions(k: int, count: int, rng: np.random.Generator) -> FloatArray:
    """Unit vectors to probe in a k-dimensional subspace (method.md §4: random offset, uniform spacing).

    k = 1: ±1. k = 2: ``count`` angles 2πi/count + a random offset. k = 3: ``max(count, 14)`` points
    of a Fibonacci sphere turned by a random rotation (with fewer, some directions lie more than the 45°
    a probe counts in from every probe: 55° with 8, 45° with 12, 42° with 14). k ≥ 4: ± the axes of a
    random rotation (a cross-polytope: the 2k best-spread directions, spanning the space), then, while
    fewer than ``count``, the direction farthest from every probe so far among a seeded set of
    candidates and its opposite; so ``max(count, 2k)`` probes.
    """
    if k == 1:
        return np.array([[1.0], [-1.0]])
    if k == 2:
        a = rng.uniform(0.0, 2.0 * math.pi) + 2.0 * math.pi * np.arange(count) / count
        return np.column_stack([np.cos(a), np.sin(a)])
    if k == 3:
        count = max(count, MIN_PROBES_3D)
        i = np.arange(count) + 0.5
        z = 1.0 - 2.0 * i / count
        phi = math.pi * (1.0 + math.sqrt(5.0)) * i
        rad = np.sqrt(1.0 - z * z)
        pts = np.column_stack([rad * np.cos(phi), rad * np.sin(phi), z])
        q, _ = np.linalg.qr(rng.normal(size=(k, k)))
        out: FloatArray = pts @ q.T
        return out
    q, _ = np.linalg.qr(rng.normal(size=(k, k)))
    probes = np.vstack([q.T, -q.T])
    if count > 2 * k:
        candidates = rng.normal(size=(256 * k, k))
        candidates /= np.linalg.norm(candidates, axis=1, keepdims=True)
        nearest = np.max(candidates @ probes.T, axis=1)  # cosine to the nearest probe
        extra: list[FloatArray] = []
        while len(extra) < count - 2 * k:  # in opposite pairs, as the axes are
            best = candidates[int(np.argmin(nearest))]
            for u in (best, -best)[: count - 2 * k - len(extra)]:
                extra.append(u)
                nearest = np.maximum(nearest, candidates @ u)
        probes = np.vstack([probes, extra])
    return probes


def cluster_directions(
    displacements: Sequence[FloatArray],
    pushes: Sequence[FloatArray],
    angle_deg: float,
    separation_deg: float,
) -> list[FloatArray]:
    """Distinct admissible directions from the successful probes (displacement d and push u each).

    Unit displacements closer than ``angle_deg`` form a group; a group closer than ``separation_deg``
    to a better-supported one is dropped (a diagonal probe at a junction moves the part partly along
    both ways and must not become a way of its own). A group's direction is its mean; groups are ranked
    by support, then by their straightest probe (d most parallel to u: the push went through unbent).
    """
    cos_max = math.cos(math.radians(angle_deg))
    groups: list[list[tuple[FloatArray, float]]] = []
    for d, u in zip(displacements, pushes, strict=True):
        unit = d / np.linalg.norm(d)
        straight = float(unit @ u)
        for g in groups:
            mean = np.sum([m for m, _ in g], axis=0)
            if float(unit @ mean) / float(np.linalg.norm(mean)) >= cos_max:
                g.append((unit, straight))
                break
        else:
            groups.append([(unit, straight)])

    def support(g: list[tuple[FloatArray, float]]) -> tuple[int, float]:
        return len(g), max(st for _, st in g)

    cos_sep = math.cos(math.radians(separation_deg))
    out: list[FloatArray] = []
    for g in sorted(groups, key=support, reverse=True):
        mean = np.sum([m for m, _ in g], axis=0)
        mean = mean / np.linalg.norm(mean)
        if all(float(mean @ kept) < cos_sep for kept in out):
            out.append(mean)
    return out


def describe_direction(direction: npt.ArrayLike, search: Sequence[str]) -> str:
    """A short human name: the dominant DOF with its sign (``"+rz"``), or the components."""
    d = np.asarray(direction, dtype=np.float64)
    i = int(np.argmax(np.abs(d)))
    if abs(d[i]) > 0.9:
        return f"{'+' if d[i] > 0 else '-'}{search[i]}"
    return "(" + ", ".join(f"{v:+.2f}{a}" for v, a in zip(d.tolist(), search, strict=True)) + ")"


def ends_on(point: FloatArray, path: FloatArray, tolerance: float) -> bool:
    """Whether ``point`` lies within ``tolerance`` of the polyline ``path`` (rows are its vertices)."""
    a, b = path[:-1], path[1:]
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    w = np.clip(np.einsum("ij,ij->i", point - a, ab) / np.maximum(length2, 1e-12), 0.0, 1.0)
    closest = a + w[:, None] * ab
    gap = closest - point
    return bool(np.min(np.einsum("ij,ij->i", gap, gap)) <= tolerance * tolerance)


def angle_between(a: Sequence[float], b: Sequence[float]) -> float:
    u, v = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    c = float(u @ v) / float(np.linalg.norm(u) * np.linalg.norm(v))
    return math.degrees(math.acos(min(1.0, max(-1.0, c))))
