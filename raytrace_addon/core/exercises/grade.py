"""The grade of a student's file: every case of every function, the first wrong one with its
inputs, the expected and the student's value and explain's steps, then the picture the
student's functions render and where it differs from the reference's."""

from dataclasses import dataclass, field

import numpy as np

from ..explain import explain_pixel, explain_ray, format_explanation
from ..scene import Settings
from .cases import (intersect_cases, lambert_cases, picture_scene, reference_intersect, reference_lambert,
                    reference_viewing_ray, student_camera, viewing_ray_cases)
from .grading import Result, StudentProcess, agrees_L, agrees_ray, agrees_t, judge
from .kinds import sphere_scene
from .problem import num

FUNCTIONS = ("viewing_ray", "intersect", "lambert")
# A pixel differs when its colour is off by more than this: far above the float64 differences of
# equal formulas evaluated in another order (1e-12 here), far below a visible step (1/255).
PIXEL_TOLERANCE = 1e-6


@dataclass
class Grade:
    path: str
    executable: str = None
    load_failure: str = None
    missing: list = field(default_factory=list)
    results: dict = field(default_factory=dict)  # function -> [Result]
    picture: dict = None
    blender: list = None  # Blender's ray_cast t per intersect case (None: a miss), when Blender is there

    @property
    def passed(self):
        return (self.load_failure is None and not self.missing and self.picture is not None
                and self.picture["differ"] == 0
                and all(r.status == "right" for results in self.results.values() for r in results))


def _cases(function):
    if function == "intersect":
        return [(name, args, args, reference_intersect(*args)) for name, args in intersect_cases()]
    if function == "viewing_ray":
        return [(name, (student_camera(args[0]),) + args[1:], args, reference_viewing_ray(*args))
                for name, args in viewing_ray_cases()]
    return [(name, args, args, reference_lambert(*args)) for name, args in lambert_cases()]


_AGREES = {"intersect": agrees_t, "viewing_ray": agrees_ray, "lambert": agrees_L}


def run_function(student, function):
    cases = _cases(function)
    if function in student.missing:
        return [Result(function, name, args, expected, status="error", detail=f"{function} is not defined")
                for name, _, args, expected in cases]
    if student.child is None and not student.start():
        return [Result(function, name, args, expected, status="stopped", detail=student.failure)
                for name, _, args, expected in cases]
    replies = student.calls(function, [sent for _, sent, _, _ in cases])
    return [judge(Result(function, name, args, expected), reply, _AGREES[function])
            for (name, _, args, expected), reply in zip(cases, replies)]


def grade(path, blender_distances=None, name=None, **limits):
    """Grade the student's file at `path` (shown as `name`, default the path). blender_distances(cases)
    -> [t or None]: Blender's ray_cast for the intersect cases (blender/exercise.py), when Blender is there."""
    student = StudentProcess(path, **limits)
    report = Grade(name or str(path))
    try:
        if not student.start():
            report.load_failure = student.failure
            return report
        report.executable, report.missing = student.executable, student.missing
        for function in FUNCTIONS:
            report.results[function] = run_function(student, function)
        if blender_distances is not None:
            report.blender = blender_distances([args for _, args in intersect_cases()])
        if not report.missing:
            report.picture = render_picture(student)
    finally:
        student.close()
    return report


# --- the picture ---------------------------------------------------------------------------


