"""Rendered pixels against the shading formulas, computed by hand in the test.

    L = kd * Ia + sum over visible lights of kd * P * max(0, n . l)  [+ ks * P * max(0, n . h)^p]

The image is float32 rgba, so a pixel carries one float32 rounding of a value
computed in float64: |error| <= eps32 / 2 * |L| (plus ~1e-15 from the order
of float64 operations). We assert eps32 * max(1, |L|).
"""

import math

import numpy as np
import pytest

from raytrace_addon.core import integrator
from raytrace_addon.core.aggregate import Aggregate
from raytrace_addon.core.camera import ORTHOGRAPHIC, Camera, CameraRays, Rays, look_at
from raytrace_addon.core.integrator import secondary_rays, shade
from raytrace_addon.core.render import render
from raytrace_addon.core.scene import SceneData, Settings
from raytrace_addon.core.shading import Lights, Materials
from raytrace_addon.core.spheres import Shapes, any_hit, nearest_hit

EPS32 = float(np.finfo(np.float32).eps)


def unit(x):
    return np.asarray(x, dtype=np.float64) / np.linalg.norm(x, axis=-1, keepdims=True)


def assert_pixels(rgb, expected):
    tolerance = EPS32 * np.maximum(1.0, np.abs(expected))
    assert (np.abs(rgb - expected) <= tolerance).all(), np.abs(rgb - expected).max()


def look_down(nx, ny, half_w, half_h, height=20.0):
    return Camera((0, 0, height), (1, 0, 0), (0, 1, 0), (0, 0, 1), -half_w, half_w, -half_h, half_h,
                  nx, ny, projection=ORTHOGRAPHIC)


# The tiny image: 5 x 4, orthographic down -z, one sphere, one sun, ambient.
KD = np.array([0.7, 0.5, 0.3])
IA = np.array([0.1, 0.2, 0.3])
SUN_P = np.array([0.9, 0.8, 0.7])
SUN_DIRECTION = unit([-0.3, 0.4, -1.0])  # the way the light travels
BACKGROUND = np.array([0.05, 0.06, 0.07])
CENTRE, RADIUS = np.array([0.1, -0.05, 0.0]), 0.9


def tiny_expected():
    """Pixel (i, j) by hand: u = l + (r - l)(i + .5)/nx, v = b + (t - b)(j + .5)/ny,
    the ray (u, v, 10) - t z meets the sphere where (x, y) = (u, v) - c has
    x^2 + y^2 < R^2, at height z = sqrt(R^2 - x^2 - y^2): n = (x, y, z) / R."""
    nx, ny, l, r, b, t = 5, 4, -1.25, 1.25, -1.0, 1.0
    image = np.empty((ny, nx, 3))
    gaps, amplification = [], 1.0
    for j in range(ny):
        for i in range(nx):
            x = l + (r - l) * (i + 0.5) / nx - CENTRE[0]
            y = b + (t - b) * (j + 0.5) / ny - CENTRE[1]
            rho2 = x * x + y * y
            gaps.append(abs(math.sqrt(rho2) - RADIUS))
            if rho2 >= RADIUS**2:
                image[j, i] = BACKGROUND
                continue
            amplification = max(amplification, 1 + math.sqrt(rho2) / math.sqrt(RADIUS**2 - rho2))
            n = np.array([x, y, math.sqrt(RADIUS**2 - rho2)]) / RADIUS
            image[j, i] = KD * SUN_P * max(0.0, n @ -SUN_DIRECTION) + KD * IA
    # No pixel centre within 1e-3 of the silhouette: hit or miss is not a coin flip.
    assert min(gaps) > 1e-3
    return image, amplification


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_tiny_render_matches_hand_computed_pixels(dtype):
    camera = look_down(5, 4, 1.25, 1.0, height=10.0)
    scene = SceneData(
        Shapes.spheres([CENTRE], [RADIUS]), Materials(kd=[KD]),
        Lights.from_list([{"kind": "SUN", "P": SUN_P, "direction": SUN_DIRECTION}]),
        ambient=IA, background=BACKGROUND,
    )
    result = render(camera, scene, Settings(dtype=dtype, specular=False, threads=1))
    expected, amplification = tiny_expected()
    if dtype == "float64":
        assert_pixels(result.rgba[..., :3], expected)
    else:
        # float32 hits: t is off by <= 16 eps32 (|f| + R)(1 + b/h) (test_hard_cases),
        # |f| <= 10.1, and the normal n = (p - c)/R turns by at most that over R
        # (1 + b/h is 9.9 at the outermost hit pixel, b = 0.894). So
        # |dL| <= |kd P| * that / R, plus the pixel's float32 rounding.
        bound = 16 * EPS32 * (10.1 + RADIUS) * amplification / RADIUS * (KD * SUN_P).max()
        assert np.abs(result.rgba[..., :3] - expected).max() <= bound + EPS32
    np.testing.assert_array_equal(result.rgba[..., 3], 1.0)
    assert (np.abs(expected - BACKGROUND).sum(axis=2) > 0).sum() >= 8  # the sphere covers pixels


