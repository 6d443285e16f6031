"""Glass: Snell, exact Fresnel, total internal reflection and Whitted's two rays, against optics.

Every expected value here is a closed formula of geometric optics (no tolerance
tuned to the tracer): Fresnel's equations in their angle form, the ball lens's
exact axis crossing, ((n - 1)/(n + 1))^2 at normal incidence, F = 1 beyond the
critical angle.
"""

import math

import numpy as np
import pytest

from test_images import counting

from raytrace_addon.core import integrator
from raytrace_addon.core.aggregate import Aggregate
from raytrace_addon.core.camera import ORTHOGRAPHIC, Camera, CameraRays, Rays
from raytrace_addon.core.integrator import secondary_bounces, shade
from raytrace_addon.core.render import render
from raytrace_addon.core.scene import SceneData, Settings
from raytrace_addon.core.shading import Lights, Materials, normal_incidence_reflectance, refraction
from raytrace_addon.core.spheres import Shapes, nearest_hit
from raytrace_addon.core.vectors import dot

EPS64 = float(np.finfo(np.float64).eps)
EPS32 = float(np.finfo(np.float32).eps)


def incidence(theta):
    """Unit directions d at angles theta to the normal (0, 0, 1), coming down: d . n = -cos theta."""
    return np.column_stack((np.sin(theta), np.zeros_like(theta), -np.cos(theta)))


# --- the interface ------------------------------------------------------------


@pytest.mark.parametrize("eta", [1.5, 1.33, 2.4, 1 / 1.5, 1 / 2.4, 1.0001])
def test_fresnel_equals_the_angle_form_and_snell_holds(eta):
    """F = (sin^2(i - t) / sin^2(i + t) + tan^2(i - t) / tan^2(i + t)) / 2 (Fresnel's own form,
    an independent expression), sin i = eta sin t, t unit and in the plane of d and n."""
    theta = np.linspace(0.01, 1.55, 400)
    d = incidence(theta)
    n = np.tile([0.0, 0.0, 1.0], (len(theta), 1))
    t, F = refraction(d, n, np.full(len(theta), eta))
    sin_t = np.sin(theta) / eta
    passes = sin_t < 1
    theta_t = np.arcsin(sin_t[passes])
    i = theta[passes]
    angle_form = 0.5 * (np.sin(i - theta_t) ** 2 / np.sin(i + theta_t) ** 2
                        + np.tan(i - theta_t) ** 2 / np.tan(i + theta_t) ** 2)
    # Both forms are a few operations on angles of float64 precision.
    np.testing.assert_allclose(F[passes], angle_form, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(t[passes], axis=1), 1.0, atol=8 * EPS64)
    np.testing.assert_allclose(t[passes, 1], 0.0, atol=8 * EPS64)
    np.testing.assert_allclose(np.sin(i), eta * t[passes, 0], rtol=1e-12)  # sin of t's angle is its x
    assert (t[passes, 2] < 0).all()  # it goes on through the surface
    np.testing.assert_array_equal(F[~passes], 1.0)  # total internal reflection
    assert np.isnan(t[~passes]).all()


@pytest.mark.parametrize("ior", [1.0, 1.33, 1.45, 1.5, 2.42])
def test_reflectance_at_normal_incidence_and_total_beyond_the_critical_angle(ior):
    d = incidence(np.zeros(1))
    n = np.array([[0.0, 0.0, 1.0]])
    _, F_in = refraction(d, n, np.array([ior]))
    _, F_out = refraction(d, n, np.array([1.0 / ior]))
    expected = ((ior - 1) / (ior + 1)) ** 2
    np.testing.assert_allclose(F_in, expected, rtol=4 * EPS64, atol=1e-300)
    np.testing.assert_allclose(F_out, expected, rtol=4 * EPS64, atol=1e-300)
    assert normal_incidence_reflectance(ior) == pytest.approx(expected, rel=4 * EPS64)
    if ior > 1:
        critical = math.asin(1 / ior)
        beyond = np.linspace(critical + 1e-9, math.pi / 2 - 1e-9, 50)
        _, F = refraction(incidence(beyond), np.tile(n, (50, 1)), np.full(50, 1 / ior))
        np.testing.assert_array_equal(F, 1.0)
        before = np.linspace(0.0, critical - 1e-6, 50)
        _, F = refraction(incidence(before), np.tile(n, (50, 1)), np.full(50, 1 / ior))
        assert (F < 1).all()


