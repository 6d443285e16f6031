"""bridge/fitting.py without bpy: which meshes are spheres, and their shape.

The meshes are built here in numpy with Blender's layouts (a UV sphere's poles,
rings and segments; a cylinder's two rings and n-gon caps; a cone's apex; the
icosahedron and its subdivisions), in float64, so the only error in a fit is the
fit's own: 1e-12 relative bounds it (a few float64 operations on numbers of
order 1 to 1e3). Blender's own float32 meshes are tested in
tests/blender/test_sphere_fitting.py.
"""

import itertools
import math

import numpy as np
import pytest

from raytrace_addon.bridge.fitting import (
    MIN_INNER_RADIUS_FRACTION, PRISM_BOUND, MeshArrays, NotASphere, connected_parts, fit_mesh, fit_meshes,
    first_use_numbering, lowest_neighbours_at, lowest_neighbours_sorted, stable_order, world_shapes,
)
from raytrace_addon.bridge import fitting
from raytrace_addon.core.errors import UserError

EXACT = 1e-12


def mesh(vertices, faces, triangles=None):
    """MeshArrays of faces given as vertex lists; n-gons get fan triangles (as Blender's for convex faces)."""
    sizes = np.array([len(f) for f in faces])
    corner_vert = np.concatenate([np.asarray(f) for f in faces])
    tris, tri_faces = None, None
    if sizes.max() > 4:
        tris = np.array([(f[0], f[k], f[k + 1]) for f in faces for k in range(1, len(f) - 1)])
        tri_faces = np.array([i for i, f in enumerate(faces) for _ in range(len(f) - 2)])
    return MeshArrays(np.asarray(vertices, dtype=np.float64), corner_vert, sizes, tris, tri_faces)


def ring(n, z, radius, phase=0.0):
    angle = phase + 2 * np.pi * np.arange(n) / n
    return np.column_stack((radius * np.cos(angle), radius * np.sin(angle), np.full(n, z)))


def uv_sphere(segments, rings, radius=1.0, centre=(0.0, 0.0, 0.0)):
    """Blender's layout: a pole, rings - 1 rings of `segments` vertices, the other pole."""
    lat = np.pi * np.arange(1, rings) / rings
    vertices = [np.array([[0.0, 0.0, radius]])]
    vertices += [ring(segments, radius * np.cos(a), radius * np.sin(a)) for a in lat]
    vertices.append(np.array([[0.0, 0.0, -radius]]))
    v = np.concatenate(vertices) + np.asarray(centre)
    south = len(v) - 1
    idx = lambda r, s: 1 + r * segments + s % segments  # noqa: E731
    faces = [(0, idx(0, s + 1), idx(0, s)) for s in range(segments)]
    faces += [(idx(r, s), idx(r, s + 1), idx(r + 1, s + 1), idx(r + 1, s)) for r in range(rings - 2) for s in range(segments)]
    faces += [(south, idx(rings - 2, s), idx(rings - 2, s + 1)) for s in range(segments)]
    return v, faces


def frustum(n, z_top, r_top, z_bottom, r_bottom):
    """A cylinder (r_top = r_bottom), prism (small n) or frustum: two rings, two n-gon caps."""
    v = np.concatenate((ring(n, z_top, r_top), ring(n, z_bottom, r_bottom)))
    faces = [tuple(range(n)), tuple(range(2 * n - 1, n - 1, -1))]
    faces += [(s, n + s, n + (s + 1) % n, (s + 1) % n) for s in range(n)]
    return v, faces


def cone(n, z_apex, z_base, r_base):
    v = np.concatenate((ring(n, z_base, r_base), [[0.0, 0.0, z_apex]]))
    faces = [tuple(range(n - 1, -1, -1))] + [(s, (s + 1) % n, n) for s in range(n)]
    return v, faces