def segment_clearance(p, l, length, centre):
    """Distance from `centre` to the segment p + s l, 0 <= s <= length (l unit)."""
    s = np.clip((centre - p) @ l, 0.0, length)
    return np.linalg.norm(p + s * l - centre)


SHADOW_SPHERES = np.array([[0.0, 0.0, -100.0], [0.0, 0.0, 1.5], [1.6, -1.2, 0.5]])
SHADOW_RADII = np.array([100.0, 0.5, 0.5])
SHADOW_LIGHTS = {
    "SUN": {"kind": "SUN", "P": (1.0, 0.9, 0.8), "direction": (0.15, -0.1, -1.0)},
    "POINT": {"kind": "POINT", "P": (30.0, 30.0, 30.0), "position": (0.3, 0.2, 5.0)},
    "SPOT": {"kind": "SPOT", "P": (40.0, 35.0, 30.0), "position": (-0.2, 0.1, 6.0),
             "direction": (0.05, -0.05, -1.0), "spot_cos": math.cos(math.radians(20)), "spot_blend": 0.0},
}


@pytest.mark.parametrize("kind", ["SUN", "POINT", "SPOT"])
def test_shadows_where_a_sphere_blocks_the_light_and_not_elsewhere(kind):
    """A ground (a radius-100 sphere), two small spheres above it, one light.
    Each ground pixel, by hand: lit by kd * P_arriving * n.l unless the segment
    to the light passes closer than R to another sphere's centre; a spot's
    P_arriving is P / dist^2 inside its cone, 0 outside."""
    light = SHADOW_LIGHTS[kind]
    kd = np.array([[0.6, 0.6, 0.6], [0.8, 0.2, 0.1], [0.1, 0.3, 0.8]])
    ia = np.array([0.05, 0.05, 0.05])
    scene = SceneData(Shapes.spheres(SHADOW_SPHERES, SHADOW_RADII), Materials(kd=kd),
                      Lights.from_list([light]), ambient=ia)
    camera = look_down(32, 32, 3.0, 3.0)
    outputs = ("position", "normal", "object_index")
    result = render(camera, scene, Settings(specular=False), outputs=outputs)
    lights = scene.lights
    shadowed = lit = 0
    for j in range(camera.ny):
        for i in range(camera.nx):
            k = result.object_index[j, i]
            p, n = result.position[j, i], result.normal[j, i]
            expected = kd[k] * ia
            if kind == "SUN":
                l, length, P = -lights.direction[0], np.inf, lights.P[0]
            else:
                to_light = lights.position[0] - p
                length = np.linalg.norm(to_light)
                l, P = to_light / length, lights.P[0] / length**2
                if kind == "SPOT":
                    cos_angle = -(l @ lights.direction[0])
                    if abs(cos_angle - lights.spot_cos[0]) < 1e-9:
                        continue  # on the cone's edge
                    P = P if cos_angle > lights.spot_cos[0] else 0.0 * P
            clear = [segment_clearance(p, l, length, c) - r
                     for s, (c, r) in enumerate(zip(SHADOW_SPHERES, SHADOW_RADII)) if s != k]
            if min(abs(x) for x in clear) < 1e-6:
                continue  # a shadow edge: rounding decides
            visible = min(clear) > 0
            if n @ l > 0 and P.max() > 0:
                if visible:
                    expected = expected + kd[k] * P * (n @ l)
                    lit += k == 0
                else:
                    shadowed += k == 0
            assert_pixels(result.rgba[j, i, :3], expected)
    assert shadowed >= 5 and lit >= 50, (shadowed, lit)  # both kinds of ground pixel were seen
    # Shadows off: the same pixels all lit (where n.l > 0), so strictly brighter somewhere.
    unshadowed = render(camera, scene, Settings(specular=False, shadows=False))
    assert (unshadowed.rgba[..., :3] >= result.rgba[..., :3]).all()
    assert (unshadowed.rgba[..., :3].sum(axis=2) > result.rgba[..., :3].sum(axis=2) + 1e-3).sum() >= 5


