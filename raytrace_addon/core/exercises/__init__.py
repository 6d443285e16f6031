"""New problems in the lecture's format, their answers checked, and a student's code graded.

`generate(kind, seed)` makes one problem of a kind from a seed with Python's
`random` (numpy's streams differ between the numpy versions we support), so a
seed gives the same problem on every machine. The kinds are the lecture's
practice problems:

    frame       the camera frame u, v, w from a viewpoint, a point looked at and an up vector
    plane       the image plane's area, a pixel's u, v and ray origin, and whether its ray meets a sphere
    sphere      a ray's intersection with a sphere (A, B, C, D, t1, t2, p, n) and its Lambert shading L
    projection  one pixel's orthographic and perspective rays and where each first meets a sphere

Inputs a student can work by hand: points, vectors and centres are integers in
[-20, 20]; radii R in 1..8; window bounds l, r, b, t integers in [-10, 10]; rasters
nx, ny in 2..12 with pixels 1 or 2 wide and high (so u and v end in .5 or .0); the
image-plane distance d in 1..4; kd in {0.25, 0.5, 0.75, 1}, P in {1, 2}, and l a
unit vector with rational components ([2, 3, 6] / 7 and the like). Some seeds are
degenerate on purpose (seed % len(VARIANTS[kind]) picks the variant): a miss
(D < 0), a tangent ray (D = 0), the eye inside the sphere, a sphere behind the eye,
an up vector parallel to the view direction (no frame). Every answer comes from
the product's own code (look_at, explain) and exact.check_exercise verifies it
independently in exact fractions.
"""

from ..errors import SettingError
from .kinds import GENERATORS
from .problem import Exercise, Step

KINDS = ("frame", "plane", "sphere", "projection")

# What each seed of a kind is, in turn: seed % len picks one (the first 10 seeds meet every one).
VARIANTS = {
    "frame": ("general", "general", "parallel", "general", "general"),
    "plane": ("hit", "miss", "hit", "tangent", "hit"),
    "sphere": ("hit", "miss", "hit", "tangent", "hit", "inside", "hit", "behind"),
    "projection": ("hit", "inside", "hit", "miss", "hit"),
}
DEGENERATE = {"parallel", "miss", "tangent", "inside", "behind"}


def generate(kind, seed):
    """The problem `kind` of `seed` (an int >= 0), an Exercise."""
    if kind not in KINDS:
        raise SettingError(f"unknown kind of exercise {kind!r}; choose from {', '.join(KINDS)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SettingError(f"the seed must be a whole number >= 0, got {seed!r}")
    variants = VARIANTS[kind]
    return GENERATORS[kind](seed, variants[seed % len(variants)])


__all__ = ["DEGENERATE", "Exercise", "KINDS", "Step", "VARIANTS", "generate"]
