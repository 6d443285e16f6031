"""The lecture's steps for a ray and the flat and convex solids (FCG 4.4.2-4.4.3), with the scene's numbers.

Per solid, in the lecture's t (fractions of d = s - e):

- a flat polygon: its plane n . x = h, t = (h - n . e) / (n . d), the point
  p = e + t d, and the point-in-polygon test (the outline's edges a ray from p
  crosses: odd means inside);
- a convex polyhedron: each face plane's t, the largest going in (t_enter)
  and the smallest going out (t_exit);
- both: the triangle (Blender's) the ray meets by Cramer's rule, with the
  lecture's a..l, M, beta, gamma and t.

Plain Python values only (explain's JSON and text).
"""

import numpy as np

from .polygons import frame_coordinates, plane_t
from .polyhedra import crossings
from .solids import FLAT, KIND_NAMES
from .triangles import cramer


def _vec(a):
    return [float(x) for x in np.asarray(a, dtype=np.float64).reshape(-1)]


def cramer_steps(a, b, c, e, d):
    """The lecture's Cramer's-rule numbers for the ray e + t d and the triangle (a, b, c)."""
    letters = dict(zip("abcdefghijkl", np.concatenate((a - b, a - c, d, a - e)).tolist()))
    beta, gamma, t, M = (float(x[0, 0]) for x in cramer(np.array([(a, b, c)]), e[None], d[None]))
    inside = gamma >= 0 and gamma <= 1 and beta >= 0 and beta <= 1 - gamma
    return {"triangle": [_vec(a), _vec(b), _vec(c)], "letters": letters, "M": M, "beta": beta, "gamma": gamma,
            "t": t, "inside": bool(inside)}


def _met_triangle(triangles, e, d, t_min, t_max):
    """The index of the triangle the ray meets first by Cramer's rule in [t_min, t_max], or None."""
    beta, gamma, t, _ = cramer(triangles, e[None], d[None])
    beta, gamma, t = beta[0], gamma[0], t[0]
    met = (t >= t_min) & (t <= t_max) & (gamma >= 0) & (gamma <= 1) & (beta >= 0) & (beta <= 1 - gamma)
    if not met.any():
        return None
    return int(np.flatnonzero(met)[np.argmin(t[met])])


def solid_steps(solids, names, first_index, e, d, t_min, t_max):
    """Per solid, its plane (or planes) and triangle steps for the ray e + t d, t in [t_min, t_max]."""
    steps = []
    for s in range(len(solids)):
        normals, h = solids.planes(s)
        step = {"index": first_index + s, "name": names[first_index + s], "kind": KIND_NAMES[int(solids.kind[s])]}
        if solids.kind[s] == FLAT:
            n, hs = normals[0], float(h[0])
            t = float(plane_t(n, hs, e, d))
            step.update({"n": _vec(n), "h": hs, "n_dot_e": float(n @ e), "n_dot_d": float(n @ d), "t": t})
            if np.isfinite(t):
                p = e + t * d
                x, y = (float(c[0]) for c in frame_coordinates(solids.frame[s], p[None]))
                step["p"] = _vec(p)
                step["crossings"], step["winding"] = _crossings(solids.outline(s), solids.outline_winding(s), x, y)
        else:
            enter, leave, face_in, face_out = (float(x[0]) for x in crossings(normals, h, e, d[None]))
            step.update({"planes": len(h), "t_enter": enter, "t_exit": leave,
                         "enter_plane": {"n": _vec(normals[int(face_in)]), "h": float(h[int(face_in)])},
                         "exit_plane": {"n": _vec(normals[int(face_out)]), "h": float(h[int(face_out)])}})
        triangles = solids.triangles_of(s)
        which = _met_triangle(triangles, e, d, t_min, t_max)
        step["cramer"] = None if which is None else dict(cramer_steps(*triangles[which], e, d), index=which)
        step["t_hit"] = None if which is None else step["cramer"]["t"]
        steps.append(step)
    return steps


def _crossings(edges, winding, x, y):
    """How many of the outline's edges a ray from (x, y) along +x crosses, and their winding sum
    (polygons.inside_outline's rule)."""
    count, total = 0, 0
    for (ax, ay, bx, by), weight in zip(edges.tolist(), np.asarray(winding).tolist()):
        if ay != by and (y < ay) != (y < by) and x < ax + (y - ay) * (bx - ax) / (by - ay):
            count += 1
            total += weight if by > ay else -weight
    return count, total


def format_solid_steps(steps, n):
    """Text lines of solid_steps (n: the number format)."""
    lines = []
    for s in steps:
        lines.append(f"   {s['name']!r} ({s['kind']}):")
        if s["kind"] == "flat":
            lines.append(f"      plane n.x = h: n = {n(s['n'])}, h = {n(s['h'])}; "
                         f"t = (h - n.e) / (n.d) = ({n(s['h'])} - {n(s['n_dot_e'])}) / {n(s['n_dot_d'])} = {n(s['t'])}")
            if "p" in s:
                inside = "not 0: inside" if s["winding"] else "0: outside"
                lines.append(f"      p = e + t d = {n(s['p'])}; a ray from p crosses the outline "
                             f"{s['crossings']} times, winding {s['winding']} ({inside})")
        else:
            lines.append(f"      {s['planes']} face planes: t_enter = {n(s['t_enter'])} (largest going in, "
                         f"n = {n(s['enter_plane']['n'])}), t_exit = {n(s['t_exit'])} (smallest going out, "
                         f"n = {n(s['exit_plane']['n'])})" + ("; meets it" if s["t_enter"] <= s["t_exit"] else
                                                           "; enters after it leaves: misses"))
        c = s["cramer"]
        if c is None:
            lines.append("      Cramer's rule: no triangle of it is met in the ray's range")
            continue
        L = c["letters"]
        lines.append(f"      triangle {c['index']}: a = {n(c['triangle'][0])}, b = {n(c['triangle'][1])}, "
                     f"c = {n(c['triangle'][2])}")
        lines.append("      Cramer's rule: " + ", ".join(f"{k} = {n(L[k])}" for k in "abcdefghijkl"))
        lines.append(f"      M = a(ei - hf) + b(gf - di) + c(dh - eg) = {n(c['M'])}")
        lines.append(f"      beta = {n(c['beta'])}, gamma = {n(c['gamma'])}, t = {n(c['t'])} "
                     "(gamma in [0, 1], beta in [0, 1 - gamma]: inside)")
    return lines