def test_index_one_is_no_interface_at_all():
    """At eta = 1, F = 0 at every angle (Schlick's 0 + (1 - cos)^5 would not be) and t = d."""
    theta = np.linspace(0.0, 1.5707, 200)
    d = incidence(theta)
    t, F = refraction(d, np.tile([0.0, 0.0, 1.0], (200, 1)), np.ones(200))
    np.testing.assert_array_equal(F, 0.0)
    np.testing.assert_allclose(t, d, atol=2 * EPS64)


# --- the ball lens --------------------------------------------------------------


def glass_scene(centres, radii, ior=1.5, transmission=1.0, kt=(1, 1, 1), kd=None, lights=None, **extra):
    n = len(radii)
    materials = Materials(kd=np.zeros((n, 3)) if kd is None else kd, transmission=transmission, ior=ior, kt=kt)
    return SceneData(Shapes.spheres(centres, radii), materials, lights or Lights(), **extra)


def follow_refractions(scene, settings, rays, times):
    """The refracted rays of the integrator's own Whitted step, `times` interfaces on."""
    for _ in range(times):
        hit = nearest_hit(scene.shapes, rays, settings.root_method, settings.dtype)
        assert hit.hit.all()
        k = hit.object_index
        d = np.asarray(rays.direction)
        sees_outside = dot(hit.normal, d) < 0
        n = np.where(sees_outside[:, None], hit.normal, -hit.normal)
        zeros = np.zeros(len(rays), dtype=int)
        bounce, _, weight, to_row, depth, transmissions = secondary_bounces(
            scene, settings, hit.position, d, n, hit.normal, k, sees_outside, zeros, zeros)
        refracted = transmissions == 1
        assert (to_row[refracted] == np.arange(len(rays))).all()  # one refracted ray per ray
        rays = bounce.subset(np.flatnonzero(refracted))
    return rays


@pytest.mark.parametrize("ior", [1.5, 1.33, 1.9])
@pytest.mark.parametrize("radius", [1.0, 0.2, 40.0])
def test_a_glass_ball_is_a_lens(ior, radius):
    """Rays parallel to the axis at height h leave the ball crossing the axis at
    f = n R / (2 (n - 1)) from its centre, less the spherical aberration at h.

    Exactly: a ray at height h meets the surface at incidence i = asin(h / R),
    refracts to r = asin(h / (n R)), and by the ball's symmetry leaves at
    incidence r -> i again, turned by 2 (i - r) in all, along a line at distance
    R sin i = h from the centre: it crosses the axis at h / sin(2 (i - r)). The
    paraxial limit (h -> 0) is f; the difference at h is the aberration, which
    bounds the paraxial rays' crossing. The tracer's crossing must equal the exact
    one to rounding (a few ulps of R, amplified by f / h at the angle's
    resolution), so it is within the aberration of f.
    """
    f = ior * radius / (2 * (ior - 1))
    heights = radius * np.array([1e-4, 1e-3, 0.01, 0.05, 0.1, 0.3])
    n = len(heights)
    centre = np.array([0.3, -0.2, 5.0]) * radius
    scene = glass_scene([centre], [radius], ior=ior)
    origin = centre + np.column_stack((heights, np.zeros(n), np.full(n, 3 * radius)))
    rays = Rays(origin, np.tile([0.0, 0.0, -1.0], (n, 1)), np.zeros(n), np.full(n, np.inf))
    out = follow_refractions(scene, Settings(), rays, 2)
    o, d = np.asarray(out.origin) - centre, np.asarray(out.direction)
    # Where the leaving ray's x reaches 0 (the axis is x = y = 0): its z there, from the centre.
    s = -o[:, 0] / d[:, 0]
    crossing = -(o[:, 2] + s * d[:, 2])
    np.testing.assert_allclose(o[:, 1] + s * d[:, 1], 0.0, atol=1e-12 * radius)
    i, r = np.arcsin(heights / radius), np.arcsin(heights / (ior * radius))
    exact = heights / np.sin(2 * (i - r))
    aberration = np.abs(exact - f)
    rounding = 64 * EPS64 * radius * (1 + f / heights)
    np.testing.assert_allclose(crossing, exact, rtol=0, atol=rounding.max())
    assert (np.abs(crossing - f) <= aberration + rounding).all()
    # The aberration is real (the marginal rays cross nearer) and shrinks as h^2.
    assert (np.diff(crossing) < 0).all()


