"""verify's model and classifier without bpy: the mesh-inside-sphere bounds on hand-made shapes.

A unit sphere at the origin whose mesh holds the ball rho = 0.9 and lies in the unit ball:
docs/verify.md's bounds in closed form. Tolerance 1e-12: float64 algebra on numbers of order 1-10.
"""

import numpy as np

from raytrace_addon.bridge.verify_classes import (
    AGREE, BLENDER_MISS, FLOAT32_SLACK, GENUINE, NOT_MODELLED, OTHER_OBJECT, SILHOUETTE_BAND, ShapeModel,
    _hit_face_rho, class_of, coincident, mesh_reach, passage,
)
from raytrace_addon.core.spheres import ROBUST_ROOTS

EXACT = 1e-12


def model(centres, names, rho=0.9, outer=1.0, face_rho=None):
    n = len(centres)
    eye = np.tile(np.eye(3), (n, 1, 1))
    return ShapeModel(
        centre=np.asarray(centres, dtype=np.float64), matrix=eye, inverse=eye, radius=np.ones(n),
        sigma_min=np.ones(n), rho=np.full(n, rho), outer=np.full(n, outer), names=tuple(names),
        translations=np.asarray(centres, dtype=np.float64), face_normals=[None] * n,
        face_rho=face_rho or [None] * n, normal_slack=np.zeros(n), parts=[None] * n,
    )


def test_reach_through_the_centre_and_in_the_band():
    m = model([(0.0, 0.0, 0.0)], ["Ball"])
    origin = np.array([[0.0, -5.0, 0.0], [0.95, -5.0, 0.0]])
    direction = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    p = passage(m, np.zeros(2, dtype=int), origin, direction)
    np.testing.assert_allclose(p.b, [0.0, 0.95], atol=EXACT)
    # Through the centre: the mesh is entered between the sphere (t = 4) and the inner ball (4.1).
    np.testing.assert_allclose(p.beta[0], 0.1, atol=EXACT)
    E, U, L = mesh_reach(p, p.b >= p.rho, 0.0, np.inf)
    np.testing.assert_allclose((E[0], U[0], L[0]), (4.0, 4.1, 4.1), atol=EXACT)
    # In the silhouette band (b = 0.95 >= rho) the mesh may be missed: no deadline, up to the exit.
    assert np.isinf(L[1]) and U[1] == p.t_far[1]
    np.testing.assert_allclose(ROBUST_ROOTS.nearest(p.t_near, p.t_far, 0.0, np.inf), [4.0, 5.0 - np.sqrt(1 - 0.95 ** 2)], atol=EXACT)


def test_a_larger_outer_ball_widens_the_reach():
    m = model([(0.0, 0.0, 0.0)], ["Ball"], outer=1.0 + 1e-6)
    p = passage(m, np.zeros(1, dtype=int), np.array([[0.0, -5.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]),
                radius=m.outer[0])
    np.testing.assert_allclose(p.t_near, 4.0 - 1e-6, atol=EXACT)


def test_the_hit_face_bounds_replace_the_shapes():
    table = np.array([0.95, np.nan, 0.99])
    m = model([(0.0, 0.0, 0.0)], ["Ball"], face_rho=[table])
    rho = _hit_face_rho(m, np.zeros(4, dtype=int), np.array([0, 1, 2, -1]))
    np.testing.assert_allclose(rho, [0.95, 0.9, 0.99, 0.9])


def test_coincident_parts_are_one_sphere():
    m = model([(0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (3.0, 0.0, 0.0), (0.0, 0.0, 0.0)], ["Twin", "Twin", "Twin", "Other"])
    a, b = np.array([0, 0, 0, 1, -1]), np.array([1, 2, 3, 0, 0])
    assert coincident(m, a, b).tolist() == [True, False, False, True, False]


def test_classes_of_disagreements():
    exact = np.array([True, False, False, True, False])
    loose = np.array([True, True, False, True, True])
    claim = np.array([True, True, True, False, True])
    blender = np.array([0, 0, BLENDER_MISS, 0, OTHER_OBJECT])
    assert class_of(exact, loose, claim, blender).tolist() == [SILHOUETTE_BAND, FLOAT32_SLACK, GENUINE, GENUINE,
                                                               NOT_MODELLED]
    assert AGREE == 0