def lit_points(dtype, centre, radius, n=4000, seed=30):
    """Hit points of n viewing rays from 3 radii away (in random directions,
    aimed over the visible disc), computed in dtype; and a sun each point faces."""
    rng = np.random.default_rng(seed)
    shapes = Shapes.spheres([centre], [radius])
    towards = unit(rng.normal(size=(n, 3)))
    across = unit(np.cross(towards, rng.normal(size=(n, 3))))
    o = centre + 3 * radius * towards
    target = centre + 0.999 * radius * np.sqrt(rng.random(n))[:, None] * across
    rays = Rays(o, unit(target - o), np.zeros(n), np.full(n, np.inf))
    hit = nearest_hit(shapes, rays, dtype=dtype)
    assert hit.hit.all()
    # A light direction l with n . l > 0 at every point (random over the lit hemisphere).
    l = unit(rng.normal(size=(n, 3)))
    l = np.where((np.einsum("ij,ij->i", l, hit.normal) > 0)[:, None], l, -l)
    return shapes, hit, l


ACNE_CASES = [(np.float64, 1.0, (0, 0, 0)), (np.float64, 1.0, (1e3, -2e3, 5e2)), (np.float64, 1e4, (3e4, 0, 0)),
              (np.float32, 1.0, (0, 0, 0)), (np.float32, 1.0, (30.0, -20.0, 50.0)), (np.float32, 100.0, (0, 300.0, 0))]


@pytest.mark.parametrize("dtype, radius, centre", ACNE_CASES,
                         ids=[f"{d.__name__}-R{r:g}-c{np.linalg.norm(c):g}" for d, r, c in ACNE_CASES])
def test_no_shadow_acne_from_skipping_the_shape_left(dtype, radius, centre):
    """Shadow rays from 4000 lit points of a lone sphere: nothing may block them.

    The core starts them at t = 0 and skips the convex shape they leave: zero
    self-hits whatever the rounding of the point. The naive t_min = 0 without the
    skip self-hits whenever the rounded point lies inside the sphere (the near
    root is then a tiny positive t): about half of all points, measured below.
    """
    shapes, hit, l = lit_points(dtype, np.asarray(centre, dtype=float), radius)
    n = len(l)
    rays, skip = secondary_rays(hit.position, l, hit.normal, hit.object_index, np.inf, dtype)
    assert (skip == 0).all() and (rays.t_min == 0).all()  # leaving rays: skip, no offset
    assert not any_hit(shapes, rays, dtype=dtype, skip_object=skip).any()
    naive = any_hit(shapes, Rays(hit.position, l, np.zeros(n), np.full(n, np.inf)), dtype=dtype)
    # A rounded point lies inside the sphere (a root at a tiny t > 0) about as
    # often as outside, and one exactly on it has a root at t = 0, which
    # t_min = 0 accepts: so about half or more. Measured on these six cases:
    # 51% to 77%. Asserted: more than 40%.
    assert naive.mean() > 0.4, naive.mean()


@pytest.mark.parametrize("dtype", [np.float64, np.float32], ids=["float64", "float32"])
def test_thin_gap_still_casts_its_shadow(dtype):
    """Spheres A (at 0) and B (at 2 + gap along x), radius 1, gap = 1e-6; a sun
    shining along -x (l = +x) from behind B. Every lit point of A near its pole
    facing B lies in B's shadow; near the pole B is only gap + theta^2 away.
    The core (skip A, start at t = 0) shadows all of them."""
    gap = 1e-6
    shapes = Shapes.spheres([(0.0, 0.0, 0.0), (2.0 + gap, 0.0, 0.0)], [1.0, 1.0])
    rng = np.random.default_rng(31)
    n = 2000
    theta = 10 ** rng.uniform(-4, -1.5, n)  # angle from A's pole at (1, 0, 0)
    phi = rng.uniform(0, 2 * np.pi, n)
    # Vertical viewing rays from above, landing near the pole on A's upper half.
    x, y = np.cos(theta), np.sin(theta) * np.cos(phi)
    o = np.column_stack((x, y, np.full(n, 3.0)))
    d = np.broadcast_to([0.0, 0.0, -1.0], (n, 3))
    hit = nearest_hit(shapes, Rays(o, d, np.zeros(n), np.full(n, np.inf)), dtype=dtype)
    assert (hit.object_index == 0).all()
    l = np.broadcast_to([1.0, 0.0, 0.0], (n, 3))
    rays, skip = secondary_rays(hit.position, l, hit.normal, hit.object_index, np.inf, dtype)
    assert any_hit(shapes, rays, dtype=dtype, skip_object=skip).all()
    # Through shading: a sun along -x leaves those points with ambient only.
    scene = SceneData(shapes, Materials.uniform(2), Lights.from_list([{"kind": "SUN", "P": (1, 1, 1), "direction": (-1, 0, 0)}]),
                      ambient=(0.1, 0.1, 0.1))
    colour = shade(scene, Settings(dtype=dtype.__name__), Rays(o, d, np.zeros(n), np.full(n, np.inf)), hit)
    # kd * Ia = 0.8 * 0.1 in float64: one rounding.
    np.testing.assert_allclose(colour, 0.8 * 0.1, rtol=0, atol=np.finfo(float).eps * 0.08)