def test_the_picture_through_a_glass_ball_is_inverted():
    """A camera looking through a ball at a red sphere above and a blue one below the axis,
    both beyond the focus: through the ball red is seen below, blue above."""
    red, blue = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    centres = [(0.0, 0.0, 0.0), (0.0, 3.0, -20.0), (0.0, -3.0, -20.0)]
    materials = Materials(kd=[(0, 0, 0), red, blue], transmission=[1.0, 0.0, 0.0], ior=1.5)
    scene = SceneData(Shapes.spheres(centres, [1.0, 2.0, 2.0]), materials, ambient=(1, 1, 1))
    camera = Camera((0, 0, 4.0), (1, 0, 0), (0, 1, 0), (0, 0, 1), -0.2, 0.2, -0.2, 0.2, 21, 21, d=1.0)
    image = render(camera, scene, Settings(reflection_depth=0)).rgba
    column = image[:, 10, :3]
    rows_red = np.flatnonzero(column[:, 0] > 0.5)
    rows_blue = np.flatnonzero(column[:, 2] > 0.5)
    assert len(rows_red) and len(rows_blue)
    assert rows_red.max() < rows_blue.min()  # row 0 is the bottom: red (above the axis) is seen below
    # Without the ball (its transmission through index 1) the picture is upright.
    upright = render(camera, SceneData(scene.shapes, Materials(kd=materials.kd, transmission=materials.transmission,
                                                               ior=1.0), ambient=(1, 1, 1)),
                     Settings(reflection_depth=0)).rgba[:, 10, :3]
    assert np.flatnonzero(upright[:, 0] > 0.5).min() > np.flatnonzero(upright[:, 2] > 0.5).max()


# --- index 1: invisible where its shadow falls on nothing ---------------------


def segment_meets_ball(p, q, centre, radius):
    """Whether the segments p -> q (rows) pass within radius of centre."""
    seg = q - p
    along = np.clip(dot(centre - p, seg) / dot(seg, seg), 0.0, 1.0)
    closest = p + along[:, None] * seg
    return np.linalg.norm(closest - centre, axis=1) <= radius


@pytest.mark.parametrize("samples", [1, 2])
def test_index_one_glass_is_invisible_where_its_shadow_falls_on_nothing(samples):
    """Pixels whose surface points see the light past the ball equal the scene without it, to float32
    rounding: at n = 1 F = 0 (nothing reflected, no highlight) and the ray goes on unbent."""
    rng = np.random.default_rng(13)
    centres = np.vstack(([[0.0, 0.0, 0.0]], rng.uniform(-4, 4, (12, 3)) + [0, 0, -6]))
    radii = np.concatenate(([1.5], rng.uniform(0.3, 1.2, 12)))
    kd = np.vstack(([[0, 0, 0]], rng.uniform(0.2, 0.9, (12, 3))))
    light_position = np.array([4.0, 6.0, 8.0])
    lights = Lights.from_list([{"kind": "POINT", "P": (40.0, 40.0, 40.0), "position": light_position}])
    camera = Camera((0, 0, 9.0), (1, 0, 0), (0, 1, 0), (0, 0, 1), -0.6, 0.6, -0.45, 0.45, 64, 48, d=1.0)
    settings = Settings(samples=samples)
    with_ball = glass_scene(centres, radii, ior=1.0, transmission=[1.0] + [0.0] * 12, kd=kd, lights=lights,
                            ambient=(0.05, 0.05, 0.05), background=(0.2, 0.3, 0.4))
    without = SceneData(Shapes.spheres(centres[1:], radii[1:]), Materials(kd=kd[1:]), lights,
                        ambient=(0.05, 0.05, 0.05), background=(0.2, 0.3, 0.4))
    a = render(camera, with_ball, settings).rgba
    b = render(camera, without, settings, outputs=("position", "object_index")).rgba
    # Every sample's surface point, from the scene without the ball (its rays are the same).
    from raytrace_addon.core.camera import pixel_rays
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, samples)
    hit = nearest_hit(without.shapes, rays)
    shadowed = np.zeros(len(rays), dtype=bool)
    met = hit.hit
    shadowed[met] = segment_meets_ball(hit.position[met], np.broadcast_to(light_position, (met.sum(), 3)),
                                       centres[0], radii[0] * (1 + 1e-9))
    clear = ~shadowed.reshape(camera.ny, camera.nx, samples * samples).any(axis=2)
    assert clear.sum() > 0.5 * clear.size and (~clear).sum() > 20  # both kinds of pixel are there
    # Behind the ball, in front of it and beside it.
    np.testing.assert_array_max_ulp(a[clear], b[clear], maxulp=1)
    assert not np.allclose(a[~clear], b[~clear])  # the ball's full shadow: Cycles' shadow rays stop at glass


