"""Every generated answer checked again, independently, from the integer inputs.

Nothing here calls the code that made the answers (look_at, the camera, explain,
the roots of spheres.py). The lecture's A, B, C, D, the image-plane u, v and the
ray origins are computed in exact fractions (fractions.Fraction) from the inputs
and must equal the answers exactly: the inputs are integers and halves, so every
one of them is a float64 number and the lecture's formulas on them round nowhere.
A root t must satisfy the exact quadratic: |A t^2 + B t + C| <= |2At + B| delta + A
delta^2, delta = 8 eps (|B| + sqrt D) / 2A, which is what moving t by delta allows
(the float64 root formula rounds 4 times, each within eps of (|B| + sqrt D) / 2A;
doubled). Points, normals and L are held to that delta carried through their formulas.
"""

import math
from fractions import Fraction

EPS = 2.0 ** -52


def _dot(a, b):
    return sum(Fraction(x) * Fraction(y) for x, y in zip(a, b))


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _sub(a, b):
    return [Fraction(x) - Fraction(y) for x, y in zip(a, b)]


def _combine(*terms):
    return [sum(Fraction(s) * Fraction(v[k]) for s, v in terms) for k in range(3)]


def _exact_equal(got, want):
    if isinstance(want, list):
        return got is not None and len(got) == 3 and all(Fraction(g) == w for g, w in zip(got, want))
    return got is not None and Fraction(got) == want


def _near(got, want, tol):
    if got is None:
        return False
    if isinstance(want, list):
        return all(abs(float(g) - float(w)) <= tol for g, w in zip(got, want))
    return abs(float(got) - float(want)) <= tol


class Checker:
    """Collects what disagrees: (name, what was generated, what the exact check wants)."""

    def __init__(self, exercise):
        self.answers = exercise.answers()
        self.failures = []

    def exact(self, name, want):
        if not _exact_equal(self.answers[name], want):
            self.failures.append((name, self.answers[name], want))

    def near(self, name, want, tol):
        if not _near(self.answers[name], want, tol):
            self.failures.append((name, self.answers[name], want))

    def none(self, name):
        if self.answers[name] is not None:
            self.failures.append((name, self.answers[name], None))

    def that(self, holds, name, message):
        if not holds:
            self.failures.append((name, self.answers.get(name), message))


def root_bound(A, B, D):
    return 8 * EPS * (abs(float(B)) + math.sqrt(float(D))) / (2 * float(A))


def _is_root(t, A, B, C, D, sign):
    """t is the root with 2At + B of this sign (+1: t1, -1: t2), within root_bound."""
    if t is None:
        return False
    delta, t = root_bound(A, B, D), Fraction(t)
    slope = 2 * A * t + B
    residual = A * t * t + B * t + C
    on_curve = abs(residual) <= abs(slope) * Fraction(delta) + A * Fraction(delta) ** 2
    return on_curve and (D == 0 or slope * sign >= -2 * A * Fraction(delta))


def quadratic(e, d, c, R):
    f = _sub(e, c)
    A, B, C = _dot(d, d), 2 * _dot(d, f), _dot(f, f) - Fraction(R) ** 2
    return A, B, C, B * B - 4 * A * C


def nearest_root(A, B, C, D):
    """Which root the ray first meets for t > 0: 't2', 't1' or None, decided exactly."""
    if D < 0:
        return None
    if C > 0:  # outside: both roots on one side
        return "t2" if B < 0 else None
    return "t1" if C < 0 or B < 0 else None  # inside (or on it): the far root


def check_ray(check, prefix, e, d, c, R, roots=True):
    """The lecture's quadratic of one ray, and its roots and nearest point when asked for."""
    A, B, C, D = quadratic(e, d, c, R)
    for name, value in zip("ABCD", (A, B, C, D)):
        check.exact(prefix + name, value)
    which = nearest_root(A, B, C, D)
    if roots:
        for name, sign in (("t1", 1), ("t2", -1)):
            if D < 0:
                check.none(prefix + name)
            else:
                check.that(_is_root(check.answers[prefix + name], A, B, C, D, sign), prefix + name,
                           "not the root of A t^2 + B t + C")
    return A, B, C, D, which


def check_point(check, name, e, d, t, which):
    """p = e + t d for the generated t, to its own roundings (4 eps of the sizes)."""
    if which is None:
        check.none(name)
        return None
    t = float(t)
    want = [float(a) + t * float(b) for a, b in zip(e, d)]
    scale = max(abs(float(x)) for x in e) + abs(t) * max(abs(float(x)) for x in d)
    check.near(name, want, 4 * EPS * max(scale, 1.0))
    return want