def test_thin_sheet_behind_a_thin_gap_is_not_jumped():
    """An offset origin would jump it: B is an ellipsoid only 1e-6 thick
    (semi-axes 5e-7, 1, 1), 1e-6 from A's pole. Shadow rays from A near the
    pole meet B within t < 3e-6; with t_min = 1e-4 (a common offset) both of
    B's roots fall below t_min and the shadow is lost on every such point; the
    core (skip A, t_min = 0) keeps it. float64: B's condition number is 2e6,
    so its unit-space coordinates carry 2e6 eps ~ 4e-10 of error, far below
    its thickness; in float32 that would be 0.24 of it."""
    gap, half = 1e-6, 5e-7
    shapes = Shapes([(0.0, 0.0, 0.0), (1.0 + gap + half, 0.0, 0.0)], [np.eye(3), np.diag([half, 1.0, 1.0])])
    rng = np.random.default_rng(32)
    n = 1000
    theta = 10 ** rng.uniform(-5, -3.5, n)
    phi = rng.uniform(0, np.pi, n)
    o = np.column_stack((np.cos(theta), np.sin(theta) * np.cos(phi), np.full(n, 3.0)))
    d = np.broadcast_to([0.0, 0.0, -1.0], (n, 3))
    hit = nearest_hit(shapes, Rays(o, d, np.zeros(n), np.full(n, np.inf)))
    assert (hit.object_index == 0).all()
    l = np.broadcast_to([1.0, 0.0, 0.0], (n, 3))
    rays, skip = secondary_rays(hit.position, l, hit.normal, hit.object_index, np.inf, np.float64)
    assert any_hit(shapes, rays, skip_object=skip).all()
    offset = Rays(hit.position, l, np.full(n, 1e-4), np.full(n, np.inf))
    assert not any_hit(shapes, offset, skip_object=skip).any()


def test_blinn_phong_highlight_peaks_at_the_half_vector():
    """kd = 0, ks = 1, p = 200, a sun, an orthographic view along -z (v = +z):
    each pixel is P (n . h)^p with h = unit(v + l), brightest where n = h."""
    l = unit([0.3, 0.4, 1.0])
    h = unit(l + [0.0, 0.0, 1.0])
    scene = SceneData(
        Shapes.spheres([(0, 0, 0)], [1.0]), Materials(kd=[(0, 0, 0)], ks=[(1, 1, 1)], p=[200.0]),
        Lights.from_list([{"kind": "SUN", "P": (1, 1, 1), "direction": -l}]),
    )
    camera = look_down(65, 65, 1.0, 1.0)
    result = render(camera, scene, Settings(), outputs=("normal", "object_index"))
    hits = result.object_index == 0
    n = result.normal
    n_dot_h = np.einsum("ijk,k->ij", np.where(hits[..., None], n, 0.0), h)
    n_dot_l = np.einsum("ijk,k->ij", np.where(hits[..., None], n, 0.0), l)
    expected = np.where(hits & (n_dot_l > 0), np.maximum(n_dot_h, 0.0) ** 200, 0.0)
    assert_pixels(result.rgba[..., 0], expected)
    peak = np.unravel_index(np.argmax(result.rgba[..., 0]), hits.shape)
    assert peak == np.unravel_index(np.argmax(n_dot_h), hits.shape)
    # The peak normal is within one pixel of h: pixels are 2/65 apart on the
    # image plane, and near h (h_z = 0.86) the normal turns by at most
    # spacing / h_z per pixel, so within sqrt(2) * (2/65) / 0.86 of h.
    assert np.linalg.norm(n[peak] - h) <= math.sqrt(2) * (2 / 65) / h[2]
    assert result.rgba[..., 0].max() > 0.9


