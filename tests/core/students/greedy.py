"""lambert asks for 4 GiB, over the grader's memory limit; intersect talks (the rest: correct.py's)."""
import correct
from correct import viewing_ray  # noqa: F401


def intersect(e, d, c, R):
    print("the student talks")
    return correct.intersect(e, d, c, R)


def lambert(kd, P, n, l):
    waste = bytearray(4 << 30)
    return correct.lambert(kd, P, n, l) + len(waste)