def check_frame(ex, check):
    i = ex.inputs
    w = [-x for x in _sub(i["a"], i["e"])]
    u = _cross(i["up"], w)
    check.that((ex.variant == "parallel") == (not any(u)), "u", f"variant {ex.variant} but up x w = {u}")
    if not any(u):
        for name in ("w", "u", "v"):
            check.none(name)
        return
    for name, vector in (("w", w), ("u", u), ("v", _cross(w, u))):
        length = math.sqrt(_dot(vector, vector))
        check.near(name, [float(x) / length for x in vector], 8 * EPS)


def _check_pixel(check, i):
    u = Fraction(i["l"]) + Fraction(i["r"] - i["l"]) * (i["i"] + Fraction(1, 2)) / i["nx"]
    v = Fraction(i["b"]) + Fraction(i["t"] - i["b"]) * (i["j"] + Fraction(1, 2)) / i["ny"]
    check.exact("u", u)
    check.exact("v", v)
    return u, v


def check_plane(ex, check):
    i = ex.inputs
    check.exact("area", Fraction((i["r"] - i["l"]) * (i["t"] - i["b"])))
    u, v = _check_pixel(check, i)
    e, d = _combine((1, i["E"]), (u, i["U"]), (v, i["V"])), [-Fraction(x) for x in i["W"]]
    check.exact("e", e)
    check.exact("d", d)
    A, B, C, D, _ = check_ray(check, "", e, d, i["c"], i["R"], roots=False)
    wanted = {"miss": D < 0, "tangent": D == 0, "hit": D > 0}[ex.variant]
    check.that(wanted, "D", f"variant {ex.variant} but D = {D}")


_SPHERE_VARIANTS = {
    "miss": lambda A, B, C, D: D < 0,
    "tangent": lambda A, B, C, D: D == 0 and B < 0 < C,
    "inside": lambda A, B, C, D: C < 0,
    "behind": lambda A, B, C, D: D >= 0 and B > 0 and C > 0,
    "hit": lambda A, B, C, D: D > 0 and B < 0 < C,
}


def check_sphere(ex, check):
    i = ex.inputs
    e, d = i["e"], _sub(i["s"], i["e"])
    check.exact("d", d)
    A, B, C, D, which = check_ray(check, "", e, d, i["c"], i["R"])
    check.that(_SPHERE_VARIANTS[ex.variant](A, B, C, D), "D", f"variant {ex.variant} but A, B, C, D = "
               f"{A}, {B}, {C}, {D}")
    t = check.answers.get(which) if which else None
    p = check_point(check, "p", e, d, t, which)
    if p is None:
        check.none("n")
        check.exact("L", Fraction(0))
        return
    side = 1 if C > 0 else -1  # n faces the ray's origin: outward from outside, inward from inside
    delta = root_bound(A, B, D) * math.sqrt(float(_dot(d, d)))
    n_ref = [side * (float(a) + float(t) * float(b) - float(c)) / i["R"] for a, b, c in zip(e, d, i["c"])]
    check.near("n", n_ref, (2 * delta + 8 * EPS * max(abs(x) for x in p)) / i["R"] + 8 * EPS)
    n = check.answers["n"] or [0.0, 0.0, 0.0]
    L = float(i["kd"]) * i["P"] * max(0.0, sum(float(a) * float(b) for a, b in zip(n, i["l"])))
    check.near("L", L, 8 * EPS * i["P"])


def check_projection(ex, check):
    i = ex.inputs
    u, v = _check_pixel(check, i)
    rays = (("orthographic.", _combine((1, i["E"]), (u, i["U"]), (v, i["V"])), [-Fraction(x) for x in i["W"]]),
            ("perspective.", i["E"], _combine((-i["d"], i["W"]), (u, i["U"]), (v, i["V"]))))
    seen = []
    for prefix, e, d in rays:
        check.exact(prefix + "e", e)
        check.exact(prefix + "d", d)
        A, B, C, D, which = check_ray(check, prefix, e, d, i["c"], i["R"], roots=False)
        seen.append(which)
        t = check.answers[prefix + "t"]
        if which is None:
            check.none(prefix + "t")
        else:
            check.that(_is_root(t, A, B, C, D, 1 if which == "t1" else -1), prefix + "t", f"not root {which}")
        check_point(check, prefix + "p", e, d, t, which)
        if prefix == "perspective.":
            C_perspective = C
    wanted = {"hit": None not in seen, "inside": C_perspective < 0, "miss": seen.count(None) == 1}[ex.variant]
    check.that(wanted, "perspective.C", f"variant {ex.variant} but the rays' roots are {seen}")


CHECKS = {"frame": check_frame, "plane": check_plane, "sphere": check_sphere, "projection": check_projection}


def check_exercise(ex):
    """[] when every answer of the Exercise passes; else (name, generated, wanted) per failure."""
    check = Checker(ex)
    CHECKS[ex.kind](ex, check)
    return check.failures
