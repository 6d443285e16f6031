"""Scene kinds the benchmark's families do not build, each checked against the reference and timed.

    python -m raytrace_addon.bench.sweep [--size NX NY] [--repeats N] [--only NAME ...]

Each kind is core objects only (no bpy): a camera, a SceneData and Settings. It is
rendered by core.render (its settings, 2 threads) and by the plain loop of
core.reference (every shape against every ray, the same integrator), and the two
are compared pixel by pixel: rgba, and the pixel-centre distance and object_index
(the renderer's passes against nearest_hit of the centre rays). Nothing looser than
equality is expected: the renderer's paths choose which pairs to test and decide
each by the reference's arithmetic (tests/core/test_reference.py); float32 textbook
silhouettes are the one known exception (a coin flip, tests/core/test_fast_paths.py),
shown and not counted. Each render is timed as wall time with the kind's settings
(2 threads) and as CPU time with 1 thread (medians of --repeats), per pixel and per
traced ray (camera, shadow and secondary rays, counted at the aggregate), beside the
benchmark's families rendered at the same size, with the ratios to the worst family.
Exit status 1 if any kind differs from the reference.
"""

import argparse
import math
import os
import time
from dataclasses import replace

import numpy as np

from ..core import Camera, Lights, Materials, SceneData, Settings, Shapes, TileTracer, look_at, render
from ..core.camera import ORTHOGRAPHIC, pixel_rays
from ..core.reference import reference_render
from ..core.spheres import nearest_hit
from .scenes import bench_scene

GROUND = 1000.0
WORLD = (0.1, 0.12, 0.16)


def lens_camera(e, target, nx, ny, d=50.0 / 36.0, up=(0.0, 0.0, 1.0), **kwargs):
    """A camera of window width 1 at distance d (lens / sensor width) looking from e at target."""
    u, v, w = look_at(e, target, up)
    half_h = 0.5 * ny / nx
    return Camera(e, u, v, w, -0.5, 0.5, -half_h, half_h, nx, ny, d=d, **kwargs)


