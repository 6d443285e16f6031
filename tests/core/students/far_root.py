"""Returns the far root t1 where the near root t2 is the hit (the rest: correct.py's)."""
import math

from correct import lambert, quadratic, viewing_ray  # noqa: F401


def intersect(e, d, c, R):
    A, B, D = quadratic(e, d, c, R)
    if D < 0:
        return None
    t = (-B + math.sqrt(D)) / (2 * A)
    return t if t > 0 else None
