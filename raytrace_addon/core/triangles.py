"""Ray-triangle intersection by Cramer's rule (FCG 4.4.2): the reference for meshes.

The ray e + t d meets the plane of the triangle (a, b, c) at the point
e + t d = a + beta (b - a) + gamma (c - a), three equations in beta, gamma and t:

    | xa - xb   xa - xc   xd | | beta  |   | xa - xe |
    | ya - yb   ya - yc   yd | | gamma | = | ya - ye |
    | za - zb   za - zc   zd | | t     |   | za - ze |

With the lecture's letters a..l for the entries (a b c the first column, d e f
the second, g h i the direction, j k l the right-hand side) and
M = a(ei - hf) + b(gf - di) + c(dh - eg):

    beta  = (j(ei - hf) + k(gf - di) + l(dh - eg)) / M
    gamma = (i(ak - jb) + h(jc - al) + g(bl - kc)) / M
    t     = -(f(ak - jb) + e(jc - al) + d(bl - kc)) / M

and the ray hits the triangle when t is in [t_min, t_max], gamma in [0, 1] and
beta in [0, 1 - gamma] (edges included, so two triangles that share an edge
leave no crack between them). core.reference tests every triangle of every
flat and convex mesh this way; the renderer's planes (core.polygons,
core.polyhedra) are held to it in tests.
"""

import numpy as np

# (ray, triangle) pairs at once.
PAIRS = 1 << 19


def cramer(triangles, origin, direction):
    """(beta, gamma, t, M) of rays (n, 3) against triangles (T, 3, 3): each (n, T); nan where M = 0."""
    A, B, C = (triangles[None, :, k, :] for k in range(3))
    e = np.broadcast_to(origin, direction.shape)[:, None, :]
    g_h_i = direction[:, None, :]
    a, b, c = (A - B)[..., 0], (A - B)[..., 1], (A - B)[..., 2]
    d, e_, f = (A - C)[..., 0], (A - C)[..., 1], (A - C)[..., 2]
    g, h, i = g_h_i[..., 0], g_h_i[..., 1], g_h_i[..., 2]
    j, k, l = (A - e)[..., 0], (A - e)[..., 1], (A - e)[..., 2]
    ei_hf, gf_di, dh_eg = e_ * i - h * f, g * f - d * i, d * h - e_ * g
    ak_jb, jc_al, bl_kc = a * k - j * b, j * c - a * l, b * l - k * c
    M = a * ei_hf + b * gf_di + c * dh_eg
    with np.errstate(divide="ignore", invalid="ignore"):
        beta = (j * ei_hf + k * gf_di + l * dh_eg) / M
        gamma = (i * ak_jb + h * jc_al + g * bl_kc) / M
        t = -(f * ak_jb + e_ * jc_al + d * bl_kc) / M
    return beta, gamma, t, M


def triangle_hits(triangles, origin, direction, t_min, t_max):
    """(t (n,), triangle (n,)): each ray's nearest hit over the triangles, inf and -1 for none."""
    n = len(direction)
    best, which = np.full(n, np.inf), np.full(n, -1, dtype=np.int64)
    if len(triangles) == 0:
        return best, which
    origin = np.broadcast_to(origin, (n, 3))
    t_min, t_max = np.broadcast_to(t_min, n), np.broadcast_to(t_max, n)
    step = max(1, PAIRS // len(triangles))
    for first in range(0, n, step):
        rows = slice(first, first + step)
        beta, gamma, t, _ = cramer(triangles, origin[rows], direction[rows])
        met = ((t >= t_min[rows, None]) & (t <= t_max[rows, None]) & (gamma >= 0) & (gamma <= 1)
               & (beta >= 0) & (beta <= 1 - gamma))
        t = np.where(met, t, np.inf)
        which[rows] = np.argmin(t, axis=1)
        best[rows] = np.take_along_axis(t, which[rows, None], axis=1)[:, 0]
    which[~np.isfinite(best)] = -1
    return best, which


def triangle_normals(triangles):
    """Unit normals (b - a) x (c - a) of triangles (T, 3, 3) (nan for a triangle of no area, which no
    ray meets)."""
    n = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    with np.errstate(invalid="ignore"):
        return n / np.linalg.norm(n, axis=1)[:, None]