def ground_field(n=24, seed=11, ground=True, radius=(0.3, 0.7)):
    """n spheres scattered on a ground sphere (radius GROUND), index 0 the ground: centres, radii."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-5.0, 5.0, (n, 2))
    radii = rng.uniform(*radius, n)
    centres = np.column_stack((xy, radii))
    if not ground:
        return centres, radii
    return np.vstack(([0.0, 0.0, -GROUND], centres)), np.r_[GROUND, radii]


def plain_materials(n, seed=12, ks=0.3):
    rng = np.random.default_rng(seed)
    return Materials(rng.uniform(0.2, 0.9, (n, 3)), ks=np.full((n, 3), ks), p=np.full(n, 40.0))


def field_view(nx, ny):
    return lens_camera((0.0, -13.0, 6.0), (0.0, 0.0, 0.5), nx, ny, clip_start=0.1, clip_end=3000.0)


def lit_field(lights, nx, ny, **field):
    centres, radii = ground_field(**field)
    data = SceneData(Shapes.spheres(centres, radii), plain_materials(len(radii)), Lights.from_list(lights),
                     ambient=WORLD, background=WORLD)
    return field_view(nx, ny), data


def ring_of_points(m, P_total=100.0):
    angle = 2.0 * np.pi * np.arange(m) / m
    return [{"kind": "POINT", "P": (P_total / m,) * 3, "position": (6.0 * math.cos(a), 6.0 * math.sin(a), 3.0 + (k % 3))}
            for k, a in enumerate(angle)]


def many_suns(m):
    rng = np.random.default_rng(13)
    directions = rng.normal(size=(m, 3))
    directions[:, 2] = -np.abs(directions[:, 2]) - 0.3  # all shine downwards
    return [{"kind": "SUN", "P": (1.5 / m,) * 3, "direction": tuple(d)} for d in directions]


def soft_lights():
    return [{"kind": "SPOT", "P": (40.0,) * 3, "position": (2.0, -3.0, 7.0), "direction": (-0.2, 0.3, -1.0),
             "spot_cos": math.cos(math.radians(35)), "spot_blend": 0.2, "radius": 0.8},
            {"kind": "AREA", "P": (30.0,) * 3, "position": (-3.0, 1.0, 6.0), "direction": (0.3, 0.0, -1.0),
             "axis_u": (1.2, 0.0, 0.36), "axis_v": (0.0, 0.8, 0.0)},
            {"kind": "AREA", "P": (15.0,) * 3, "position": (3.0, 3.0, 5.0), "direction": (0.0, 0.0, -1.0),
             "axis_u": (0.7, 0.0, 0.0), "axis_v": (0.0, 0.7, 0.0), "ellipse": True},
            {"kind": "POINT", "P": (10.0,) * 3, "position": (0.0, -6.0, 4.0), "radius": 0.5, "lamp_disk": True},
            {"kind": "SUN", "P": (0.3,) * 3, "direction": (0.4, 0.5, -0.8), "angle": math.radians(8)}]


SUN_AND_LAMP = [{"kind": "SUN", "P": (0.9, 0.9, 0.85), "direction": (-0.4, 0.5, -0.75)},
                {"kind": "POINT", "P": (120.0,) * 3, "position": (3.0, -4.0, 6.0)}]


def sky_dome(nx, ny):
    """A sphere of radius 500 round everything, the camera inside it: every camera ray starts inside a shape.
    The camera looks level, so the dome fills the top of the picture."""
    _, data = lit_field(SUN_AND_LAMP, nx, ny)
    camera = lens_camera((0.0, -13.0, 2.0), (0.0, 0.0, 1.5), nx, ny, clip_start=0.1, clip_end=3000.0)
    shapes = Shapes.spheres(np.vstack((data.shapes.centre, [0.0, 0.0, 0.0])), np.r_[data.shapes.radius, 500.0])
    m = data.materials
    n = len(shapes)
    # The dome lets the sun through (it casts no shadow), as a sky sphere would be set up.
    materials = Materials(np.vstack((m.kd, [0.3, 0.5, 0.9])), np.vstack((m.ks, [0.0, 0.0, 0.0])), np.r_[m.p, 1.0])
    casts = np.ones(n, dtype=bool)
    casts[-1] = False
    return camera, SceneData(shapes, materials, data.lights, ambient=WORLD, background=WORLD, casts_shadow=casts)


def nested_glass(nx, ny):
    """Glass inside glass, and a diffuse ball inside a glass ball, with a mirror beside them."""
    centres = [(0.0, 0.0, -GROUND), (-1.6, 0.0, 1.5), (-1.6, 0.0, 1.5), (-1.6, 0.2, 1.5), (1.6, 0.0, 1.5),
               (1.6, 0.0, 1.3), (0.0, 2.5, 1.0)]
    radii = [GROUND, 1.5, 1.0, 0.4, 1.5, 0.6, 1.0]
    n = len(radii)
    transmission = np.array([0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0])
    ior = np.array([1.5, 1.5, 1.33, 1.8, 1.45, 1.5, 1.5])
    kd = np.array([(0.5, 0.5, 0.45), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0.8, 0.2, 0.1), (0, 0, 0)])
    km = np.zeros((n, 3))
    km[-1] = 0.85
    materials = Materials(kd, ks=np.full((n, 3), 0.04 * 126.0), p=np.full(n, 1000.0), km=km,
                          transmission=transmission, ior=ior)
    data = SceneData(Shapes.spheres(centres, radii), materials, Lights.from_list(SUN_AND_LAMP),
                     ambient=WORLD, background=(0.5, 0.7, 1.0))
    camera = lens_camera((0.0, -9.0, 3.0), (0.0, 0.0, 1.2), nx, ny, clip_start=0.1, clip_end=3000.0)
    return camera, data


def inside_glass(nx, ny):
    """The camera inside the left glass ball of nested_glass (between its outer and inner balls)."""
    _, data = nested_glass(nx, ny)
    camera = lens_camera((-1.6, -1.25, 1.5), (1.6, 0.0, 1.3), nx, ny, d=0.6, clip_start=0.01, clip_end=3000.0)
    return camera, data


def mixed_sizes(nx, ny):
    """Radii from 0.01 to 100 (log-uniform) in one scene: tiny beads beside a planet-sized ball."""
    rng = np.random.default_rng(14)
    n = 300
    radii = np.exp(rng.uniform(math.log(0.01), math.log(3.0), n))
    centres = np.column_stack((rng.uniform(-6, 6, n), rng.uniform(-6, 6, n), radii + rng.uniform(0, 2, n)))
    centres = np.vstack((centres, [(0.0, 140.0, 60.0), (-30.0, 60.0, 10.0)]))
    radii = np.r_[radii, 100.0, 20.0]
    n = len(radii)
    data = SceneData(Shapes.spheres(centres, radii), plain_materials(n), Lights.from_list(SUN_AND_LAMP),
                     ambient=WORLD, background=WORLD)
    return field_view(nx, ny), data


def ellipsoids(nx, ny):
    """The field's spheres as rotated, non-uniformly scaled ellipsoids (axes 1 : 0.3 .. 1 : 2.5)."""
    rng = np.random.default_rng(15)
    centres, radii = ground_field(n=40, ground=False)
    rotations = np.linalg.qr(rng.normal(size=(len(radii), 3, 3)))[0]
    scales = radii[:, None] * rng.uniform(0.3, 2.5, (len(radii), 3))
    matrices = rotations * scales[:, None, :]
    ground = Shapes.spheres([(0.0, 0.0, -GROUND)], [GROUND])
    shapes = Shapes(np.vstack((ground.centre, centres)), np.concatenate((ground.matrix, matrices)))
    km = np.zeros((len(shapes), 3))
    km[1::5] = 0.7
    m = plain_materials(len(shapes))
    data = SceneData(shapes, replace(m, km=km), Lights.from_list(SUN_AND_LAMP), ambient=WORLD, background=WORLD)
    return field_view(nx, ny), data


