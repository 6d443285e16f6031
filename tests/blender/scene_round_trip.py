"""Checks that a Blender scene built from core objects (blender/build.py) reads back as them.

The bounds are Blender's float32 storage, derived once here for every builder user (the demo,
the benchmark's families): U is float32's unit roundoff, epsilon a mesh's largest vertex error.
"""

import bpy
import numpy as np

from raytrace_addon.core.shading import SUN

# Unit roundoff of float32: storing a float64 value in Blender's float32 moves it by at most U relative.
U = 2.0 ** -24
# Blender keeps an object's rotation as float32 Euler angles: matrix_world is decomposed
# (atan2, angle off by <= 3 pi U absolute) and rebuilt from float32 sines and cosines of
# three angles (<= 3 x 3 pi U from the angles, plus <= 3 ulps of products): <= 32 U per entry.
ROTATION_BOUND = 32 * U


def in_core_order(reading, data):
    """Indices of reading's shapes in the core scene's order (the depsgraph has its own)."""
    assert sorted(reading.data.names) == sorted(data.names)
    where = {name: k for k, name in enumerate(reading.data.names)}
    return np.array([where[name] for name in data.names])


def vertex_error(mesh):
    """epsilon: the largest | |v| - 1 | of a unit UV sphere's float32 vertices (Blender's generator)."""
    co = np.empty(3 * len(mesh.vertices), dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    return float(np.abs(np.linalg.norm(co.reshape(-1, 3).astype(np.float64), axis=1) - 1.0).max())


def assert_shapes_round_trip(reading, data):
    """Vertices lie within epsilon of the unit sphere (measured on the mesh: 8.6 U at 64 x 32). The
    least-squares centre c moves by (sum n n^T)^-1 sum e_i n_i: per axis at most
    epsilon mean|n_k| / mean n_k^2 <= 1.7 epsilon for a UV sphere's vertices, so |c| <= 3 epsilon;
    the radius (largest |v - c|) by <= epsilon + |c| = 4 epsilon. matrix_world of an unrotated
    object is its float32 scale and location (one rounding each). So, with M the core matrix
    and t its centre: |matrix error| <= (4 epsilon + U) |M| and |centre error| <= 3 epsilon |M| + U |t|."""
    order = in_core_order(reading, data)
    shapes = reading.data.shapes
    errors = {}
    for k, name in enumerate(data.names[:len(data.shapes)]):
        mesh = bpy.data.objects[name].data
        if mesh.name not in errors:
            errors[mesh.name] = vertex_error(mesh)
        epsilon = errors[mesh.name]
        size = np.abs(data.shapes.matrix[k]).max()
        centre_error = np.abs(shapes.centre[order[k]] - data.shapes.centre[k]).max()
        matrix_error = np.abs(shapes.matrix[order[k]] - data.shapes.matrix[k]).max()
        assert centre_error <= 3 * epsilon * size + U * np.abs(data.shapes.centre[k]).max(), name
        assert matrix_error <= (4 * epsilon + U) * size, name
    np.testing.assert_array_equal(shapes.is_sphere[order[:len(data.shapes)]], data.shapes.is_sphere)
    assert_solids_round_trip(reading, data)


def assert_solids_round_trip(reading, data):
    """A solid is built as a mesh of its world-space float32 corners (build.solid_mesh) and read back
    from them: each plane's normal and offset within 8 U of the solid's scale (its corners' rounding
    over its extent), a flat one's either way up."""
    got, want = reading.data.solids, data.solids
    assert len(got) == len(want)
    for s in range(len(want)):
        scale = np.abs(want.triangles_of(s)).max()
        (n_got, h_got), (n_want, h_want) = got.planes(s), want.planes(s)
        assert got.kind[s] == want.kind[s] and len(h_got) == len(h_want)
        sign = np.sign(np.sum(n_got * n_want, axis=1))[:, None]
        assert np.abs(sign * n_got - n_want).max() <= 8 * U and np.abs(sign[:, 0] * h_got - h_want).max() <= 8 * U * scale


def assert_materials_round_trip(reading, data):
    """Each Principled socket is one float32 rounding (U relative) of the inverted value.
    kd = B (1 - m) (1 - transmission): <= 2 U |B| (3 U with transmission); km = m (1 - roughness) B:
    <= 3 U |B|; p + 2 = 2 / roughness^4: <= 4.01 U (p + 2); ks = ((1 - m) F0 + m B) (p + 8) / 8
    with F0, B, m and (p + 8) each within 4.01 U: <= 7 U (ks + B (p + 8) / 8) (glass: its F0 from
    the float32 IOR, the same order). Glass: transmission and IOR one rounding each (U), its tint
    kt the base colour (U |B|), its reflection white (exact)."""
    order = in_core_order(reading, data)
    got, want = reading.data.materials, data.materials
    for k, name in enumerate(data.names):
        material = bpy.data.objects[name].material_slots[0].material
        node = next(n for n in material.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
        base = np.abs(np.array(node.inputs["Base Color"].default_value[:3])).max()
        i = order[k]
        p = want.p[k]
        assert np.abs(got.kd[i] - want.kd[k]).max() <= (3 if want.transmission[k] > 0 else 2) * U * base, name
        assert np.abs(got.km[i] - want.km[k]).max() <= 3 * U * base, name
        assert abs(got.p[i] - p) <= 4.01 * U * (p + 2), name
        assert np.abs(got.ks[i] - want.ks[k]).max() <= 7 * U * (want.ks[k].max() + base * (p + 8) / 8), name
        assert abs(got.transmission[i] - want.transmission[k]) <= U * want.transmission[k], name
        if want.transmission[k] > 0:
            assert abs(got.ior[i] - want.ior[k]) <= U * want.ior[k], name
            assert np.abs(got.kt[i] - want.kt[k]).max() <= U * base, name
            np.testing.assert_array_equal(got.kr[i], want.kr[k])


def assert_lights_and_world_round_trip(reading, data):
    """A light's P = colour x power x factor: <= 2 U of its largest component (3 U with float64's
    rounding); a sun's direction: the float32 rotation (ROTATION_BOUND); a point light's position:
    U; the world colour: U."""
    lights, expected = reading.data.lights, data.lights
    assert sorted(lights.kind) == sorted(expected.kind)
    for k in range(len(expected)):
        (j,) = np.flatnonzero(lights.kind == expected.kind[k])
        assert np.abs(lights.P[j] - expected.P[k]).max() <= 3 * U * expected.P[k].max()
        if expected.kind[k] == SUN:
            assert np.abs(lights.direction[j] - expected.direction[k]).max() <= ROTATION_BOUND
        else:
            assert np.abs(lights.position[j] - expected.position[k]).max() <= U * np.abs(expected.position[k]).max()
    for world, core_world in ((reading.data.ambient, data.ambient), (reading.data.background, data.background)):
        assert np.abs(world - core_world).max() <= U * core_world.max()


def assert_camera_round_trip(reading, camera, data):
    """e: the float32 location (U |e|); u, v, w: the float32 rotation, normalised
    (ROTATION_BOUND); l, r, b, t: the same float64 arithmetic on nx, ny as the core camera's
    window of width 1 (exact); d = lens / sensor with lens = d x 36 stored in float32 (U d).
    Clipping: the camera's own, stored in float32 (U), or, for a camera that clips nothing,
    a range that leaves every shape whole."""
    got = reading.camera
    assert (got.nx, got.ny, got.projection) == (camera.nx, camera.ny, camera.projection)
    assert np.all(np.abs(got.e - camera.e) <= U * np.abs(camera.e))
    for axis in "uvw":
        assert np.abs(getattr(got, axis) - getattr(camera, axis)).max() <= ROTATION_BOUND, axis
    assert (got.l, got.r, got.b, got.t) == (camera.l, camera.r, camera.b, camera.t)
    assert abs(got.d - camera.d) <= U * camera.d
    if camera.clip_start > 0.0:
        assert abs(got.clip_start - camera.clip_start) <= U * camera.clip_start
        assert abs(got.clip_end - camera.clip_end) <= U * camera.clip_end
    else:
        reach = np.linalg.norm(data.shapes.centre - camera.e, axis=1)
        extent = np.linalg.norm(data.shapes.matrix, ord=2, axis=(1, 2))
        assert got.clip_start < (reach - extent).min() and got.clip_end >= (reach + extent).max()
