"""The benchmark scenes as core objects (a Camera and a SceneData), in families.

Each scene is plain numbers; blender/build.py turns the same core objects into the
Blender scene that Blender's renderers and our scene reader see, so both halves
are one scene (tests/blender/test_bench_scenes.py reads the Blender half back).

- field (today's family): n spheres on a jittered grid seen at an angle, one sun;
  their radius shrinks with the grid spacing, so the image looks alike (and about
  as much of it is covered) for 1, 10, 100 or 1000 spheres.
- volume: n spheres of radius 1 uniformly in a fixed frustum slab in front of the
  camera, one point light: the covered area and the depth complexity grow with n
  (1.9 image areas at 100 spheres, 17 at 1000, 185 at 10000).
- weekend: Ray Tracing in One Weekend's book-1 final scene (published layout, our
  seed), rotated from the book's y-up to Blender's z-up, one sun.
- mirrors: the field of 100 spheres with every other sphere a perfect mirror.
- volume_lit: the random volume with its point light in the middle of the slab, among the
  spheres: shadow rays go every way from it, and most are long.
"""

from dataclasses import dataclass, field

import numpy as np

from ..bridge.convert import glass_terms  # the scene reader's rule for a Principled BSDF (bpy-free)
from ..core import Camera, Lights, Materials, SceneData, Shapes, look_at
from ..core.demo import with_ground_plane

FIELD_WIDTH = 10.0
CAMERA_E = (0.0, -15.5, 10.5)
CAMERA_TARGET = (0.0, 0.0, 0.0)
LENS_MM = 50.0
SENSOR_MM = 36.0
SUN_DIRECTION = (-0.45, 0.35, -0.82)  # the way the light travels
SUN_P = (1.0, 1.0, 1.0)
KD = (0.8, 0.8, 0.8)
# A Blender world is both the background and the ambient Ia: one colour.
BACKGROUND = (0.05, 0.05, 0.08)
MIRROR = (0.9, 0.9, 0.9)  # a polished metal's base colour: km

# The random volume: a frustum slab at depths VOLUME_DEPTHS along the camera's view.
VOLUME_RADIUS = 1.0
VOLUME_DEPTHS = (4.0, 40.0)
VOLUME_LIGHT = (5.0, 2.0, 8.0)
VOLUME_P = (300.0, 300.0, 300.0)  # at unit distance: about 0.75 at 20 units
VOLUME_COLOURS = ((0.8, 0.3, 0.2), (0.2, 0.6, 0.3), (0.25, 0.35, 0.8), (0.8, 0.75, 0.3))

# Ray Tracing in One Weekend (Shirley, book 1, section 14 "Where Next?"), y-up.
WEEKEND_EYE, WEEKEND_TARGET, WEEKEND_UP = (13.0, 2.0, 3.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)
WEEKEND_VFOV = 20.0  # degrees, vertical
WEEKEND_SUN = (-0.4, -1.0, -0.25)  # the way the light travels, book coordinates
WEEKEND_BACKGROUND = (0.1, 0.12, 0.16)
GLASS_IOR = 1.5
# The book's y-up to Blender's z-up: (x, y, z) -> (x, -z, y), a rotation about x.
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
GROUND_RESOLUTION = (256, 128)  # the r = 1000 ground: a 32 x 16 mesh would sag 9.6 units below it


@dataclass
class BenchScene:
    """One benchmark scene: the core objects, how Blender builds their spheres, and what ours traces.

    n: the family's size parameter: the number of spheres, or the weekend's span.
    segments, rings: per sphere (the ground of the weekend scene is finer). glass:
    indices of glass spheres (the core's transmission 1, IOR 1.5 beside the terms of a
    white dielectric; Principled Transmission 1, IOR 1.5 in Blender), which ours renders
    as the scene reader reads them. mirrors: indices of perfect mirrors and metals.
    """

    family: str
    n: int
    camera: Camera
    data: SceneData
    segments: np.ndarray
    rings: np.ndarray
    glass: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    mirrors: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def nx(self):
        return self.camera.nx

    @property
    def ny(self):
        return self.camera.ny

    @property
    def label(self):
        return f"{self.family} {self.n} @ {self.nx}x{self.ny}"