def orthographic(nx, ny):
    camera, data = lit_field(SUN_AND_LAMP, nx, ny)
    half_h = 7.0 * ny / nx
    return replace(camera, projection=ORTHOGRAPHIC, l=-7.0, r=7.0, b=-half_h, t=half_h), data


def far_long_lens(nx, ny):
    """The field from 2 km away through a 4000 mm lens (d = 4000 / 36): a narrow, deep view."""
    _, data = lit_field(SUN_AND_LAMP, nx, ny)
    return lens_camera((0.0, -1800.0, 870.0), (0.0, 0.0, 0.5), nx, ny, d=4000.0 / 36.0, clip_start=0.1,
                       clip_end=5000.0), data


def around_the_camera(nx, ny):
    """Spheres behind the camera, round it, and straddling the near clipping plane (clip_start 1)."""
    rng = np.random.default_rng(16)
    e = np.array([0.0, -8.0, 2.0])
    camera = lens_camera(e, (0.0, 0.0, 1.0), nx, ny, clip_start=1.0, clip_end=60.0)
    forward = -camera.w
    behind = e - forward * rng.uniform(0.5, 6.0, (20, 1)) + rng.normal(scale=1.5, size=(20, 3))
    # Centres at depth 0.6 .. 1.4 across the view, radii 0.3 .. 0.8: the plane at depth 1 cuts them.
    depth = rng.uniform(0.6, 1.4, 12)
    across = rng.uniform(-0.4, 0.4, (12, 2)) * depth[:, None]
    near = e + depth[:, None] * forward + across[:, :1] * camera.u + across[:, 1:] * camera.v
    centres, radii = ground_field(n=15)
    centres = np.vstack((centres, behind, near))
    radii = np.r_[radii, rng.uniform(0.2, 1.0, 20), rng.uniform(0.3, 0.8, 12)]
    data = SceneData(Shapes.spheres(centres, radii), plain_materials(len(radii)), Lights.from_list(SUN_AND_LAMP),
                     ambient=WORLD, background=WORLD)
    return camera, data


def thin_sheet(nx, ny, n=10000):
    """n spheres of radius 0.02 in a sheet 0.1 thick, tilted to the view, over a ground."""
    rng = np.random.default_rng(17)
    x, y = rng.uniform(-5, 5, n), rng.uniform(-5, 5, n)
    z = 1.5 + 0.3 * x / 5 + rng.uniform(-0.05, 0.05, n)
    centres = np.vstack(([0.0, 0.0, -GROUND], np.column_stack((x, y, z))))
    radii = np.r_[GROUND, np.full(n, 0.02)]
    data = SceneData(Shapes.spheres(centres, radii), plain_materials(n + 1), Lights.from_list(SUN_AND_LAMP),
                     ambient=WORLD, background=WORLD)
    return field_view(nx, ny), data


def mirror_hall(nx, ny):
    """Two rows of mirror spheres facing each other and a mirror ball between: rays bounce to the depth limit."""
    rows = np.arange(-3, 4) * 2.2
    centres = np.vstack(([0.0, 0.0, -GROUND], np.column_stack((np.full(7, -2.2), rows, np.full(7, 1.0))),
                         np.column_stack((np.full(7, 2.2), rows, np.full(7, 1.0))), [(0.0, 0.0, 1.0)]))
    radii = np.r_[GROUND, np.full(14, 1.0), 0.8]
    n = len(radii)
    km = np.full((n, 3), 0.9)
    km[0] = 0.0
    kd = np.where(km > 0, 0.0, 0.5)
    kd[-1] = (0.2, 0.1, 0.0)
    materials = Materials(kd, ks=np.where(km > 0, 0.9 * 126.0, 0.0), p=np.full(n, 1000.0), km=km)
    data = SceneData(Shapes.spheres(centres, radii), materials, Lights.from_list(SUN_AND_LAMP),
                     ambient=WORLD, background=(0.4, 0.6, 0.9))
    camera = lens_camera((0.0, -9.0, 1.4), (0.0, 0.0, 1.0), nx, ny, clip_start=0.1, clip_end=3000.0)
    return camera, data