def mirror_scene(reflection_depth_km=(0.8, 0.8, 0.8)):
    """A mirror sphere M at the origin, a coloured sphere S beside it, ambient only."""
    shapes = Shapes.spheres([(0.0, 0.0, 0.0), (2.2, 2.0, 0.5)], [1.0, 0.8])
    materials = Materials(kd=[(0.1, 0.1, 0.1), (0.9, 0.3, 0.1)], km=[reflection_depth_km, (0, 0, 0)])
    return SceneData(shapes, materials, ambient=(1.0, 1.0, 1.0), background=(0.0, 0.2, 0.4))


def test_mirror_reflection_of_a_known_sphere():
    """Mirror pixels: kd_M Ia + km * (kd_S Ia where r = d - 2 (d.n) n meets S,
    else the background), traced by hand against S's closed form."""
    scene = mirror_scene()
    camera = look_down(40, 40, 1.05, 1.05)
    result = render(camera, scene, Settings(reflection_depth=1), outputs=("position", "normal", "object_index", "direction"))
    c_s, r_s = np.array([2.2, 2.0, 0.5]), 0.8
    sees_s = sees_background = 0
    for j in range(40):
        for i in range(40):
            if result.object_index[j, i] != 0:
                continue
            p, n, d = result.position[j, i], result.normal[j, i], result.direction[j, i]
            r = d - 2 * (d @ n) * n
            s = (c_s - p) @ r
            miss_distance = np.linalg.norm(p + s * r - c_s) - r_s if s > 0 else np.inf
            if abs(miss_distance) < 1e-6:
                continue
            reflected = np.array([0.9, 0.3, 0.1]) if miss_distance < 0 else np.array([0.0, 0.2, 0.4])
            sees_s += miss_distance < 0
            sees_background += miss_distance > 0
            assert_pixels(result.rgba[j, i, :3], 0.1 + 0.8 * reflected)
    assert sees_s >= 5 and sees_background >= 100, (sees_s, sees_background)
    # reflection_depth = 0: the mirror shows only its own kd * Ia.
    flat = render(camera, scene, Settings(reflection_depth=0), outputs=("object_index",))
    assert_pixels(flat.rgba[..., :3][flat.object_index == 0], np.full(((flat.object_index == 0).sum(), 3), 0.1))


@pytest.mark.parametrize("depth", [0, 1, 3])
def test_reflection_depth_limit(monkeypatch, depth):
    """Two mirrors facing each other: the recursion goes exactly `depth` deep (the deepest reflected
    rays traced have taken `depth` reflections)."""
    depths = []
    original = integrator.secondary_bounces

    def counting_bounces(*args):
        bounces = original(*args)
        if bounces is not None:
            depths.append(int(np.max(bounces[4])))  # the reflections each new ray has taken
        return bounces

    monkeypatch.setattr(integrator, "secondary_bounces", counting_bounces)
    shapes = Shapes.spheres([(0.0, 0.0, 0.0), (0.0, 0.0, 3.0)], [1.0, 1.0])
    scene = SceneData(shapes, Materials(kd=[(0.1,) * 3] * 2, km=[(0.5,) * 3] * 2), ambient=(1, 1, 1))
    camera = Camera((0.0, 0.0, 1.5), (1, 0, 0), (0, 1, 0), (0, 0, 1), -0.1, 0.1, -0.1, 0.1, 4, 4, d=1.0)
    render(camera, scene, Settings(reflection_depth=depth, threads=1))
    # The camera sits between the mirrors looking down: every bounce hits the other one.
    assert max(depths, default=0) == depth


def counting(monkeypatch, module, name):
    calls = []
    original = getattr(module, name)

    def wrapper(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapper)
    return calls


def demo_like_scene(lights=True, ks=0.0, km=0.0):
    shapes = Shapes.spheres([(0, 0, -100), (0, 0, 1)], [100.0, 1.0])
    materials = Materials(kd=[(0.5,) * 3] * 2, ks=[(ks,) * 3] * 2, km=[(km,) * 3] * 2)
    light_list = [{"kind": "SUN", "P": (1, 1, 1), "direction": (0.2, 0.1, -1)}] if lights else []
    return SceneData(shapes, materials, Lights.from_list(light_list), ambient=(0.1,) * 3)


