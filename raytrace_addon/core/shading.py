"""Lights, materials and the shading terms (Shirley & Marschner 4.5-4.8).

Lambert (the lecture):       L = kd * P * max(0, n . l)
Ambient (4.5.3):             L += kd * Ia
Blinn-Phong (4.5.2):         L += ks * P * max(0, n . h)^p,  h = unit(v + l)
Shadows (4.7):               P counts only when nothing lies between the point and the light
Ideal mirror (4.8):          L += km * colour(p + s r),      r = d - 2 (d . n) n

P is the light's colour times its intensity, as it arrives at the point: a sun
(parallel light) delivers it unchanged, a point or spot light divides its
intensity by the squared distance.
"""

from dataclasses import dataclass, field

import numpy as np

from . import vectors
from .vectors import dot

POINT = 0
SUN = 1
SPOT = 2
LIGHT_KINDS = {"POINT": POINT, "SUN": SUN, "SPOT": SPOT}


def _rows(values, n, width=3):
    array = np.asarray(values, dtype=np.float64)
    return np.broadcast_to(array, (n, width)).copy() if array.ndim < 2 else array.reshape(n, width)


@dataclass
class Lights:
    """m lights as arrays.

    kind: POINT, SUN or SPOT. position: where point and spot lights are.
    direction: the way a sun or spot light shines (unit). P: colour times
    intensity (rgb); for point and spot lights it is the value at unit distance.
    spot_cos: cosine of a spot's half angle; spot_blend: Blender's blend in [0, 1].
    """

    kind: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))
    position: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    direction: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    P: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    spot_cos: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spot_blend: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self):
        self.kind = np.asarray(self.kind, dtype=np.int8).reshape(-1)
        m = len(self.kind)
        self.position = _rows(self.position, m)
        direction = _rows(self.direction, m)
        norms = np.linalg.norm(direction, axis=1)
        needs_direction = self.kind != POINT
        if (norms[needs_direction] == 0).any():
            raise ValueError("sun and spot lights need a direction")
        self.direction = direction / np.where(norms > 0, norms, 1.0)[:, None]
        self.P = _rows(self.P, m)
        self.spot_cos = np.broadcast_to(np.asarray(self.spot_cos, dtype=np.float64), (m,)).copy()
        self.spot_blend = np.broadcast_to(np.asarray(self.spot_blend, dtype=np.float64), (m,)).copy()

    @classmethod
    def from_list(cls, lights):
        """From dicts: kind ('POINT'|'SUN'|'SPOT'), P, position, direction, spot_cos, spot_blend."""
        if not lights:
            return cls()
        return cls(
            kind=[LIGHT_KINDS[light["kind"]] for light in lights],
            position=[light.get("position", (0.0, 0.0, 0.0)) for light in lights],
            direction=[light.get("direction", (0.0, 0.0, -1.0)) for light in lights],
            P=[light["P"] for light in lights],
            spot_cos=[light.get("spot_cos", -1.0) for light in lights],
            spot_blend=[light.get("spot_blend", 0.0) for light in lights],
        )

    def __len__(self):
        return len(self.kind)


@dataclass
class Materials:
    """Per-object surface: kd diffuse, ks specular, p Phong exponent, km mirror."""

    kd: np.ndarray
    ks: np.ndarray = None
    p: np.ndarray = None
    km: np.ndarray = None

    def __post_init__(self):
        self.kd = np.asarray(self.kd, dtype=np.float64).reshape(-1, 3)
        n = len(self.kd)
        self.ks = np.zeros((n, 3)) if self.ks is None else _rows(self.ks, n)
        self.p = np.full(n, 32.0) if self.p is None else np.broadcast_to(np.asarray(self.p, dtype=np.float64), (n,)).copy()
        self.km = np.zeros((n, 3)) if self.km is None else _rows(self.km, n)

    @classmethod
    def uniform(cls, n, kd=(0.8, 0.8, 0.8)):
        return cls(np.broadcast_to(np.asarray(kd, dtype=np.float64), (n, 3)))

    @property
    def has_specular(self):
        return bool((self.ks > 0).any())

    @property
    def has_mirror(self):
        return bool((self.km > 0).any())


def light_directions(lights, index, points):
    """Unit direction l from each point towards light `index`, and its distance.

    The distance is inf for a sun.
    """
    if lights.kind[index] == SUN:
        l = np.broadcast_to(-lights.direction[index], points.shape)
        return l, np.full(len(points), np.inf)
    to_light = lights.position[index] - points
    distance = vectors.norm(to_light)
    with np.errstate(invalid="ignore", divide="ignore"):
        l = to_light / distance[:, None]
    return l, distance


def light_P(lights, index, l, distance):
    """P arriving from light `index` along -l, per point: (n, 3).

    Inverse-square falloff for point and spot lights; a spot's cone and blend
    as Blender draws them: smoothstep over the outer (1 - cos) * blend.
    """
    P = lights.P[index]
    if lights.kind[index] == SUN:
        return np.broadcast_to(P, (len(l), 3))
    with np.errstate(divide="ignore"):
        falloff = 1.0 / (distance * distance)
    if lights.kind[index] == SPOT:
        cos_angle = -dot(l, lights.direction[index])
        cos_half = lights.spot_cos[index]
        smooth = (1.0 - cos_half) * lights.spot_blend[index]
        x = cos_angle - cos_half
        if smooth > 0:
            s = np.clip(x / smooth, 0.0, 1.0)
            mask = s * s * (3.0 - 2.0 * s)
        else:
            mask = (x > 0).astype(np.float64)
        falloff = falloff * mask
    return falloff[:, None] * P


def lambert(kd, P, n_dot_l):
    """The lecture's L = kd * P * max(0, n . l)."""
    return kd * P * np.maximum(0.0, n_dot_l)[:, None]


def blinn_phong(ks, p, P, normal, l, view):
    """ks * P * max(0, n . h)^p with h the half vector of view and l."""
    h = view + l
    h /= vectors.norm(h)[:, None]
    n_dot_h = np.maximum(0.0, dot(normal, h))
    return ks * P * (n_dot_h ** p)[:, None]


def mirror_direction(d, n):
    """r = d - 2 (d . n) n."""
    return d - 2.0 * dot(d, n)[:, None] * n
