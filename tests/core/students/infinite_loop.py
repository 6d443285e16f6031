"""intersect never returns: an infinite loop (the rest: correct.py's)."""
from correct import lambert, viewing_ray  # noqa: F401


def intersect(e, d, c, R):
    t = 0.0
    while t >= 0:
        t += 1.0
    return t