CAMERA = Camera((0, -6, 2), (1, 0, 0), (0, 0.3, 0.954), (0, -0.954, 0.3), -0.5, 0.5, -0.4, 0.4, 12, 10)


@pytest.mark.parametrize("lights, shadows, expect_shadow_rays", [(False, True, False), (True, False, False), (True, True, True)])
def test_shadow_rays_only_when_needed(monkeypatch, lights, shadows, expect_shadow_rays):
    shadow_calls = counting(monkeypatch, Aggregate, "occluded")
    light_calls = counting(monkeypatch, integrator, "light_directions")
    render(CAMERA, demo_like_scene(lights=lights), Settings(shadows=shadows, threads=1))
    assert bool(shadow_calls) == expect_shadow_rays
    assert bool(light_calls) == lights


@pytest.mark.parametrize("ks, specular, expect", [(0.0, True, False), (0.5, False, False), (0.5, True, True)])
def test_highlight_pass_only_when_needed(monkeypatch, ks, specular, expect):
    calls = counting(monkeypatch, integrator, "blinn_phong")
    render(CAMERA, demo_like_scene(ks=ks), Settings(specular=specular, threads=1))
    assert bool(calls) == expect


@pytest.mark.parametrize("km, depth, expect", [(0.0, 2, False), (0.5, 0, False), (0.5, 2, True)])
def test_reflected_rays_only_when_needed(monkeypatch, km, depth, expect):
    calls = []
    original = Aggregate.hits_only

    def counting_secondary(self, rays, *args):
        if not isinstance(rays, CameraRays):
            calls.append(len(rays))
        return original(self, rays, *args)

    monkeypatch.setattr(Aggregate, "hits_only", counting_secondary)
    render(CAMERA, demo_like_scene(km=km), Settings(reflection_depth=depth, threads=1))
    assert bool(calls) == expect


def test_light_arrival_falloff_and_spot_cone():
    """P arriving: a sun delivers P; a point light P / dist^2; a spot the same
    inside its cone, 0 outside, and with blend b the smoothstep over the outer
    (1 - cos_half) * b of cosines: exactly 1/2 halfway across it."""
    from raytrace_addon.core.shading import light_directions, light_P

    cos_half, blend = math.cos(math.radians(30)), 0.4
    lights = Lights.from_list([
        {"kind": "SUN", "P": (1, 2, 3), "direction": (0, 0, -1)},
        {"kind": "POINT", "P": (8, 8, 8), "position": (0, 0, 2)},
        {"kind": "SPOT", "P": (8, 8, 8), "position": (0, 0, 2), "direction": (0, 0, -1),
         "spot_cos": cos_half, "spot_blend": blend},
    ])
    smooth = (1 - cos_half) * blend
    # Points on the unit sphere about the lights' position, at chosen cosines from the spot axis.
    cosines = np.array([1.0, cos_half + smooth, cos_half + smooth / 2, cos_half + 1e-9, cos_half - 1e-9, -0.5])
    points = np.column_stack((np.sqrt(1 - cosines**2), np.zeros(6), 2.0 - cosines))
    for index, expected in ((0, np.broadcast_to([1, 2, 3], (6, 3))),
                            (1, np.full((6, 3), 8.0)),
                            (2, 8.0 * np.array([1, 1, 0.5, 0, 0, 0])[:, None] * np.ones(3))):
        l, distance = light_directions(lights, index, points)
        P = light_P(lights, index, l, distance)
        # One division, a square: 16 eps of 8. The spot's cosine carries <= 8 eps
        # (the points' rounding, the normalisation), which the smoothstep (slope
        # <= 1.5) scales by 1 / smooth, and P = 8 mask: 8 * 1.5 * 8 eps / smooth more.
        eps = np.finfo(float).eps
        atol = 16 * eps * 8 + (index == 2) * 8 * 1.5 * 8 * eps / smooth
        np.testing.assert_allclose(P, expected, rtol=0, atol=atol)
    # Just inside the cone edge the smoothstep is ~3 (1e-9 / smooth)^2, not 0 or 1.
    l, distance = light_directions(lights, 2, points[3:4])
    assert 0 < light_P(lights, 2, l, distance)[0, 0] < 1e-12
    l, distance = light_directions(lights, 1, np.array([[0.0, 0.0, -2.0]]))
    np.testing.assert_allclose(light_P(lights, 1, l, distance), [[0.5, 0.5, 0.5]], rtol=4 * np.finfo(float).eps)