def _segments(n, resolution=(32, 16)):
    return np.full(n, resolution[0]), np.full(n, resolution[1])


# --- the field (today's family) -------------------------------------------------

def sphere_layout(n, seed=1):
    """Centres (n, 3) and radii (n,) of the field's spheres."""
    if n == 1:
        return np.array([[0.0, 0.0, 2.5]]), np.array([2.5])
    rng = np.random.default_rng(seed)
    g = int(np.ceil(np.sqrt(n)))
    spacing = FIELD_WIDTH / g
    cell = np.sort(rng.choice(g * g, n, replace=False))
    cells = np.column_stack((cell % g, cell // g))
    xy = (cells + 0.5 - 0.5 * g) * spacing + rng.uniform(-0.15, 0.15, (n, 2)) * spacing
    radii = spacing * rng.uniform(0.25, 0.42, n)
    z = radii + rng.uniform(0.0, 0.6, n) * spacing
    return np.column_stack((xy, z)), radii


def sun_direction():
    direction = np.asarray(SUN_DIRECTION, dtype=np.float64)
    return direction / np.linalg.norm(direction)


def lens_camera(e, target, up, nx, ny, clip_start=0.1, clip_end=1000.0):
    """The textbook camera of a Blender camera of LENS_MM on SENSOR_MM, width fit, looking at target."""
    u, v, w = look_at(e, target, up)
    half_w = 0.5
    half_h = half_w * ny / nx
    return Camera(e, u, v, w, -half_w, half_w, -half_h, half_h, nx, ny, d=LENS_MM / SENSOR_MM,
                  clip_start=clip_start, clip_end=clip_end)


def core_camera(nx, ny):
    return lens_camera(CAMERA_E, CAMERA_TARGET, (0.0, 0.0, 1.0), nx, ny)


def field_materials(n, mirrors=()):
    """Diffuse KD spheres, and perfect mirrors (a polished metal: kd 0, km its base,
    its highlight ks = km (p + 8) / 8 at p = 1000, as the scene reader reads it)."""
    mirrors = np.asarray(mirrors, dtype=int)  # an index array: a bare () would select every sphere
    kd, ks, p, km = np.tile(KD, (n, 1)), np.zeros((n, 3)), np.full(n, 32.0), np.zeros((n, 3))
    kd[mirrors], km[mirrors], p[mirrors] = 0.0, MIRROR, 1000.0
    ks[mirrors] = np.asarray(MIRROR) * (1000.0 + 8.0) / 8.0
    return Materials(kd, ks, p, km)


def core_scene(n, mirrors=()):
    centres, radii = sphere_layout(n)
    lights = Lights.from_list([{"kind": "SUN", "P": SUN_P, "direction": sun_direction()}])
    return SceneData(Shapes.spheres(centres, radii), field_materials(n, mirrors), lights,
                     ambient=BACKGROUND, background=BACKGROUND)


def field_scene(n, nx, ny):
    return BenchScene("field", n, core_camera(nx, ny), core_scene(n), *_segments(n))


def mirrors_scene(n, nx, ny):
    """The field with every other sphere a perfect mirror."""
    mirrors = np.arange(0, n, 2)
    return BenchScene("mirrors", n, core_camera(nx, ny), core_scene(n, mirrors), *_segments(n), mirrors=mirrors)


# --- the random volume ------------------------------------------------------------

def volume_layout(n, seed=2):
    """Centres uniform in the frustum slab VOLUME_DEPTHS (camera at the origin looking along +y)."""
    rng = np.random.default_rng(seed)
    near, far = VOLUME_DEPTHS
    # Uniform in volume: the density of depth y grows as y^2.
    y = (near ** 3 + rng.uniform(0.0, 1.0, n) * (far ** 3 - near ** 3)) ** (1.0 / 3.0)
    half_w = 0.5 * SENSOR_MM / LENS_MM  # the window's half width at unit depth
    half_h = half_w * 9.0 / 16.0
    x = y * half_w * rng.uniform(-1.0, 1.0, n)
    z = y * half_h * rng.uniform(-1.0, 1.0, n)
    return np.column_stack((x, y, z)), np.full(n, VOLUME_RADIUS), rng.integers(0, len(VOLUME_COLOURS), n)


def volume_scene(n, nx, ny):
    centres, radii, colour = volume_layout(n)
    materials = Materials(np.asarray(VOLUME_COLOURS)[colour], p=np.full(n, 32.0))
    lights = Lights.from_list([{"kind": "POINT", "P": VOLUME_P, "position": VOLUME_LIGHT}])
    data = SceneData(Shapes.spheres(centres, radii), materials, lights, ambient=BACKGROUND, background=BACKGROUND)
    camera = lens_camera((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), nx, ny, clip_start=0.1,
                         clip_end=1000.0)
    return BenchScene("volume", n, camera, data, *_segments(n))


def lit_volume_scene(n, nx, ny):
    """The random volume with its point light among the spheres: the slab's middle, moved along z
    out of any sphere that would hold it."""
    bench = volume_scene(n, nx, ny)
    position = np.array([0.0, 0.5 * sum(VOLUME_DEPTHS), 0.0])
    centres, radii = bench.data.shapes.centre, bench.data.shapes.radius
    while (np.linalg.norm(centres - position, axis=1) <= radii).any():
        position[2] += VOLUME_RADIUS
    lights = Lights.from_list([{"kind": "POINT", "P": VOLUME_P, "position": tuple(position)}])
    data = SceneData(bench.data.shapes, bench.data.materials, lights, ambient=BACKGROUND, background=BACKGROUND)
    return BenchScene("volume_lit", n, bench.camera, data, bench.segments, bench.rings)


def covered_image_areas(camera, shapes):
    """The spheres' projected areas summed, in image areas (small-angle: pi (R d / depth)^2)."""
    depth = (camera.e - shapes.centre) @ camera.w  # along -w
    area = np.pi * (shapes.radius * camera.d / depth) ** 2
    return float(area[depth > 0].sum() / ((camera.r - camera.l) * (camera.t - camera.b)))


# --- Ray Tracing in One Weekend -----------------------------------------------------

DIFFUSE, METAL, GLASS = 0, 1, 2


WEEKEND_SPAN = 11  # the book's small spheres: a, b in -11 .. 10


def weekend_layout(span=WEEKEND_SPAN, seed=3):
    """The book's final scene in its own y-up coordinates, from our seeded RNG.

    span: the small spheres' grid a, b in -span .. span - 1 (the book's 11; --quick uses fewer).
    Returns centres (n, 3), radii, kind (DIFFUSE, METAL, GLASS), albedo (n, 3) and fuzz.
    The book draws its random numbers from an unseeded generator, so its exact
    picture cannot be reproduced: this is its published layout with our seed.
    """
    rng = np.random.default_rng(seed)
    centres, radii, kinds, albedo, fuzz = [(0.0, -1000.0, 0.0)], [1000.0], [DIFFUSE], [(0.5, 0.5, 0.5)], [0.0]
    for a in range(-span, span):
        for b in range(-span, span):
            choose_mat = rng.uniform()
            centre = np.array((a + 0.9 * rng.uniform(), 0.2, b + 0.9 * rng.uniform()))
            if np.linalg.norm(centre - (4.0, 0.2, 0.0)) <= 0.9:
                continue
            if choose_mat < 0.8:
                kinds.append(DIFFUSE)
                albedo.append(rng.uniform(size=3) * rng.uniform(size=3))
                fuzz.append(0.0)
            elif choose_mat < 0.95:
                kinds.append(METAL)
                albedo.append(rng.uniform(0.5, 1.0, 3))
                fuzz.append(rng.uniform(0.0, 0.5))
            else:
                kinds.append(GLASS)
                albedo.append((1.0, 1.0, 1.0))
                fuzz.append(0.0)
            centres.append(centre)
            radii.append(0.2)
    for centre, kind, colour in (((0.0, 1.0, 0.0), GLASS, (1.0, 1.0, 1.0)),
                                 ((-4.0, 1.0, 0.0), DIFFUSE, (0.4, 0.2, 0.1)),
                                 ((4.0, 1.0, 0.0), METAL, (0.7, 0.6, 0.5))):
        centres.append(centre)
        radii.append(1.0)
        kinds.append(kind)
        albedo.append(colour)
        fuzz.append(0.0)
    return (np.array(centres, dtype=np.float64), np.array(radii), np.array(kinds), np.array(albedo, dtype=np.float64),
            np.array(fuzz))


def weekend_principled(kind, albedo, fuzz):
    """Principled BSDF parameters (base, metallic, roughness, F0, transmission, IOR) of the book's
    materials: lambertian (no specular lobe), metal (its fuzz as roughness) and dielectric
    (white glass of IOR 1.5)."""
    if kind == DIFFUSE:
        return albedo, 0.0, 1.0, 0.0, 0.0, GLASS_IOR
    if kind == METAL:
        return albedo, 1.0, float(fuzz), 0.0, 0.0, GLASS_IOR
    return albedo, 0.0, 0.0, ((GLASS_IOR - 1.0) / (GLASS_IOR + 1.0)) ** 2, 1.0, GLASS_IOR


# The ground plane that stands in for the book's ground sphere (bench.ground): its half side, the
# distance of that sphere's horizon from the camera (sqrt(2 h R) = 63 at h = 2, R = 1000), so that
# the plane covers the ground the sphere shows and the sky stays where it was.
WEEKEND_PLANE_HALF_SIDE = 63.0


def weekend_scene(nx, ny, span=WEEKEND_SPAN, ground="sphere"):
    """The One Weekend final scene in z-up: camera from (13, 2, 3) towards the origin, vertical fov 20°,
    no defocus, one sun; materials as the scene reader reads their Principled BSDFs (glass_terms).

    ground: "sphere" (the book's: radius 1000) or "plane" (a flat square at z = 0, the sphere's top,
    with its material: a solid after the spheres)."""
    centres, radii, kinds, albedo, fuzz = weekend_layout(span)
    n = len(radii)
    terms = [glass_terms(*weekend_principled(kinds[k], albedo[k], fuzz[k])) for k in range(n)]
    materials = Materials(**{name: np.array([t[name] for t in terms], dtype=np.float64) for name in terms[0]})
    rotate = Y_UP_TO_Z_UP
    sun = Lights.from_list([{"kind": "SUN", "P": SUN_P, "direction": rotate @ np.asarray(WEEKEND_SUN)}])
    data = SceneData(Shapes.spheres(centres @ rotate.T, radii), materials, sun,
                     ambient=WEEKEND_BACKGROUND, background=WEEKEND_BACKGROUND)
    e = rotate @ np.asarray(WEEKEND_EYE)
    u, v, w = look_at(e, rotate @ np.asarray(WEEKEND_TARGET), rotate @ np.asarray(WEEKEND_UP))
    # A window of width 1 (as the scene reader gives it) at the d that makes its height the fov.
    half_w, half_h = 0.5, 0.5 * ny / nx
    d = half_h / np.tan(np.radians(WEEKEND_VFOV) / 2.0)
    camera = Camera(e, u, v, w, -half_w, half_w, -half_h, half_h, nx, ny, d=d, clip_start=0.1, clip_end=3000.0)
    segments, rings = _segments(n)
    segments[0], rings[0] = GROUND_RESOLUTION
    glass, mirrors = np.flatnonzero(kinds == GLASS), np.flatnonzero(kinds == METAL)
    if ground == "plane":
        data = with_ground_plane(data, WEEKEND_PLANE_HALF_SIDE)
        segments, rings, glass, mirrors = segments[1:], rings[1:], glass - 1, mirrors - 1
    return BenchScene("weekend", span, camera, data, segments, rings, glass=glass, mirrors=mirrors)


FAMILIES = {"field": field_scene, "volume": volume_scene, "volume_lit": lit_volume_scene, "mirrors": mirrors_scene,
            "weekend": lambda span, nx, ny: weekend_scene(nx, ny, span)}


def bench_scene(family, n, nx, ny):
    return FAMILIES[family](n, nx, ny)