# --- Whitted's two rays in the integrator -------------------------------------


def centre_pixel(scene, settings):
    camera = Camera((0, 0, 5.0), (1, 0, 0), (0, 1, 0), (0, 0, 1), -0.01, 0.01, -0.01, 0.01, 1, 1,
                    projection=ORTHOGRAPHIC)
    return render(camera, scene, settings).rgba[0, 0, :3].astype(np.float64)


@pytest.mark.parametrize("w", [1.0, 0.6])
def test_through_the_centre_of_a_tinted_ball(w):
    """The centre ray of a ball of transmission w, tint kt, diffuse kd in ambient Ia before a background B,
    reflections off: L = kd Ia + w (1 - F) kt (kd Ia + w (1 - F) kt B) (the second kd Ia: the
    inside of the surface where the ray leaves), F = ((n - 1)/(n + 1))^2."""
    kt, kd, ia, background, ior = np.array([1.0, 0.6, 0.3]), np.full(3, 0.2) * (1 - w), np.full(3, 0.5), \
        np.array([0.9, 0.8, 0.7]), 1.5
    scene = glass_scene([(0, 0, 0)], [1.0], ior=ior, transmission=w, kt=kt, kd=[kd], ambient=ia, background=background)
    F = ((ior - 1) / (ior + 1)) ** 2
    expected = kd * ia + w * (1 - F) * kt * (kd * ia + w * (1 - F) * kt * background)
    np.testing.assert_allclose(centre_pixel(scene, Settings(reflection_depth=0)), expected, rtol=EPS32)


def test_reflection_and_transmission_depths():
    """Through the centre, every path ends in the background B. At most two reflections: reflected
    at the entry F; straight through (1 - F)^2; reflected once inside and out where it came in
    (1 - F)^2 F; twice inside and out of the far side (1 - F)^2 F^2. A transmission depth of 1
    stops the ray inside the ball (black), of 0 at its surface."""
    B, ior = np.array([0.9, 0.8, 0.7]), 1.5
    F = ((ior - 1) / (ior + 1)) ** 2
    scene = glass_scene([(0, 0, 0)], [1.0], ior=ior, background=B)
    got = centre_pixel(scene, Settings(reflection_depth=2))
    expected = F * B + (1 - F) ** 2 * (1 + F + F ** 2) * B
    np.testing.assert_allclose(got, expected, rtol=4 * EPS32)
    np.testing.assert_allclose(centre_pixel(scene, Settings(reflection_depth=0, transmission_depth=1)), 0.0)
    np.testing.assert_allclose(centre_pixel(scene, Settings(reflection_depth=1, transmission_depth=0)), F * B,
                               rtol=4 * EPS32)


