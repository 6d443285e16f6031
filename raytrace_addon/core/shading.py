"""Lights, materials and the shading terms (Shirley & Marschner 4.5-4.8).

Lambert (the lecture):       L = kd * P * max(0, n . l)
Ambient (4.5.3):             L += kd * Ia
Blinn-Phong (4.5.2):         L += ks * P * max(0, n . h)^p,  h = unit(v + l)
Shadows (4.7):               P counts only when nothing lies between the point and the light
Soft shadows:                each sample sees one point of a light with an extent (sample_light)
Ideal mirror (4.8):          L += km * colour(p + s r),      r = d - 2 (d . n) n
Glass (4.8, Whitted):        L += w (F kr colour(r) + (1 - F) kt colour(t)),  t by Snell, F by Fresnel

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
AREA = 3
LIGHT_KINDS = {"POINT": POINT, "SUN": SUN, "SPOT": SPOT, "AREA": AREA}


def _values(values, n, dtype=np.float64):
    return np.broadcast_to(np.asarray(values, dtype=dtype), (n,)).copy()


def _rows(values, n, width=3):
    array = np.asarray(values, dtype=np.float64)
    return np.broadcast_to(array, (n, width)).copy() if array.ndim < 2 else array.reshape(n, width)


@dataclass
class Lights:
    """m lights as arrays.

    kind: POINT, SUN, SPOT or AREA. position: where point, spot and area lights
    are (an area light's centre). direction: the way a sun, spot or area light
    shines (unit; an area light's normal). P: colour times intensity (rgb); for
    point, spot and area lights it is the value at unit distance (an area
    light's along its normal). spot_cos: cosine of a spot's half angle;
    spot_blend: Blender's blend in [0, 1]; spot_axis_cosine: the spot also dims by
    the cosine of the angle from its axis (Cycles before 4.0).

    Extent, for soft shadows: radius of a point or spot light (a sphere light, or
    with lamp_disk a disk of that radius facing each point it lights);
    angle, a sun's angular diameter (radians); axis_u, axis_v, an area light's
    half sides (or semi-axes) as vectors in its plane, ellipse whether it is a
    disk or ellipse rather than a square or rectangle. casts_shadow: the
    light's own shadow switch.
    """

    kind: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))
    position: np.ndarray = None
    direction: np.ndarray = None
    P: np.ndarray = None
    spot_cos: np.ndarray = None
    spot_blend: np.ndarray = None
    spot_axis_cosine: np.ndarray = None
    radius: np.ndarray = None
    lamp_disk: np.ndarray = None
    angle: np.ndarray = None
    axis_u: np.ndarray = None
    axis_v: np.ndarray = None
    ellipse: np.ndarray = None
    casts_shadow: np.ndarray = None

    def __post_init__(self):
        self.kind = np.asarray(self.kind, dtype=np.int8).reshape(-1)
        m = len(self.kind)
        self.position = _rows(0.0 if self.position is None else self.position, m)
        direction = _rows(0.0 if self.direction is None else self.direction, m)
        norms = np.linalg.norm(direction, axis=1)
        needs_direction = self.kind != POINT
        if (norms[needs_direction] == 0).any():
            raise ValueError("sun, spot and area lights need a direction")
        self.direction = direction / np.where(norms > 0, norms, 1.0)[:, None]
        self.P = _rows(0.0 if self.P is None else self.P, m)
        self.spot_cos = _values(-1.0 if self.spot_cos is None else self.spot_cos, m)
        self.spot_blend = _values(0.0 if self.spot_blend is None else self.spot_blend, m)
        self.spot_axis_cosine = _values(False if self.spot_axis_cosine is None else self.spot_axis_cosine, m, bool)
        self.radius = _values(0.0 if self.radius is None else self.radius, m)
        self.lamp_disk = _values(False if self.lamp_disk is None else self.lamp_disk, m, bool)
        self.angle = _values(0.0 if self.angle is None else self.angle, m)
        self.axis_u = _rows(0.0 if self.axis_u is None else self.axis_u, m)
        self.axis_v = _rows(0.0 if self.axis_v is None else self.axis_v, m)
        self.ellipse = _values(False if self.ellipse is None else self.ellipse, m, bool)
        self.casts_shadow = _values(True if self.casts_shadow is None else self.casts_shadow, m, bool)
        if (self.radius < 0).any() or (self.angle < 0).any() or (self.angle > np.pi).any():
            raise ValueError("a light's radius must be >= 0 and a sun's angle in [0, pi]")

    @classmethod
    def from_list(cls, lights):
        """From dicts: kind ('POINT'|'SUN'|'SPOT'|'AREA'), P, position, direction, spot_cos,
        spot_blend, spot_axis_cosine, radius, lamp_disk, angle, axis_u, axis_v, ellipse, casts_shadow."""
        if not lights:
            return cls()
        return cls(
            kind=[LIGHT_KINDS[light["kind"]] for light in lights],
            position=[light.get("position", (0.0, 0.0, 0.0)) for light in lights],
            direction=[light.get("direction", (0.0, 0.0, -1.0)) for light in lights],
            P=[light["P"] for light in lights],
            spot_cos=[light.get("spot_cos", -1.0) for light in lights],
            spot_blend=[light.get("spot_blend", 0.0) for light in lights],
            spot_axis_cosine=[light.get("spot_axis_cosine", False) for light in lights],
            radius=[light.get("radius", 0.0) for light in lights],
            lamp_disk=[light.get("lamp_disk", False) for light in lights],
            angle=[light.get("angle", 0.0) for light in lights],
            axis_u=[light.get("axis_u", (0.0, 0.0, 0.0)) for light in lights],
            axis_v=[light.get("axis_v", (0.0, 0.0, 0.0)) for light in lights],
            ellipse=[light.get("ellipse", False) for light in lights],
            casts_shadow=[light.get("casts_shadow", True) for light in lights],
        )

    def __len__(self):
        return len(self.kind)

    def is_soft(self, index):
        """Whether light `index` has an extent (soft shadows when sampled)."""
        kind = self.kind[index]
        if kind == AREA:
            return bool(self.axis_u[index].any() or self.axis_v[index].any())
        if kind == SUN:
            return bool(self.angle[index] > 0)
        return bool(self.radius[index] > 0)

    def extent(self, index):
        """Radius of a ball about the light's position holding every point it is sampled at."""
        if self.kind[index] == AREA:
            return float(np.linalg.norm(self.axis_u[index]) + np.linalg.norm(self.axis_v[index]))
        return float(self.radius[index])


@dataclass
class Materials:
    """Per-object surface: kd diffuse, ks specular, p Phong exponent, km mirror.

    Glass (a dielectric of index ior): a fraction `transmission` of the surface
    is a smooth interface that reflects F and refracts 1 - F of the light
    (Fresnel), the reflected part tinted by kr, the refracted part by kt. The
    opaque terms kd, ks, km cover the rest (the scene reader scales them).
    """

    kd: np.ndarray
    ks: np.ndarray = None
    p: np.ndarray = None
    km: np.ndarray = None
    transmission: np.ndarray = None
    ior: np.ndarray = None
    kt: np.ndarray = None
    kr: np.ndarray = None

    def __post_init__(self):
        self.kd = np.asarray(self.kd, dtype=np.float64).reshape(-1, 3)
        n = len(self.kd)
        self.ks = np.zeros((n, 3)) if self.ks is None else _rows(self.ks, n)
        self.p = np.full(n, 32.0) if self.p is None else _values(self.p, n)
        self.km = np.zeros((n, 3)) if self.km is None else _rows(self.km, n)
        self.transmission = np.zeros(n) if self.transmission is None else _values(self.transmission, n)
        self.ior = np.full(n, 1.5) if self.ior is None else _values(self.ior, n)
        self.kt = np.ones((n, 3)) if self.kt is None else _rows(self.kt, n)
        self.kr = np.ones((n, 3)) if self.kr is None else _rows(self.kr, n)
        if ((self.transmission < 0) | (self.transmission > 1)).any():
            raise ValueError("transmission must be in [0, 1]")
        if not (self.ior > 0).all():
            raise ValueError("an index of refraction must be positive")

    @classmethod
    def uniform(cls, n, kd=(0.8, 0.8, 0.8)):
        return cls(np.broadcast_to(np.asarray(kd, dtype=np.float64), (n, 3)))

    @property
    def has_specular(self):
        return bool((self.ks > 0).any())

    @property
    def has_mirror(self):
        return bool((self.km > 0).any())

    @property
    def has_glass(self):
        return bool((self.transmission > 0).any())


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
        if lights.spot_axis_cosine[index]:
            mask = mask * np.maximum(0.0, cos_angle)
        falloff = falloff * mask
    elif lights.kind[index] == AREA:
        # An area light radiates W cos(theta) / pi per steradian, theta from its normal.
        falloff = falloff * np.maximum(0.0, -dot(l, lights.direction[index]))
    with np.errstate(invalid="ignore"):  # inf * 0 at a point on the light: nan, where it is not lit
        return np.multiply(falloff[:, None], P, out=vectors.empty(len(falloff)))


def concentric_disk(uv):
    """Shirley & Chiu's map of the unit square onto the unit disk: (n, 2) -> x, y.

    Equal areas go to equal areas, so strata of the square are strata of the
    disk, and the square's centre (0.5, 0.5) goes to the disk's centre.
    """
    a = 2.0 * uv[:, 0] - 1.0
    b = 2.0 * uv[:, 1] - 1.0
    wide = np.abs(a) > np.abs(b)
    r = np.where(wide, a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.where(wide, 0.25 * np.pi * b / a, 0.5 * np.pi - 0.25 * np.pi * a / b)
    phi = np.where(r == 0.0, 0.0, phi)
    return r * np.cos(phi), r * np.sin(phi)


def _cone_directions(axis, cos_half, uv):
    """Directions uniform in solid angle within cos_half of each unit axis: the disk's strata kept.

    A disk point at radius rho goes to cos(theta) = 1 - rho^2 (1 - cos_half)
    (equal areas to equal solid angles); the disk's centre to the axis.
    """
    x, y = concentric_disk(uv)
    rho2 = x * x + y * y
    one_minus_cos = rho2 * (1.0 - cos_half)
    cos_theta = 1.0 - one_minus_cos
    sin_theta = np.sqrt(np.maximum(0.0, one_minus_cos * (1.0 + cos_theta)))
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(rho2 > 0, sin_theta / np.sqrt(rho2), 0.0)
    a, b = _across(axis)
    return cos_theta[:, None] * axis + (scale * x)[:, None] * a + (scale * y)[:, None] * b, cos_theta


def _across(w):
    """Two unit vectors a, b across each unit vector w (rows), with a, b, w orthonormal."""
    w = np.broadcast_to(w, np.broadcast_shapes(np.shape(w), (1, 3)))
    helper = np.zeros(w.shape)
    use_x = np.abs(w[:, 0]) < 0.9
    helper[use_x, 0] = 1.0
    helper[~use_x, 1] = 1.0
    a = np.cross(w, helper)
    a /= vectors.norm(a)[:, None]
    return a, np.cross(w, a)


def sample_light(lights, index, points, uv):
    """l, distance and P of light `index` at one sampled point of the light per shading point.

    uv (n, 2) in [0, 1)^2 picks the point: on an area light's rectangle (or, by
    concentric_disk, its ellipse), in a sun's cone of directions, in the cone
    a sphere light (a point or spot light with a radius, Blender 4.x's model)
    subtends. Averaged over uv, P max(0, n.l) is the light's irradiance over pi:

    - area light: P0 cos(theta_light) / distance^2 from the sampled point;
    - sun of angular diameter 2 a: P0 * 2 / (1 + cos a) along each direction
      (the mean of cos over the cone is (1 + cos a) / 2), so a surface facing
      the sun still gets P0;
    - sphere light of radius R at distance D: directions uniform in the cone of
      half angle a = asin(R / D); its radiance W / (4 pi^2 R^2) times the cone's
      solid angle 2 pi (1 - cos a) over pi is P0 / D^2 * 2 / (1 + cos a). A
      point inside the sphere is lit as by a point light at its centre.
    - lamp_disk (Cycles 3.x, and 4.1+ with Soft Falloff): a disk of radius R at the
      light's centre facing the point, by area: P0 cos(theta_disk) / d^2 from the
      sampled point of it (on its axis, P0 / (D^2 + R^2) in all).

    uv = (0.5, 0.5) is the light's centre (and a sun's or sphere's axis).
    """
    kind = lights.kind[index]
    uv = np.asarray(uv, dtype=np.float64)
    if kind == AREA:
        return _sample_area(lights, index, points, uv)
    if kind == SUN:
        return _sample_sun(lights, index, points, uv)
    centre_l, centre_distance = light_directions(lights, index, points)
    P = light_P(lights, index, centre_l, centre_distance)
    if lights.lamp_disk[index]:
        return _sample_lamp_disk(lights, index, uv, centre_l, centre_distance, P)
    return _sample_sphere_light(lights, index, uv, centre_l, centre_distance, P)


def _sample_area(lights, index, points, uv):
    """sample_light of an area light: a point of its rectangle (or ellipse), P0 cos(theta_light) / distance^2."""
    if lights.ellipse[index]:
        x, y = concentric_disk(uv)
    else:
        x, y = 2.0 * uv[:, 0] - 1.0, 2.0 * uv[:, 1] - 1.0
    target = lights.position[index] + x[:, None] * lights.axis_u[index] + y[:, None] * lights.axis_v[index]
    to_light = target - points
    distance = vectors.norm(to_light)
    with np.errstate(invalid="ignore", divide="ignore"):
        l = to_light / distance[:, None]
    return l, distance, light_P(lights, index, l, distance)


def _sample_sun(lights, index, points, uv):
    """sample_light of a sun: a direction in its cone, P0 * 2 / (1 + cos a)."""
    half = 0.5 * lights.angle[index]
    axis = -lights.direction[index]
    cos_half = np.cos(half)
    l, _ = _cone_directions(np.broadcast_to(axis, points.shape), cos_half, uv)
    P = np.broadcast_to(lights.P[index] * (2.0 / (1.0 + cos_half)), (len(points), 3))
    return l, np.full(len(points), np.inf), P


def _sample_lamp_disk(lights, index, uv, centre_l, centre_distance, P):
    """sample_light of a lamp as Cycles 3.x sees it: a disk of radius R at the centre, facing the
    point, sampled by area: P0 cos_light / d^2."""
    R = lights.radius[index]
    x, y = concentric_disk(uv)
    a, b = _across(centre_l)
    to_light = (centre_l * centre_distance[:, None] + R * (x[:, None] * a + y[:, None] * b))
    distance = vectors.norm(to_light)
    l = to_light / distance[:, None]
    ratio = centre_distance / distance
    factor = ratio * ratio * dot(l, centre_l)
    if lights.kind[index] == SPOT and lights.spot_axis_cosine[index]:
        # Cycles 3.x takes the spot's axis cosine along the sampled ray, not the centre's.
        with np.errstate(invalid="ignore", divide="ignore"):
            factor = factor * np.maximum(0.0, dot(l, lights.direction[index]) / dot(centre_l, lights.direction[index]))
    return l, distance, P * factor[:, None]


def _sample_sphere_light(lights, index, uv, centre_l, centre_distance, P):
    """sample_light of a sphere light: a direction in the cone it subtends, P0 / D^2 * 2 / (1 + cos a)."""
    R = lights.radius[index]
    outside = centre_distance > R
    sin_half = np.where(outside, R / np.where(outside, centre_distance, 1.0), 0.0)
    cos_half = np.sqrt(1.0 - sin_half * sin_half)
    l, cos_theta = _cone_directions(centre_l, cos_half, uv)
    l[~outside] = centre_l[~outside]
    # Along l, the near side of the light's sphere: D cos - sqrt(R^2 - D^2 sin^2).
    along = centre_distance * cos_theta
    across2 = np.maximum(0.0, centre_distance * centre_distance - along * along)
    distance = np.where(outside, along - np.sqrt(np.maximum(0.0, R * R - across2)), centre_distance)
    return l, distance, P * (2.0 / (1.0 + cos_half))[:, None]


def lambert(kd, P, n_dot_l):
    """The lecture's L = kd * P * max(0, n . l)."""
    L = np.multiply(kd, P, out=vectors.empty(len(n_dot_l)))
    L *= np.maximum(0.0, n_dot_l)[:, None]
    return L


def blinn_phong(ks, p, P, normal, l, view):
    """ks * P * max(0, n . h)^p with h the half vector of view and l."""
    h = view + l
    h /= vectors.norm(h)[:, None]
    n_dot_h = np.maximum(0.0, dot(normal, h))
    return ks * P * (n_dot_h ** p)[:, None]


def mirror_direction(d, n):
    """r = d - 2 (d . n) n."""
    return d - 2.0 * dot(d, n)[:, None] * n


# --- dielectrics: refraction (4.8 and FCG 13.1) --------------------------------


def refraction(d, n, eta):
    """Snell's refracted direction and the exact Fresnel reflectance at a dielectric interface.

    d: (m, 3) unit ray directions; n: (m, 3) unit normals on the ray's side
    (d . n <= 0); eta: (m,) the relative index n_t / n_i (the glass's IOR on the
    way in, 1 / IOR on the way out). With cos_i = -d . n, Snell gives
    sin_t = sin_i / eta and

        t = (d + cos_i n) / eta - cos_t n

    (a unit vector). F is the unpolarised Fresnel reflectance, the mean of
    r_s^2 and r_p^2 (not Schlick's approximation, which is not 0 at eta = 1):

        r_s = (cos_i - eta cos_t) / (cos_i + eta cos_t)
        r_p = (eta cos_i - cos_t) / (eta cos_i + cos_t)

    Beyond the critical angle (sin_i >= eta) the light is totally reflected:
    F = 1 and t is nan. Returns (t, F).
    """
    cos_i = np.clip(-dot(d, n), 0.0, 1.0)
    # eta^2 cos_t^2 = eta^2 - 1 + cos_i^2: at eta = 1 exactly cos_i^2, so cos_t = cos_i and F = 0.
    eta_cos_t2 = (eta * eta - 1.0) + cos_i * cos_i
    total = eta_cos_t2 <= 0.0
    cos_t = np.sqrt(np.maximum(0.0, eta_cos_t2)) / eta
    with np.errstate(invalid="ignore", divide="ignore"):
        r_s = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
        r_p = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    F = np.where(total, 1.0, 0.5 * (r_s * r_s + r_p * r_p))
    F = np.where(np.isnan(F), 1.0, F)  # cos_i = cos_t = 0: grazing, all reflected
    t = (d + cos_i[:, None] * n) / eta[:, None] - cos_t[:, None] * n
    t[total] = np.nan
    return t, F


def normal_incidence_reflectance(ior):
    """((n - 1) / (n + 1))^2: what refraction() gives at cos_i = 1."""
    return ((ior - 1.0) / (ior + 1.0)) ** 2


# --- where each sample looks at a light ---------------------------------------


def _mix(x):
    """A 64-bit integer hash (splitmix64's finaliser), elementwise on uint64."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def _unit_interval(x):
    """[0, 1) from the top 53 bits of a hash."""
    return (x >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


def light_strata(i, j, s, k):
    """(n, 2) points of [0, 1)^2 where sample s of pixel (i, j), of k x k, sees an extended light.

    A pixel's k^2 samples take the light's k x k strata once each: sample s
    gets stratum (s + shift) mod k^2, the shift a hash of the pixel, and a
    point inside it jittered by a hash of (i, j, s), so neighbouring pixels see
    different points and a penumbra turns to fine noise rather than k^2 bands.
    Deterministic: the same pixel gets the same points whatever the tiles.
    """
    with np.errstate(over="ignore"):
        i, j, s = (np.asarray(x).astype(np.uint64) for x in (i, j, s))
        pixel = _mix(i * np.uint64(0x9E3779B97F4A7C15) + j * np.uint64(0xC2B2AE3D27D4EB4F) + np.uint64(1))
        strata = np.uint64(k * k)
        stratum = ((s % strata) + pixel % strata) % strata
        row, column = np.divmod(stratum.astype(np.int64), k)
        jitter = _mix(pixel + (s + np.uint64(1)) * np.uint64(0xD6E8FEB86659FD93))
        ju = _unit_interval(jitter)
        jv = _unit_interval(_mix(jitter + np.uint64(0x632BE59BD9B4E019)))
    return np.column_stack(((column + ju) / k, (row + jv) / k))