def _pipeline(camera, spheres, kd, P, l, viewing_ray, intersect, lambert):
    """The lecture's loop over the pixels, in three passes of calls (each may fail: None)."""
    pixels = [(i, j) for j in range(camera.ny) for i in range(camera.nx)]
    rays = viewing_ray([(i, j) for i, j in pixels])
    hits = intersect([(e, d, c, R) for e, d in (r or (None, None) for r in rays) for c, R in spheres
                      if e is not None])
    colour, shade, at = np.zeros((camera.ny, camera.nx, 3)), [], []
    error = np.zeros((camera.ny, camera.nx), dtype=bool)
    hit_iter = iter(hits)
    for (i, j), ray in zip(pixels, rays):
        if ray is None:
            error[j, i] = True
            continue
        ts = [next(hit_iter) for _ in spheres]
        if any(t == "error" for t in ts):
            error[j, i] = True
            continue
        found = [(t, k) for k, t in enumerate(ts) if t is not None]
        if found:
            t, k = min(found)
            p = np.asarray(ray[0]) + t * np.asarray(ray[1])
            shade.append((kd[k], P, 2.0 * (p - spheres[k][0]), l))
            at.append((j, i))
    for (j, i), L in zip(at, lambert(shade)):
        if L is None:
            error[j, i] = True
        else:
            colour[j, i] = np.broadcast_to(np.asarray(L, dtype=np.float64), (3,))
    return colour, error


def _student_pass(student, function, convert=lambda value: value):
    def run(arguments):
        if not arguments:
            return []
        values = []
        for reply in student.calls(function, arguments):
            ok = "value" in reply and (function == "intersect" or reply["value"] is not None)
            values.append(convert(reply["value"]) if ok else ("error" if function == "intersect" else None))
        return values
    return run


def _checked_t(value):
    return value if value is None or (isinstance(value, float) and np.isfinite(value)) else "error"


def _checked_ray(value):
    ok = isinstance(value, list) and len(value) == 2 and all(
        isinstance(x, list) and len(x) == 3 and all(isinstance(c, float) and np.isfinite(c) for c in x) for x in value)
    return value if ok else None


def _checked_L(value):
    try:
        L = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,))
    except (TypeError, ValueError):
        return None
    return L if np.all(np.isfinite(L)) else None


def render_picture(student):
    """The picture scene by the student's functions and by the reference; where they differ."""
    camera, spheres, kd, P, l = picture_scene()
    seen = student_camera(camera)
    if student.child is None:
        student.start()
    student_colour, errors = _pipeline(
        camera, spheres, kd, P, l,
        lambda pixels: _student_pass(student, "viewing_ray", _checked_ray)([(seen, i, j) for i, j in pixels]),
        _student_pass(student, "intersect", _checked_t), _student_pass(student, "lambert", _checked_L))
    reference, _ = _pipeline(
        camera, spheres, kd, P, l, lambda pixels: [reference_viewing_ray(camera, i, j) for i, j in pixels],
        lambda calls: [reference_intersect(*c) for c in calls], lambda calls: [reference_lambert(*c) for c in calls])
    differ = errors | (np.abs(student_colour - reference).max(axis=2) > PIXEL_TOLERANCE)
    return {"nx": camera.nx, "ny": camera.ny, "differ": int(differ.sum()), "errors": int(errors.sum()),
            "mask": differ, "error_mask": errors, "student": student_colour, "reference": reference,
            "stopped": student.failure}


# --- the report ----------------------------------------------------------------------------


def _explain_steps(result):
    """explain's own steps for the case (the ray's for intersect and viewing_ray)."""
    settings = Settings(shadows=False)
    if result.function == "intersect":
        e, d, c, R = result.args
        return format_explanation(explain_ray(sphere_scene(c, R), e, e + d, settings))
    if result.function == "viewing_ray":
        camera, i, j = result.args
        _, spheres, _, _, _ = picture_scene()
        text = format_explanation(explain_pixel(camera, sphere_scene(*spheres[0]), i, j, settings))
        lines = text.splitlines()
        return "\n".join(lines[:next(k for k, line in enumerate(lines) if "d = s - e" in line) + 1])
    kd, P, n, l = result.args
    unit = np.asarray(n) / np.linalg.norm(n)
    return (f"n / |n| = {num(list(unit))}; n.l = {num(float(np.dot(unit, l)))}\n"
            f"L = kd P max(0, n.l) = {num(list(kd))} * {num(P)} * {num(max(0.0, float(np.dot(unit, l))))}"
            f" = {num(list(result.expected))}")