DEEP = Settings(reflection_depth=16)
KINDS = {
    "points 8": (lambda nx, ny: lit_field(ring_of_points(8), nx, ny), Settings()),
    "points 32": (lambda nx, ny: lit_field(ring_of_points(32), nx, ny), Settings()),
    "suns 8": (lambda nx, ny: lit_field(many_suns(8), nx, ny), Settings()),
    "suns 32": (lambda nx, ny: lit_field(many_suns(32), nx, ny), Settings()),
    "soft 2x2": (lambda nx, ny: lit_field(soft_lights(), nx, ny), Settings(samples=2)),
    "soft 3x3": (lambda nx, ny: lit_field(soft_lights(), nx, ny), Settings(samples=3)),
    "soft 3x3 f32": (lambda nx, ny: lit_field(soft_lights(), nx, ny), Settings(samples=3, dtype="float32")),
    "soft 2x2 f32 textbook": (lambda nx, ny: lit_field(soft_lights(), nx, ny),
                              Settings(samples=2, dtype="float32", method="textbook")),
    "sky dome": (sky_dome, Settings()),
    "sky dome textbook": (sky_dome, Settings(method="textbook")),
    "nested glass": (nested_glass, Settings()),
    "nested glass 3x3": (nested_glass, Settings(samples=3)),
    "inside glass": (inside_glass, Settings()),
    "inside glass f32": (inside_glass, Settings(dtype="float32")),
    "sizes 0.01-100": (mixed_sizes, Settings()),
    "sizes f32": (mixed_sizes, Settings(dtype="float32")),
    "sizes f32 textbook": (mixed_sizes, Settings(dtype="float32", method="textbook")),
    "ellipsoids": (ellipsoids, Settings()),
    "ellipsoids f32": (ellipsoids, Settings(dtype="float32")),
    "ellipsoids f32 textbook": (ellipsoids, Settings(dtype="float32", method="textbook")),
    "orthographic": (orthographic, Settings()),
    "orthographic 2x2": (orthographic, Settings(samples=2)),
    "far long lens": (far_long_lens, Settings()),
    "far long lens textbook": (far_long_lens, Settings(method="textbook")),
    "around camera": (around_the_camera, Settings()),
    "around camera 3x3": (around_the_camera, Settings(samples=3)),
    "sheet 10000": (thin_sheet, Settings()),
    "sheet 10000 f32 textbook": (thin_sheet, Settings(dtype="float32", method="textbook")),
    "mirror hall 16": (mirror_hall, DEEP),
    "mirror hall 16 f32": (mirror_hall, replace(DEEP, dtype="float32")),
    "transparent 3x3": (around_the_camera, Settings(samples=3, transparent=True)),
    "transparent glass 2x2": (nested_glass, Settings(samples=2, transparent=True)),
}
FAMILY_SCENES = (("field", 100), ("volume", 100), ("mirrors", 100), ("weekend", 11))


def reference_passes(camera, scene, settings):
    """What the reference loop gives a pixel: rgba, and the centre ray's distance and object_index."""
    colour = reference_render(camera, scene, settings)
    k = settings.samples
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, k)
    hit = nearest_hit(scene.shapes, rays, settings.root_method, settings.dtype)
    covered = hit.hit.reshape(camera.ny, camera.nx, k * k).mean(axis=2)
    alpha = covered if settings.transparent else np.ones(covered.shape)
    rgba = np.dstack((colour, alpha)).astype(np.float32)
    if k % 2:
        centre = (k * k) // 2
        distance = hit.distance.reshape(camera.ny, camera.nx, k * k)[..., centre]
        index = hit.object_index.reshape(camera.ny, camera.nx, k * k)[..., centre]
    else:
        centre_hit = nearest_hit(scene.shapes, pixel_rays(camera, 0, camera.nx, 0, camera.ny, 1),
                                 settings.root_method, settings.dtype)
        distance = centre_hit.distance.reshape(camera.ny, camera.nx)
        index = centre_hit.object_index.reshape(camera.ny, camera.nx)
    return rgba, distance, index


