"""What a generated problem is, and the pieces every kind draws its inputs from."""

import itertools
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

COORDINATE = 20  # points, vectors and centres: integers in [-COORDINATE, COORDINATE]
WINDOW = 10  # l, r, b, t: integers in [-WINDOW, WINDOW]
RADII = (1, 8)
RASTER = (2, 12)
DISTANCES = (1, 4)  # the perspective image plane's d
KD = (Fraction(1, 4), Fraction(1, 2), Fraction(3, 4), Fraction(1))
POWERS = (1, 2)  # the light's P
# Unit vectors with rational components: (a, b, c) / n with a^2 + b^2 + c^2 = n^2.
_QUADRUPLES = ((0, 0, 1), (0, 3, 4), (1, 2, 2), (2, 3, 6), (1, 4, 8), (2, 6, 9), (0, 5, 12))


@dataclass(frozen=True)
class Step:
    """One answer of a problem, by the lecture's name.

    value: a float, a list of 3 floats, or None (there is none: no hit, no frame).
    formula: how the lecture computes it; uses: the names it is computed from
    (the problem's inputs or earlier steps).
    """

    name: str
    value: object
    formula: str
    uses: tuple = ()


@dataclass(frozen=True)
class Exercise:
    """A generated problem: its inputs, statement (Markdown), answers and scene.

    inputs: the given numbers by the lecture's names (ints, Fractions, lists of ints).
    practices: core.practice.Practice objects, one per camera the problem uses (none for a
    frame that does not exist); explanations: explain's own steps for each.
    """

    kind: str
    seed: int
    variant: str
    inputs: dict
    statement: str
    steps: tuple
    practices: tuple = ()
    explanations: tuple = ()
    reason: str = None

    @property
    def name(self):
        return f"{self.kind}-{self.seed}"

    def step(self, name):
        return next(s for s in self.steps if s.name == name)

    def answers(self):
        return {s.name: s.value for s in self.steps}


def rational_unit(rng):
    """A random unit vector with rational components, as (integer vector, its length)."""
    a, b, c = rng.choice(_QUADRUPLES)
    n = math.isqrt(a * a + b * b + c * c)
    vector = [x * rng.choice((-1, 1)) for x in rng.sample((a, b, c), 3)]
    return vector, n


def axis_frame(rng):
    """A random right-handed frame of signed coordinate axes: U, V, W as integer vectors."""
    frames = []
    for order in itertools.permutations(range(3)):
        for signs in itertools.product((-1, 1), repeat=3):
            m = np.zeros((3, 3), dtype=int)
            for row, (axis, sign) in enumerate(zip(order, signs)):
                m[row, axis] = sign
            if round(np.linalg.det(m)) == 1:
                frames.append([list(map(int, row)) for row in m])
    return rng.choice(frames)


def point(rng, low=-COORDINATE, high=COORDINATE):
    return [rng.randint(low, high) for _ in range(3)]


def in_range(vector, limit=COORDINATE):
    return all(-limit <= x <= limit for x in vector)


def window(rng, pixel_sizes=(1, 2)):
    """l, r, nx with (r - l) / nx a pixel size of 1 or 2, within [-WINDOW, WINDOW]."""
    while True:
        size, n = rng.choice(pixel_sizes), rng.randint(*RASTER)
        width = size * n
        if width <= 2 * WINDOW:
            low = rng.randint(max(-WINDOW, -width), min(0, WINDOW - width))
            return low, low + width, n


def pixel_coordinate(low, high, n, i):
    """The lecture's u = l + (r - l)(i + 0.5) / nx, exactly."""
    return Fraction(low) + Fraction(high - low) * (Fraction(i) + Fraction(1, 2)) / n


def num(x):
    """A number as the lecture prints it: 6 significant digits, integers plainly."""
    if x is None:
        return "none"
    if isinstance(x, (list, tuple, np.ndarray)):
        return "[" + ", ".join(num(c) for c in x) + "]"
    if isinstance(x, Fraction) and x.denominator == 1:
        return str(x.numerator)
    x = float(x)
    return "0" if x == 0 else f"{x:.6g}"


def vec(values):
    return [float(x) for x in values]