def _inputs(result):
    names = {"intersect": ("e", "d", "c", "R"), "viewing_ray": ("camera", "i", "j"), "lambert": ("kd", "P", "n", "l")}
    parts = []
    for name, value in zip(names[result.function], result.args):
        if name == "camera":
            value = (f"{value.projection.lower()}, e = {num(value.e)}, u = {num(value.u)}, v = {num(value.v)}, "
                     f"w = {num(value.w)}, l, r, b, t = {num([value.l, value.r, value.b, value.t])}, d = "
                     f"{num(value.d)}, {value.nx} x {value.ny}")
        parts.append(f"{name} = {value if isinstance(value, str) else num(value)}")
    return ", ".join(parts)


def _value(function, value):
    if function == "viewing_ray" and value is not None and len(value) == 2:
        return f"(e = {num(value[0])}, d = {num(value[1])})"
    return num(value)


def _first_wrong(grade_, function):
    results = grade_.results[function]
    wrong = next((r for r in results if r.status != "right"), None)
    right = sum(r.status == "right" for r in results)
    lines = [f"{function}: {right} of {len(results)} cases right"]
    if wrong is None:
        return lines
    lines.append(f"  first wrong: {wrong.name!r} ({wrong.status})")
    lines.append(f"    inputs: {_inputs(wrong)}")
    lines.append(f"    expected: {_value(function, wrong.expected)}")
    if wrong.status == "wrong":
        lines.append(f"    the student's: {_value(function, wrong.got)}" + (f" ({wrong.detail})" if wrong.detail else ""))
    else:
        lines.append(f"    the student's: {wrong.detail}")
    if function == "intersect" and grade_.blender is not None:
        number = results.index(wrong)
        lines.append(f"    Blender's ray_cast on a 64 x 32 UV sphere: {_value(function, grade_.blender[number])}")
    lines.append("    explain's steps:")
    lines += ["      " + line for line in _explain_steps(wrong).splitlines()]
    return lines


def _picture_lines(picture):
    if picture is None:
        return ["picture: not rendered (a function is missing)"]
    nx, ny, differ = picture["nx"], picture["ny"], picture["differ"]
    head = f"picture ({nx} x {ny}, the lecture's loop with the student's functions): "
    if differ == 0:
        return [head + "the same as the reference's"]
    rows, cols = np.nonzero(picture["mask"])
    lines = [head + f"{differ} of {nx * ny} pixels differ from the reference's (rows {rows.min()}-{rows.max()} "
             f"from the bottom, columns {cols.min()}-{cols.max()}; '#' differs, '!' a call failed, '.' the same):"]
    for j in range(ny - 1, -1, -1):
        lines.append("  " + "".join("!" if picture["error_mask"][j, i] else "#" if picture["mask"][j, i] else "."
                                    for i in range(nx)))
    if picture["stopped"]:
        lines.append(f"  (stopped: {picture['stopped']})")
    return lines


def report(grade_):
    lines = [f"Grading {grade_.path}" + (f" (run by {grade_.executable})" if grade_.executable else "")]
    if grade_.load_failure:
        return "\n".join(lines + [f"  {grade_.load_failure}"])
    if grade_.missing:
        lines.append(f"  not defined: {', '.join(grade_.missing)}")
    for function in FUNCTIONS:
        lines += _first_wrong(grade_, function)
    if grade_.blender is not None:
        agree = sum((b is None) == (r.expected is None) for b, r in zip(grade_.blender, grade_.results["intersect"]))
        lines.append(f"Blender's ray_cast hits where the reference hits on {agree} of {len(grade_.blender)} intersect "
                     "cases (its UV sphere lies inside the sphere: a tangent ray passes it by)")
    lines += _picture_lines(grade_.picture)
    lines.append("verdict: " + ("all right" if grade_.passed else "not yet right"))
    return "\n".join(lines)