def test_total_internal_reflection_in_the_integrator():
    """A ray inside the glass meeting its surface beyond the critical angle is reflected whole:
    one ray goes on, weight kr = 1, none refracted."""
    ior = 1.5
    scene = glass_scene([(0, 0, 0)], [1.0], ior=ior)
    angle = math.asin(1 / ior) + 0.05
    # From inside, towards the surface point (0, 0, 1) at `angle` to its normal.
    target = np.array([0.0, 0.0, 1.0])
    d = np.array([[math.sin(angle), 0.0, math.cos(angle)]])
    rays = Rays(target - 0.5 * d, d, np.zeros(1), np.full(1, np.inf))
    hit = nearest_hit(scene.shapes, rays)
    np.testing.assert_allclose(hit.position[0], target, atol=1e-12)
    zero = np.zeros(1, dtype=int)
    bounce, _, weight, to_row, depth, transmissions = secondary_bounces(
        scene, Settings(), hit.position, d, -hit.normal, hit.normal, hit.object_index, np.array([False]), zero, zero)
    assert len(bounce) == 1 and depth[0] == 1 and transmissions[0] == 0
    np.testing.assert_array_equal(weight, [[1.0, 1.0, 1.0]])


def test_no_glass_costs_nothing(monkeypatch):
    """A scene without glass (or mirrors) never computes a refraction nor gathers secondary rays."""
    refractions = counting(monkeypatch, integrator, "refraction")
    bounces = counting(monkeypatch, integrator, "secondary_bounces")
    scene = SceneData(Shapes.spheres([(0, 0, 0)], [1.0]), Materials(kd=[(0.5, 0.5, 0.5)]), ambient=(1, 1, 1))
    centre_pixel(scene, Settings())
    assert not refractions and not bounces
    centre_pixel(glass_scene([(0, 0, 0)], [1.0]), Settings())
    assert refractions and bounces


def test_each_depth_is_one_batch(monkeypatch):
    """Reflected and refracted rays of one depth are intersected together: one nearest_hit call per depth."""
    calls = []
    original = Aggregate.hits_only

    def counting_nearest(self, rays, *args, **kwargs):
        if not isinstance(rays, CameraRays):
            calls.append(len(rays))
        return original(self, rays, *args, **kwargs)

    monkeypatch.setattr(Aggregate, "hits_only", counting_nearest)
    scene = glass_scene([(0, 0, 0)], [1.0], background=(1, 1, 1))
    centre_pixel(scene, Settings(reflection_depth=1, transmission_depth=2))
    # Depth 1: reflection + refraction (2 rays); depth 2: the inner ray's reflection and refraction;
    # depth 3: that inner reflection meets the entry side, refracts out (its one reflection is spent).
    assert calls == [2, 2, 1]


def test_explain_follows_the_reflected_and_the_refracted_ray():
    """The explained terms of a glass pixel add up to the renderer's colour, and name both rays:
    the reflected one weighted F, the refracted one 1 - F (kt = 1), F the exact Fresnel of its angle."""
    from raytrace_addon.core.explain import explain_pixel, format_explanation

    centres = [(0.0, 0.0, 0.0), (0.0, 0.0, -6.0)]
    materials = Materials(kd=[(0, 0, 0), (0.9, 0.2, 0.1)], transmission=[1.0, 0.0], ior=1.5)
    scene = SceneData(Shapes.spheres(centres, [1.0, 2.0]), materials, ambient=(1, 1, 1), background=(0.1, 0.2, 0.3))
    camera = Camera((0, 0, 5.0), (1, 0, 0), (0, 1, 0), (0, 0, 1), -0.2, 0.2, -0.2, 0.2, 9, 9, d=1.0)
    ex = explain_pixel(camera, scene, 5, 4)
    shading = ex["shading"]
    kinds = [b["kind"] for b in shading["bounces"]]
    assert kinds == ["reflected", "refracted"]
    F = shading["glass"]["F"]
    d = np.array(ex["ray_direction_unit"])
    n = np.array(shading["n"])
    _, expected_F = refraction(d[None], n[None], np.array([1.5]))
    assert F == pytest.approx(expected_F[0], rel=1e-12)
    np.testing.assert_allclose(shading["bounces"][0]["weight"], [F] * 3, rtol=1e-12)
    np.testing.assert_allclose(shading["bounces"][1]["weight"], [1 - F] * 3, rtol=1e-12)
    np.testing.assert_allclose(ex["colour"], ex["renderer_colour"], rtol=1e-12)
    np.testing.assert_allclose(ex["colour"], ex["pixel_colour"], rtol=EPS32)
    text = format_explanation(ex)
    assert "refracted: t = (d + cos_i n) / eta - cos_t n" in text and "Fresnel F" in text
