"""lambert uses n as given, not normalised (the rest: correct.py's)."""
import numpy as np

from correct import intersect, viewing_ray  # noqa: F401


def lambert(kd, P, n, l):
    return kd * P * max(0.0, np.dot(n, l))
