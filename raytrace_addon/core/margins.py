"""Every culling margin of the fast paths, in one place, from the exact test's rounding.

A fast path (core.accel, spheres.may_meet, spheres.candidates_in_sweep) drops the (ray, shape)
pairs that the exact test (spheres.shape_distances, in the scene's float type and root method)
cannot meet. Its own arithmetic rounds too, so each test is widened by a margin larger than the
rounding of both: the root method's rounding_slack (spheres.RootMethod), the screens' and the
geometric rearrangements' rounding named here, and relative widenings for float64 sums whose
rounding is far below them. docs/core-accuracy.md ("Culling margins") derives each; a margin that
is too narrow loses a hit (tests/core/test_culling_margins.py), one that is too wide only costs
pairs sent to the exact test.
"""

import numpy as np

# f, f.d, |f_perp| and D = B^2 - 4AC round by at most this many eps of |f|^2 + R^2 (of the scale,
# for a distance): the robust roots' rounding and the screens'.
ROUNDING_ULPS = 16.0
# sqrt(ROUNDING_ULPS): D's rounding as a distance from the centre, for the textbook roots.
TEXTBOOK_ROOT_ULPS = 4.0
# Float64 sums and products of a few terms round 1e-16 relative; 1e-6 clears them and sin/arcsin.
RELATIVE_WIDENING = 1e-6
# The same for the trees, boxes and neighbourhoods, whose sums are all float64 (no sin or arcsin).
TREE_WIDENING = 1e-9


def screen_limit(f_dot_f, R2, dtype):
    """The largest squared distance from the centre at which spheres.may_meet keeps a ray: R^2 and
    ROUNDING_ULPS eps (|f|^2 + R^2) of its float type, beyond the rounding of it and of either root method."""
    return R2 + ROUNDING_ULPS * float(np.finfo(dtype).eps) * (f_dot_f + R2)


def tree_widened(reach):
    """A float64 ball radius or ray length widened by TREE_WIDENING: a ball tree's node, a shape's
    ball seen from inside it (accel.inside), a packet's t_far."""
    return reach * (1.0 + TREE_WIDENING)


def coordinate_margin(size):
    """An absolute margin for float64 coordinates of magnitude up to size (a box's faces)."""
    return TREE_WIDENING * (1.0 + size)


def widened(reach):
    """A float64 reach widened by RELATIVE_WIDENING: the rounding of its own sums and of the gap it
    is compared with (the shadow sweep, the packets' cone)."""
    return reach * (1.0 + RELATIVE_WIDENING)


# --- The sun's plane test (light_cells.ParallelBundle) ---
# The frame's coordinates (p - origin).a round by a few eps of the coordinates; 8 covers the
# rotation's three products and two sums.
FRAME_ULPS = 8.0
# The disc's reach, sqrt(R^2 + 16 eps (R^2 + h^2)), widened by 1e-3 of itself: the cells' float
# positions round far less, and a wider disc costs only pairs the plane test then rejects.
DISC_WIDENING = 1e-3
# The plane test and the robust roots round apart (ROUNDING_ULPS each), so within twice that of a
# decision's edge (the outline, the far root meeting t_min) the exact test decides.
PLANE_BAND_ULPS = 2.0 * ROUNDING_ULPS


def disc_reach(eps, R64, h_size, cx, cy, cell_size):
    """A sphere's disc across l, wide enough for the textbook D's rounding (up to ROUNDING_ULPS eps
    (h^2 + R^2) beyond gap^2 = R^2) and the frame's (FRAME_ULPS eps of the coordinates)."""
    reach = np.sqrt(R64 * R64 + ROUNDING_ULPS * eps * (R64 * R64 + h_size * h_size)) * (1.0 + DISC_WIDENING)
    reach += FRAME_ULPS * eps * (np.abs(cx) + np.abs(cy) + cell_size)
    return reach


def plane_band(eps, R64, offset):
    """The band (in gap^2 and along^2) around the plane test's decisions left to the exact test."""
    return PLANE_BAND_ULPS * eps * (R64 * R64 + offset * offset)


# --- The lamps' cones (light_cells.ConvergingBundle) ---
# The chord 2 sin(angle / 2) of a point-like sphere: never below this, so its cell is found.
CHORD_FLOOR = 1e-9
# A sphere's nearest depth from L, D - reach, shrunk by this relative rounding of D ...
DEPTH_SHRINK = 1e-9
# ... and by this many times the reach's margin over R (how far the exact test may meet it nearer).
DEPTH_MARGINS = 4.0


def cone_reach(method, eps, R, offset, is_sphere, condition):
    """A sphere's reach seen from a lamp: R and the exact test's rounding (robust roots on a sphere:
    ROUNDING_ULPS eps of the offset; textbook roots and ellipsoids: their rounding_slack too)."""
    reach = R + ROUNDING_ULPS * eps * offset
    if not method.geometric or not is_sphere.all():
        reach += np.where(is_sphere & method.geometric, 0.0, method.rounding_slack(eps, offset, condition))
    return reach


def cone_chord(angle):
    """The chord 2 sin(angle / 2) within which a ray's direction from L lies, widened for sin's rounding."""
    return 2.0 * np.sin(0.5 * angle) * (1.0 + RELATIVE_WIDENING) + CHORD_FLOOR


def cone_min_depth(D, reach, R):
    """The nearest any ray can meet a sphere, from L: D - reach, less the exact test's rounding."""
    return (D - reach) * (1.0 - DEPTH_SHRINK) - DEPTH_MARGINS * (reach - R)


# --- The camera's sample grid (camera_grid.SphereFrames) ---
# The depth f.w of a centre in the camera frame rounds by a few eps of |depth| + R ...
DEPTH_ULPS = 4.0
# ... and a sphere counts as clear of the clipping depths only this fraction of R inside them.
CLEAR_FRACTION = 1e-6
# The grid's tau of the nearest hit rounds by up to this many eps relative (robust roots only; the
# textbook's can lose every digit, so a textbook sphere is never culled by it).
GRID_NEAR_ULPS = 1e4


def clear_margin(eps, depth, R):
    """How far inside the clipping depths a sphere's depth range must lie to be clear of them."""
    return DEPTH_ULPS * eps * (np.abs(depth) + R) + CLEAR_FRACTION * R


def grid_near(distance, R, eps):
    """The nearest any ray from e can meet each shape's bounding ball, less the grid's rounding."""
    return (distance - R) * (1.0 - GRID_NEAR_ULPS * eps)


# --- The packets' cones (packets.Packets) ---
# arccos near 1 rounds by about sqrt(eps) = 1.5e-8 rad in float64: the cone's half angle gains 1e-6.
ANGLE_PAD = 1e-6
# |v x a| = sqrt(|v|^2 - (v.a)^2) rounds by up to about 3e-8 |v| near 0: 1e-7 |v| covers it.
ACROSS_FRACTION = 1e-7


def packet_reach(R, r, slack, dist):
    """A ball's reach from a packet: R + r widened, the exact test's slack, the across rounding."""
    return widened(R + r) + slack + ACROSS_FRACTION * dist
