"""Hard cases of ray-sphere intersection and their exact hit distances.

The cases are where the textbook quadratic loses its digits (docs/core-accuracy.md, "Ray-sphere roots:
robust against textbook"): a small sphere far away (1e2 .. 1e7 units), a
huge sphere close to the ray origin, and rays grazing a sphere's outline. Each
case's inputs are float64 numbers, so they are exact rationals; the reference
distance is computed from them with fractions and a 60-digit decimal square
root, and the tracer's distance is compared with it.
"""

from dataclasses import dataclass
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np

from ..core.spheres import Shapes, own_shape_distances

DIGITS = 60


@dataclass(frozen=True)
class HardCase:
    group: str
    origin: tuple
    direction: tuple  # unit length in float64 (as the renderer's rays)
    centre: tuple
    radius: float


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def _perpendicular(axis):
    other = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    p = np.cross(axis, other)
    return p / np.linalg.norm(p)


def _aimed(group, origin, centre, radius, offsets):
    """Rays from origin passing the centre at offsets * radius (perpendicular to the gaze)."""
    origin, centre = np.asarray(origin, dtype=np.float64), np.asarray(centre, dtype=np.float64)
    across = _perpendicular(_unit(centre - origin))
    return [
        HardCase(group, tuple(origin), tuple(_unit(centre + b * radius * across - origin)), tuple(centre), float(radius))
        for b in offsets
    ]


def hard_cases():
    """The hard-case set: (group, origin, unit direction, centre, radius)."""
    cases = []
    origin = (0.3, -0.2, 0.1)
    gaze = _unit((0.36, 0.8, -0.48))
    for exponent in range(2, 8):
        distance = 10.0 ** exponent
        centre = np.asarray(origin) + distance * gaze
        cases += _aimed(f"far 1e{exponent}", origin, centre, 1.0, (0.0, 0.3, 0.7, 0.95))
    for radius in (1e4, 1e6):
        for height in (0.5, 2.0):
            centre = (0.1, -0.3, -radius - height)
            for direction in ((0.0, 0.0, -1.0), (0.5, 0.1, -0.866), (0.94, 0.2, -0.29), (0.99, 0.0, -0.1)):
                cases.append(HardCase(f"huge r={radius:g}", origin, tuple(_unit(direction)), centre, radius))
    for distance in (10.0, 1e3):
        centre = np.asarray(origin) + distance * gaze
        # Grazing: 1e-3 inside the outline (still hits; at exactly r it is a coin flip).
        cases += _aimed(f"grazing at {distance:g}", origin, centre, 2.0, (1 - 1e-3, -(1 - 1e-3)))
    return cases


def exact_distance(case):
    """The first hit distance t >= 0 along the (float64-exact) unit direction; None on a miss."""
    o = [Fraction(x) for x in case.origin]
    d = [Fraction(x) for x in case.direction]
    c = [Fraction(x) for x in case.centre]
    R = Fraction(case.radius)
    f = [oi - ci for oi, ci in zip(o, c)]
    a = sum(x * x for x in d)
    b = sum(fi * di for fi, di in zip(f, d))
    c0 = sum(x * x for x in f) - R * R
    disc = b * b - a * c0
    if disc < 0:
        return None
    with localcontext() as ctx:
        ctx.prec = DIGITS
        root = (Decimal(disc.numerator) / Decimal(disc.denominator)).sqrt()
        b_dec = Decimal(b.numerator) / Decimal(b.denominator)
        q = -(b_dec + root.copy_sign(b_dec)) if b != 0 else -root
        a_dec = Decimal(a.numerator) / Decimal(a.denominator)
        c_dec = Decimal(c0.numerator) / Decimal(c0.denominator)
        roots = sorted((c_dec / q, q / a_dec)) if q != 0 else [-root / a_dec, root / a_dec]
        hits = [t for t in roots if t >= 0]
        return float(hits[0]) if hits else None


def case_arrays(cases):
    return (np.array([c.origin for c in cases]), np.array([c.direction for c in cases]),
            np.array([c.centre for c in cases]), np.array([c.radius for c in cases]))


def tracer_distances(cases, method, dtype):
    """The renderer's per-ray hit distance for each case (inf = miss)."""
    origin, direction, centre, radius = case_arrays(cases)
    shapes = Shapes.spheres(centre, radius)
    n = len(cases)
    return own_shape_distances(shapes, np.arange(n), origin, direction, np.zeros(n), np.full(n, np.inf),
                               method, dtype)


def hard_case_errors(method, dtype, cases=None, exact=None):
    """Relative error of the hit distance against the exact one over the hard-case set.

    Returns max and median relative error over the cases both call hits, the
    largest error in units of the sphere's radius (how far off the surface),
    hits reported as misses, misses reported as hits, and the worst group.
    """
    cases = hard_cases() if cases is None else cases
    exact = [exact_distance(c) for c in cases] if exact is None else exact
    ours = tracer_distances(cases, method, dtype)
    relative, in_radii, missed, false_hits, groups = [], [], 0, 0, []
    for case, t_exact, t in zip(cases, exact, ours):
        if t_exact is None:
            false_hits += int(np.isfinite(t))
        elif not np.isfinite(t):
            missed += 1
        else:
            relative.append(abs(t - t_exact) / t_exact)
            in_radii.append(abs(t - t_exact) / case.radius)
            groups.append(case.group)
    relative = np.array(relative)
    worst = groups[int(np.argmax(relative))] if len(relative) else None
    return {
        "cases": len(cases), "hits_exact": sum(t is not None for t in exact),
        "max_rel": float(relative.max()) if len(relative) else float("nan"),
        "median_rel": float(np.median(relative)) if len(relative) else float("nan"),
        "max_err_radius": max(in_radii, default=float("nan")),
        "missed": missed, "false_hits": false_hits, "worst_group": worst,
    }