def test_a_point_on_a_point_light_gets_the_ambient_term_only():
    """A hit exactly at a point light's position: l is 0 / 0 there, so the light does not reach
    it, and its P = inf * (8, 0, 8) must not leak into the colour as nan (Lambert runs over
    every row, weight 0 where the light does not reach), while another point is lit."""
    from raytrace_addon.core.hit import HitRecord

    shapes = Shapes.spheres([[10.0, 10.0, 10.0]], [0.1])  # far from both: no shadow
    lights = Lights.from_list([{"kind": "POINT", "P": (8, 0, 8), "position": (0, 0, 1)}])
    scene = SceneData(shapes, Materials.uniform(1, kd=(0.5, 0.5, 0.5)), lights, ambient=(0.1, 0.1, 0.1))
    rays = Rays(np.array([[0.0, 0.0, 3.0], [0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]),
                np.zeros(2), np.full(2, np.inf))
    hit = HitRecord.found(np.array([2.0, 2.0]), np.array([0, 0]))
    hit.position[:] = [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]  # on the light; 2 below it
    hit.normal[:] = [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    with np.errstate(all="raise"):
        colour = shade(scene, Settings(), rays, hit)
    np.testing.assert_array_equal(colour[0], [0.05, 0.05, 0.05])
    # kd Ia + kd P / 2^2 (n.l = 1): every step exact but the last sum, 0.05 + 1.
    np.testing.assert_allclose(colour[1], [1.05, 0.05, 1.05], rtol=np.finfo(float).eps)


def test_inside_view_lit_from_inside_has_no_acne():
    """A camera and a point light inside a sphere of radius 10 (seen from
    within: the normal is flipped to face the ray). Shadow rays go into the
    shape they start on, so it cannot be skipped: they start at t_min = 1000
    eps (|p| + 1) past the t ~ 0 root, which lies within 16 eps (|f| + R)(1+b/h)
    / (n.l) of 0 (the point's rounding, over the light's cosine); for n.l >= 0.05
    that is below t_min. Every such pixel is kd Ia + kd P n.l / dist^2, unshadowed."""
    shapes = Shapes.spheres([(0.0, 0.0, 0.0)], [10.0])
    light = np.array([1.0, -2.0, 3.0])
    scene = SceneData(shapes, Materials(kd=[(0.5, 0.5, 0.5)]),
                      Lights.from_list([{"kind": "POINT", "P": (100, 100, 100), "position": light}]),
                      ambient=(0.1, 0.1, 0.1))
    camera = Camera((0.5, 0.5, 0.0), (1, 0, 0), (0, 0, 1), (0, -1, 0), -1.5, 1.5, -1.5, 1.5, 40, 40)
    for dtype in ("float64", "float32"):
        result = render(camera, scene, Settings(dtype=dtype, specular=False), outputs=("position", "normal"))
        p, n_out = result.position.reshape(-1, 3), result.normal.reshape(-1, 3)
        n = -n_out  # the side the camera sees
        to_light = light - p
        dist = np.linalg.norm(to_light, axis=1)
        n_dot_l = np.einsum("ij,ij->i", n, to_light) / dist
        expected = 0.05 + 0.5 * 100 * np.maximum(n_dot_l, 0) / dist**2
        rgb = result.rgba[..., 0].reshape(-1)
        checked = n_dot_l >= 0.05
        assert checked.sum() > 1000
        # float64: one float32 rounding of the pixel, eps32 of the brightest value.
        # float32: the hit moves by up to 16 eps32 (|f| + R)(1 + b/h) ~ 4e-5 (|f| < 1,
        # R = 10, b/h <= 1: the window spans 56 degrees), which moves n.l / dist^2
        # by ~1e-5 of itself (n turns by 4e-5 / R, dist ~ 10 changes by 4e-5);
        # asserted: 1e-4, ten times that, for first-order bounds added loosely.
        tolerance = EPS32 if dtype == "float64" else 1e-4
        assert np.abs(rgb[checked] - expected[checked]).max() <= tolerance * expected[checked].max()


def test_transparent_alpha_is_the_sample_coverage():
    """A perspective 1 x 1 camera over the window [-1, 1]^2 at d = 1, 3 x 3
    samples at u, v in {-2/3, 0, 2/3}; a unit sphere 5 away subtends
    asin(1/5) = 11.5 degrees, so only the centre sample (0, 0) hits: alpha = 1/9
    with transparent, 1 without; colour is the mean over samples either way."""
    camera = Camera((0, 0, 5), (1, 0, 0), (0, 1, 0), (0, 0, 1), -1, 1, -1, 1, 1, 1)
    scene = SceneData(Shapes.spheres([(0, 0, 0)], [1.0]), Materials.uniform(1, kd=(0.9, 0.9, 0.9)),
                      ambient=(1, 1, 1), background=(0.0, 0.0, 0.0))
    seen = render(camera, scene, Settings(samples=3, transparent=True)).rgba[0, 0]
    np.testing.assert_allclose(seen, [0.1, 0.1, 0.1, 1 / 9], rtol=EPS32)
    assert render(camera, scene, Settings(samples=3)).rgba[0, 0, 3] == 1.0


def expected_lambert(scene, k, p, n):
    """kd Ia + sum of kd P n.l over the lights this point sees, by brute force:
    each segment to a light against every other sphere's closed form. None if
    a segment passes within 1e-6 of a sphere (rounding decides) or a spot's
    cone edge is within 1e-9 in cosine."""
    lights, shapes = scene.lights, scene.shapes
    kd = scene.materials.kd[k]
    colour = kd * scene.ambient
    for m in range(len(lights)):
        if lights.kind[m] == 1:  # SUN
            l, length, P = -lights.direction[m], np.inf, lights.P[m]
        else:
            to_light = lights.position[m] - p
            length = np.linalg.norm(to_light)
            l, P = to_light / length, lights.P[m] / length**2
            if lights.kind[m] == 2:  # SPOT, no blend
                cos_angle = -(l @ lights.direction[m])
                if abs(cos_angle - lights.spot_cos[m]) < 1e-9:
                    return None
                P = P if cos_angle > lights.spot_cos[m] else 0.0 * P
        if n @ l <= 0 or P.max() <= 0:
            continue
        clear = [segment_clearance(p, l, length, shapes.centre[s]) - shapes.radius[s]
                 for s in range(len(shapes)) if s != k]
        if clear and min(abs(x) for x in clear) < 1e-6:
            return None
        if not clear or min(clear) > 0:
            colour = colour + kd * P * (n @ l)
    return colour


def test_shadow_culling_never_drops_a_blocker():
    """40 random spheres over a ground, a sun, a point and a spot light at once,
    rendered in tiles of 8 (so shadow candidates are culled per tile): every
    pixel equals the brute-force sum over lights of what it sees."""
    rng = np.random.default_rng(33)
    centres = np.vstack(([0, 0, -1000.0], rng.uniform([-4, -4, 0.2], [4, 4, 3], size=(40, 3))))
    radii = np.concatenate(([1000.0], rng.uniform(0.1, 0.5, 40)))
    scene = SceneData(
        Shapes.spheres(centres, radii), Materials(kd=rng.uniform(0.2, 0.9, size=(41, 3))),
        Lights.from_list([SHADOW_LIGHTS["SUN"], SHADOW_LIGHTS["POINT"],
                          dict(SHADOW_LIGHTS["SPOT"], spot_cos=math.cos(math.radians(35)))]),
        ambient=(0.05, 0.05, 0.05),
    )
    camera = Camera((0, -9, 7), *look_at((0, -9, 7), (0, 0, 0.5)), -0.5, 0.5, -0.4, 0.4, 32, 24, d=0.8)
    result = render(camera, scene, Settings(specular=False, tile_size=8), outputs=("position", "normal", "object_index"))
    checked = 0
    for j in range(camera.ny):
        for i in range(camera.nx):
            k = result.object_index[j, i]
            if k < 0:
                continue
            expected = expected_lambert(scene, k, result.position[j, i], result.normal[j, i])
            if expected is None:
                continue
            assert_pixels(result.rgba[j, i, :3], expected)
            checked += 1
    assert checked >= 0.9 * camera.nx * camera.ny
    # Shadows were really cast: without them many pixels are brighter.
    unshadowed = render(camera, scene, Settings(specular=False, shadows=False))
    brighter = unshadowed.rgba[..., :3].sum(axis=2) > result.rgba[..., :3].sum(axis=2) + 1e-3
    assert brighter.mean() > 0.05, brighter.mean()