def timed_render(camera, scene, settings, repeats):
    """The render (with distance and object_index) and its median wall time over `repeats` runs."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = render(camera, scene, settings, outputs=("distance", "object_index"))
        times.append(time.perf_counter() - start)
    return result, float(np.median(times))


def counted_render(camera, scene, settings, repeats):
    """Median CPU seconds of a 1-thread render, and the rays it traced per pixel (nearest-hit
    and shadow rays: every batch the tracer's aggregate is asked about)."""
    times, rays = [], 0
    for _ in range(repeats):
        tracer = TileTracer(camera, scene, replace(settings, threads=1, processes=False))  # counted here
        asked = {"hits_only": 0, "occluded": 0}
        for name in asked:
            def counting(batch, skip=None, answer=getattr(tracer.aggregate, name), name=name):
                asked[name] += len(batch)
                return answer(batch, skip)
            setattr(tracer.aggregate, name, counting)  # the integrator asks the same instance
        start = time.process_time()
        for _ in tracer.run():
            pass
        times.append(time.process_time() - start)
        rays = sum(asked.values())
    return float(np.median(times)), rays / (camera.nx * camera.ny)


def compare(result, expected):
    """Pixels that differ from the reference: (rgba, distance, object_index) counts and the largest rgba gap."""
    rgba, distance, index = expected
    rgba_off = (result.rgba != rgba).any(axis=2)
    same_distance = (result.distance == distance) | (np.isinf(result.distance) & np.isinf(distance))
    gap = float(np.abs(result.rgba - rgba).max()) if rgba_off.any() else 0.0
    return int(rgba_off.sum()), int((~same_distance).sum()), int((result.object_index != index).sum()), gap


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m raytrace_addon.bench.sweep", description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, nargs=2, default=(160, 90), metavar=("NX", "NY"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--only", nargs="*", default=None, help="kinds to run (names as printed)")
    parser.add_argument("--no-reference", action="store_true", help="time only")
    args = parser.parse_args(argv)
    nx, ny = args.size
    pixels = nx * ny
    print(f"{nx}x{ny}; wall: 2 threads, CPU: 1 thread, medians of {args.repeats}; "
          f"load average {os.getloadavg()[0]:.2f} at start")
    header = (f"{'kind':<24} {'shapes':>6} {'rays/px':>7} {'wall us/px':>10} {'CPU us/px':>9} {'x worst':>7} "
              f"{'CPU ns/ray':>10} {'x worst':>7}")
    print(header + ("" if args.no_reference else f" {'rgba':>5} {'dist':>5} {'index':>5} {'max gap':>8}"))
    rows = [(f"{family} {n}", None) for family, n in FAMILY_SCENES] + list(KINDS.items())
    worst_pixel = worst_ray = None
    failures = 0
    for name, entry in rows:
        if entry is None:
            family, n = name.split()
            bench = bench_scene(family, int(n), nx, ny)
            camera, scene, settings = bench.camera, bench.data, Settings()
        else:
            if args.only and name not in args.only:
                continue
            build, settings = entry
            camera, scene = build(nx, ny)
        result, wall = timed_render(camera, scene, settings, args.repeats)
        cpu, rays_per_pixel = counted_render(camera, scene, settings, args.repeats)
        per_pixel, per_ray = cpu / pixels, cpu / (pixels * rays_per_pixel)
        if entry is None:  # a family: the yardsticks are the worst family's costs
            worst_pixel, worst_ray = max(worst_pixel or 0.0, per_pixel), max(worst_ray or 0.0, per_ray)
        row = (f"{name:<24} {len(scene.shapes):>6} {rays_per_pixel:>7.1f} {1e6 * wall / pixels:>10.2f} "
               f"{1e6 * per_pixel:>9.2f} {per_pixel / worst_pixel:>7.2f} {1e9 * per_ray:>10.0f} {per_ray / worst_ray:>7.2f}")
        if not args.no_reference and entry is not None:
            counts = compare(result, reference_passes(camera, scene, settings))
            # Float32 textbook silhouettes are a coin flip between the grid's and the per-ray
            # evaluation of the cancelling discriminant (tests/core/test_fast_paths.py): shown, not counted.
            coin_flips = settings.dtype is np.float32 and settings.method == "textbook"
            failures += any(counts[:3]) and not coin_flips
            row += f" {counts[0]:>5} {counts[1]:>5} {counts[2]:>5} {counts[3]:>8.2g}"
            row += " (silhouette coin flips)" if coin_flips and any(counts[:3]) else ""
        print(row, flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end; kinds differing from the reference: {failures}")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