def icosphere(subdivisions, radius=1.0):
    """The icosahedron (1 subdivision, as Blender counts) and its subdivisions, projected on the sphere."""
    t = (1 + 5 ** 0.5) / 2
    v = np.array([(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
                  (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)], dtype=np.float64)
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
             (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
             (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    v = list(v / np.linalg.norm(v, axis=1)[:, None])
    for _ in range(subdivisions - 1):
        middle, new_faces = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in middle:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                middle[key] = len(v) - 1
            return middle[key]

        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new_faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new_faces
    return np.array(v) * radius, faces


def fit_of(vertices, faces):
    fits = fit_mesh(mesh(vertices, faces))
    assert len(fits) == 1
    return fits[0]


def uv_inner_fraction(segments, rings):
    """d_min of a UV sphere (the formula of docs/scene.md)."""
    c, h = math.cos(math.pi / segments), math.pi / (2 * rings)
    if rings % 2:
        return c * math.cos(h)
    return c * math.cos(h) / math.sqrt(c * c * math.sin(h) ** 2 + math.cos(h) ** 2)


@pytest.mark.parametrize("segments, rings", [(8, 4), (9, 5), (12, 6), (16, 8), (32, 16), (64, 32), (256, 128), (8, 64)])
def test_uv_spheres_from_8_by_4_are_spheres(segments, rings):
    fit = fit_of(*uv_sphere(segments, rings, radius=2.5, centre=(1.0, -2.0, 3.0)))
    assert abs(fit.radius - 2.5) <= EXACT * 2.5
    np.testing.assert_allclose(fit.centre, (1.0, -2.0, 3.0), atol=EXACT * 5)
    assert fit.inner_radius_fraction == pytest.approx(uv_inner_fraction(segments, rings), rel=1e-12)
    assert fit.inner_radius_fraction >= uv_inner_fraction(8, 4) * (1 - EXACT) > MIN_INNER_RADIUS_FRACTION


@pytest.mark.parametrize("subdivisions", [1, 2, 3, 4])
def test_ico_spheres_are_spheres(subdivisions):
    fit = fit_of(*icosphere(subdivisions, radius=3.0))
    assert abs(fit.radius - 3.0) <= EXACT * 3.0
    if subdivisions == 1:  # the icosahedron: inradius / circumradius
        assert fit.inner_radius_fraction == pytest.approx(math.sqrt((5 + 2 * math.sqrt(5)) / 15), rel=1e-12)


def test_the_prism_bound_holds_for_every_proportion_and_count():
    """Every cylinder, prism, frustum and cone inscribed in the unit sphere has a face within 1/sqrt(2).

    Proof (docs/scene.md): with its rings at latitudes a >= b (cap planes at sin a
    and -sin b), the side faces' planes are at most cos((a - b) / 2) from the
    centre, and min(sin a, sin(-b), cos((a - b)/2)) <= sin(pi/4). Checked on a
    grid of ring latitudes and vertex counts 3 to 256.
    """
    worst = 0.0
    for n, top, bottom in itertools.product((3, 4, 5, 6, 8, 16, 32, 64, 256), np.linspace(0.05, 1.5, 12),
                                            np.linspace(0.05, 1.5, 12)):
        v, faces = frustum(n, math.sin(top), math.cos(top), -math.sin(bottom), math.cos(bottom))
        with pytest.raises(NotASphere) as refused:
            fit_mesh(mesh(v, faces))
        inner = float(str(refused.value).split("within ")[1].split(" r")[0]) if "within" in str(refused.value) else 0.0
        worst = max(worst, inner)
    assert worst <= PRISM_BOUND


@pytest.mark.parametrize("n", [3, 4, 5, 6, 8, 12, 32, 64, 128, 256])
def test_blender_like_cylinders_prisms_and_cones_are_refused_with_their_reason(n):
    # Blender's Cylinder (radius 1, depth 2): all vertices on the sphere of radius sqrt(2).
    with pytest.raises(NotASphere, match=r"a cylinder, cone or prism|only \d+ vertices"):
        fit_mesh(mesh(*frustum(n, 1.0, 1.0, -1.0, 1.0)))
    # Blender's Cone (radius 1, depth 2): a circle and an apex always lie on a sphere.
    with pytest.raises(NotASphere, match="a cylinder, cone or prism|only"):
        fit_mesh(mesh(*cone(n, 1.0, -1.0, 1.0)))


def test_coarse_and_broken_meshes_say_why():
    with pytest.raises(NotASphere, match="only 8 vertices"):
        fit_mesh(mesh(*frustum(4, 1.0, 1.0, -1.0, 1.0)))  # a cube
    v, faces = uv_sphere(32, 16)
    with pytest.raises(NotASphere, match="not closed"):
        fit_mesh(mesh(v, faces[:-5]))
    bumped = v.copy()
    bumped[40] *= 0.99
    with pytest.raises(NotASphere, match="not on one sphere"):
        fit_mesh(mesh(bumped, faces))
    broken = v.copy()
    broken[7] = np.nan
    with pytest.raises(NotASphere, match="not finite"):
        fit_mesh(mesh(broken, faces))
    with pytest.raises(NotASphere, match="within 0.679 r"):
        fit_mesh(mesh(*uv_sphere(4, 4)))  # Blender's 4 x 4 UV sphere
    assert issubclass(NotASphere, UserError)


def test_parts_are_fitted_each_with_their_faces():
    a, fa = uv_sphere(16, 8, radius=1.0)
    b, fb = uv_sphere(16, 8, radius=0.5, centre=(3.0, 0.0, 0.0))
    faces = fa + [tuple(i + len(a) for i in f) for f in fb]
    fits = fit_mesh(mesh(np.concatenate((a, b)), faces))
    assert [round(f.radius, 12) for f in fits] == [1.0, 0.5]
    assert np.array_equal(fits[0].faces, np.arange(len(fa))) and np.array_equal(fits[1].faces, len(fa) + np.arange(len(fb)))
    with pytest.raises(NotASphere, match="one of its 2 parts: only 8 vertices"):
        c, fc = frustum(4, 1.0, 1.0, -1.0, 1.0)
        fit_mesh(mesh(np.concatenate((a, c + 5)), fa + [tuple(i + len(a) for i in f) for f in fc]))


def test_meshes_of_one_topology_are_fitted_together_as_one_by_one():
    v, faces = uv_sphere(24, 12)
    rng = np.random.default_rng(1)
    meshes = [mesh(v * s + shift, faces) for s, shift in zip((1.0, 2.0, 1e3), rng.normal(size=(3, 3)))]
    meshes.append(mesh(*frustum(32, 1.0, 1.0, -1.0, 1.0)))
    together = fit_meshes(meshes)
    for arrays, fits in zip(meshes[:3], together[:3]):
        alone = fit_mesh(arrays)[0]
        assert alone.radius == fits[0].radius and np.array_equal(alone.centre, fits[0].centre)
    assert isinstance(together[3], NotASphere)


def test_a_non_planar_quad_counts_both_diagonals():
    v, faces = uv_sphere(16, 8)
    twisted = v.copy()
    twisted[20] *= 1.0 + 5e-5  # within the spread tolerance: the quads around it bend
    fit = fit_of(twisted, faces)
    assert fit.inner_radius_fraction < uv_inner_fraction(16, 8)
    assert fit.outer_radius_fraction >= 1.0


def test_world_shapes_check_finiteness_first():
    centres, radii = np.zeros((5, 3)), np.ones(5)
    m = np.tile(np.eye(4), (5, 1, 1))
    m[1, 0, 3] = np.nan  # a NaN location
    m[2, 1, 1] = np.nan  # a NaN scale: no SVD on it
    m[3, 2, 2] = np.inf  # an infinite scale
    m[4] = np.nan
    centre, matrix, reasons = world_shapes(centres, radii, m)
    assert reasons[0] is None and all("not finite" in r for r in reasons[1:])
    m = np.tile(np.eye(4), (2, 1, 1))
    m[0, :3, :3] *= 1e7
    m[1, 2, 2] = 0.0
    centre, matrix, reasons = world_shapes(centres[:2], np.full(2, 1e10), m)
    assert reasons[0] is None and matrix[0][0, 0] == pytest.approx(1e17, rel=EXACT)
    assert "scaled to zero" in reasons[1]
    m = np.eye(4)[None].copy()
    m[0, 0, 0] = np.finfo(np.float32).max  # how Blender stores an infinite scale
    assert "which Blender clamps" in world_shapes(centres[:1], radii[:1], m)[2][0]


def scatter_minimum_parts(n_vertices, edges):
    """The plainest connected_parts: each round np.minimum.at over both ends of every edge."""
    label = np.arange(n_vertices)
    while len(edges):
        low = np.minimum(label[edges[:, 0]], label[edges[:, 1]])
        new = label.copy()
        np.minimum.at(new, edges[:, 0], low)
        np.minimum.at(new, edges[:, 1], low)
        new = new[new]
        if (new == label).all():
            break
        label = new
    return label


@pytest.mark.parametrize("lowest_neighbours", (lowest_neighbours_at, lowest_neighbours_sorted))
@pytest.mark.parametrize("seed", range(6))
def test_connected_parts_are_the_scatter_minimums(seed, lowest_neighbours):
    # Random graphs (chains, isolated vertices, repeated edges, self-loops): labels equal, element for
    # element, to the plain np.minimum.at rounds, whichever way a round is taken.
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 400))
    edges = rng.integers(0, n, size=(int(rng.integers(0, 2 * n)), 2))
    chain = rng.permutation(n)[: n // 2]
    edges = np.concatenate((edges, np.column_stack((chain[:-1], chain[1:])))).astype(np.int64)
    got = connected_parts(n, edges, lowest_neighbours)
    np.testing.assert_array_equal(got, scatter_minimum_parts(n, edges))
    assert (got[got] == got).all() and (got <= np.arange(n)).all()


def renumbered(vertices, faces, seed):
    """The same sphere with its vertices numbered in a random order (as Blender's welding numbers UV spheres
    of different radii), its faces and their corners' order kept."""
    order = np.random.default_rng(seed).permutation(len(vertices))  # new vertex k is old vertex order[k]
    number = np.empty(len(order), dtype=np.int64)
    number[order] = np.arange(len(order))
    return vertices[order], [tuple(int(number[c]) for c in face) for face in faces]


def test_meshes_numbered_differently_are_one_topology_and_fit_as_before(monkeypatch):
    v, faces = uv_sphere(24, 12)
    meshes = [mesh(v, faces)] + [mesh(*renumbered(v * (1.0 + k), faces, seed=k)) for k in range(1, 4)]
    groups = []
    monkeypatch.setattr("raytrace_addon.bridge.fitting.topology",
                        lambda arrays, original=fitting.topology: groups.append(1) or original(arrays))
    fits = fit_meshes(meshes)
    assert len(groups) == 1  # one topology for the four numberings
    for k, (fit,) in enumerate(fits):
        # The same sphere scaled by 1 + k: only sums over vertices add in another order (EXACT).
        assert fit.radius == pytest.approx(1.0 + k, rel=EXACT)
        np.testing.assert_allclose(fit.centre, 0.0, atol=EXACT * (1.0 + k))
        assert fit.inner_radius_fraction == pytest.approx(uv_inner_fraction(24, 12), rel=EXACT)
        np.testing.assert_array_equal(fit.faces, fits[0][0].faces)


def rule_inner_fraction(vertices, faces, centre, radius):
    """d_min by the rule of docs/scene.md, face by face: a triangle's plane; a quad's first three corners'
    plane, and the planes of all four of its triangles when its fourth corner lies more than
    NON_PLANAR_TOLERANCE r off that plane. Also returns how many quads were so bent."""
    def plane_distance(a, b, c):
        normal = np.cross(b - a, c - a)
        return abs(np.dot(normal / np.linalg.norm(normal), a - centre))
    nearest, bent = math.inf, 0
    for face in faces:
        p = vertices[list(face)]
        splits = [(0, 1, 2)]
        if len(face) == 4:
            normal = np.cross(p[1] - p[0], p[2] - p[0])
            if abs(np.dot(normal / np.linalg.norm(normal), p[3] - p[0])) > fitting.NON_PLANAR_TOLERANCE * radius:
                splits += [(0, 2, 3), (0, 1, 3), (1, 2, 3)]
                bent += 1
        nearest = min([nearest] + [plane_distance(*p[list(split)]) for split in splits])
    return nearest / radius, bent


def twisted_uv_sphere(segments, rings, moves):
    """A UV sphere with some vertices moved radially: {vertex: factor} (1 + 5e-5 stays within the spread
    tolerance and bends the quads around the vertex; 1 + 1e-7 bends none of them beyond 1e-6 r)."""
    v, faces = uv_sphere(segments, rings)
    v = v.copy()
    for vertex, factor in moves.items():
        v[vertex] *= factor
    return v, faces


# Vertex 20 (ring 1) and 45 (ring 2) of a 16 x 8 sphere are on 4 quads each, and on no quad together.
@pytest.mark.parametrize("moves, bent_quads", [({20: 1 + 5e-5}, 4), ({20: 1 + 5e-5, 45: 1 - 4e-5, 60: 1 + 1e-7}, 8),
                                               ({33: 1 + 1e-7}, 0)])
def test_a_quad_off_its_plane_counts_its_other_splits_and_only_it(moves, bent_quads):
    v, faces = twisted_uv_sphere(16, 8, moves)
    fit = fit_of(v, faces)
    expected, bent = rule_inner_fraction(v, faces, fit.centre, fit.radius)
    # The same planes in another order of operations: a few float64 roundings of numbers of order 1 (EXACT).
    assert fit.inner_radius_fraction == pytest.approx(expected, rel=EXACT)
    assert bent == bent_quads


def test_a_mesh_fits_alike_whatever_meshes_it_is_fitted_with(monkeypatch):
    # Only a quad off its plane counts its other splits: neither the other quads of its mesh nor its
    # neighbour in the pass do.
    v, faces = uv_sphere(16, 8)
    twisted, _ = twisted_uv_sphere(16, 8, {20: 1 + 5e-5})
    plain, bent = mesh(v, faces), mesh(twisted, faces)
    (plain_alone,), (bent_alone,) = fit_mesh(plain), fit_mesh(bent)
    corners_of_each_plane_pass = []
    original = fitting._planes
    monkeypatch.setattr("raytrace_addon.bridge.fitting._planes", lambda a, b, c:
                        corners_of_each_plane_pass.append(a.shape) or original(a, b, c))
    (plain_with,), (bent_with,) = fit_meshes([plain, bent])
    _, bent_quads = rule_inner_fraction(twisted, faces, bent_alone.centre, bent_alone.radius)
    # The faces' planes of both meshes; then the other 3 splits of the bent quads alone.
    assert corners_of_each_plane_pass == [(3, 2, len(faces)), (3, bent_quads, 3)] and bent_quads == 4
    for alone, together in ((plain_alone, plain_with), (bent_alone, bent_with)):
        assert together.inner_radius_fraction == alone.inner_radius_fraction
        assert together.radius == alone.radius and np.array_equal(together.centre, alone.centre)


def test_parts_of_different_topologies_and_one_shape_fit_in_one_pass_as_alone(monkeypatch):
    # Blender 3.4 orders a UV sphere's faces differently for different radii: other topologies, one shape
    # (as many vertices, triangles, quads and radius carriers), fitted in one pass with each part's own indices.
    v, faces = uv_sphere(24, 12)
    rng = np.random.default_rng(3)
    shuffled = [[faces[k] for k in rng.permutation(len(faces))] for _ in range(3)]
    twisted, _ = twisted_uv_sphere(24, 12, {30: 1 + 5e-5})  # a bent part among them
    meshes = [mesh(v * (1.0 + k), order) for k, order in enumerate(shuffled)] + [mesh(twisted, faces)]
    meshes.append(mesh(*uv_sphere(16, 8)))  # another shape: a pass of its own
    alone = [fit_mesh(arrays)[0] for arrays in meshes]
    passes = []
    monkeypatch.setattr("raytrace_addon.bridge.fitting.fit_positions",
                        lambda vertices, parts, part_of_row, original=fitting.fit_positions:
                        passes.append((len(vertices), len(parts.carriers))) or original(vertices, parts, part_of_row))
    together = fit_meshes(meshes)
    assert sorted(passes) == [(1, 1), (4, 4)]  # four parts of four topologies in one pass; the 16 x 8 alone
    for one, (fit,) in zip(alone, together):
        # numpy's batched reductions may round a pass of 4 and a pass of 1 an ulp apart (EXACT).
        assert fit.radius == pytest.approx(one.radius, rel=EXACT)
        np.testing.assert_allclose(fit.centre, one.centre, rtol=0, atol=EXACT * (1.0 + fit.radius))
        assert fit.inner_radius_fraction == pytest.approx(one.inner_radius_fraction, rel=EXACT)
        assert fit.outer_radius_fraction == pytest.approx(one.outer_radius_fraction, rel=EXACT)
        np.testing.assert_array_equal(fit.faces, one.faces)
    expected, bent = rule_inner_fraction(twisted, faces, together[3][0].centre, together[3][0].radius)
    assert bent == 4 and together[3][0].inner_radius_fraction == pytest.approx(expected, rel=EXACT)


def plain_first_use_numbering(corner_vert, n):
    """first_use_numbering by its definition, corner by corner."""
    order, named = [], set()
    for vertex in corner_vert.tolist():
        if vertex not in named:
            order.append(vertex)
            named.add(vertex)
    return np.array(order + [vertex for vertex in range(n) if vertex not in named])


# Below 2^16 vertices the corners are sorted as uint16 (by radix); above, as int64.
@pytest.mark.parametrize("n", [1, 5, 300, 1 << 16, (1 << 16) + 1, 70_000])
def test_the_first_use_numbering_is_its_definition(n):
    rng = np.random.default_rng(n)
    corners = rng.integers(max(0, n - 400), n, size=min(3 * n, 900))  # vertices named again and again, others never
    order, number = first_use_numbering(corners, n)
    np.testing.assert_array_equal(order, plain_first_use_numbering(corners, n))
    np.testing.assert_array_equal(number[order], np.arange(n))
    np.testing.assert_array_equal(stable_order(corners, n), np.argsort(corners, kind="stable"))


def test_connected_parts_beyond_the_uint16_sort():
    # The edge ends of a graph of more than 2^16 vertices are sorted as int64: the same labels.
    rng = np.random.default_rng(9)
    n = 70_000
    edges = np.concatenate((rng.integers(0, n, size=(3000, 2)), [[69_999, 2], [65_536, 69_999]]))
    np.testing.assert_array_equal(connected_parts(n, edges, lowest_neighbours_sorted), scatter_minimum_parts(n, edges))
