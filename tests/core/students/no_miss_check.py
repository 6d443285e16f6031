"""No check for D < 0: math.sqrt of a negative D raises (the rest: correct.py's)."""
import math

import numpy as np

from correct import lambert, viewing_ray  # noqa: F401


def intersect(e, d, c, R):
    A = np.dot(d, d)
    B = 2 * np.dot(d, e - c)
    C = np.dot(e - c, e - c) - R * R
    t2 = (-B - math.sqrt(B * B - 4 * A * C)) / (2 * A)
    t1 = (-B + math.sqrt(B * B - 4 * A * C)) / (2 * A)
    return t2 if t2 > 0 else t1 if t1 > 0 else None
