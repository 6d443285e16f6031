"""The lecture's three practice problems as cameras and scenes, ready to explain.

Each problem gives a camera frame and a sphere; 2 and 3 give an image plane and
a raster. What a problem leaves out is filled in here, and said so in its notes:

- None of them has a light or a colour. Each gets a white sphere (kd = 1) lit by
  one sun shining along -w with P = 1 (so l = w) and no ambient light, so the
  shading step has numbers: L = max(0, n.w).
- Practice 1 has no image plane: it gives two rays by origin and end point. Its
  window l = b = -3.5, r = t = 3.5 with a 7 x 7 raster puts pixel centres on
  whole u, v, so ray 1's origin is the centre of pixel (5, 5) and ray 2's of (2, 4).
- Practice 2 prints w = [0, 1, 0], parallel to v: no frame. The nearest
  consistent frame keeps u and v, which are orthonormal, and takes
  w = u x v = [0, 0, 1]. M(4, 3) is read as the lecture's pixel (i, j) = (4, 3).
- Practice 3's window is 30 x 20 and its raster 13 x 11, so its pixels are
  30/13 x 20/11 (not square). Its ray has length 25: s = e + 25 (-w), and the
  camera clips at 25.
- The textbook's exercise 1 (chapter 4) gives a ray and a sphere only: the ray
  (1, 1, 1) + t(-1, -1, -1), so e = [1, 1, 1], s = e + d = [0, 0, 0], against the
  unit sphere at the origin. Its camera looks from e at the origin (w = e / |e|,
  up z, perspective, d = 1, l = b = -1, r = t = 1, 11 x 11 pixels): the centre
  pixel's viewing ray is the exercise's ray at unit length.
"""

from dataclasses import dataclass

import numpy as np

from .camera import ORTHOGRAPHIC, Camera, CameraError, look_at
from .errors import SettingError
from .explain import explain_pixel, explain_ray
from .scene import SceneData
from .shading import Lights, Materials
from .solids import FLAT, Solids, faces_part
from .spheres import Shapes


@dataclass(frozen=True)
class Practice:
    """One practice problem.

    queries: what the problem asks to trace, each ("pixel", i, j) or
    ("ray", origin, end). ray_length: |s - e| of its orthographic pixel rays.
    """

    name: str
    statement: str
    camera: Camera
    scene: SceneData
    queries: tuple
    ray_length: float = 1.0
    notes: tuple = ()


def _scene(centre, radius, w):
    return SceneData(
        Shapes.spheres([centre], [radius]),
        Materials(kd=[(1.0, 1.0, 1.0)]),
        Lights.from_list([{"kind": "SUN", "P": (1.0, 1.0, 1.0), "direction": -np.asarray(w, dtype=np.float64)}]),
        names=("Sphere",),
    )


_LIGHT_NOTE = "the problem gives no light: a white sphere (kd = 1) lit by a sun along -w (l = w), P = 1, is added"


def practice1():
    e = np.array([4.0, 4.0, 6.0])
    u, v, w = np.eye(3)
    camera = Camera(e, u, v, w, -3.5, 3.5, -3.5, 3.5, 7, 7, projection=ORTHOGRAPHIC)
    ray1 = (e + 2 * u + 2 * v, np.array([6.0, 6.0, 0.0]))
    ray2 = (e - 1 * u + 1 * v, np.array([4.0, 4.0, 0.0]))
    return Practice(
        name="practice1",
        statement=(
            "Orthographic frame e = [4, 4, 6], u = [1, 0, 0], v = [0, 1, 0], w = [0, 0, 1]; "
            "ray 1 from e + 2u + 2v to [6, 6, 0], ray 2 from e - 1u + 1v to [4, 4, 0]; "
            "sphere x^2 + y^2 + z^2 - 4^2 = 0. Where do the rays meet it?"
        ),
        camera=camera,
        scene=_scene((0.0, 0.0, 0.0), 4.0, w),
        queries=(("ray",) + ray1, ("ray",) + ray2),
        notes=(
            "the problem gives no image plane: l = b = -3.5, r = t = 3.5 with 7 x 7 pixels puts "
            "ray 1's origin at the centre of pixel (5, 5) and ray 2's at pixel (2, 4)",
            "ray 2's direction [1, -1, -6] is not -w: it is explained as the given ray, "
            "not as a viewing ray of the orthographic camera",
            _LIGHT_NOTE,
        ),
    )


def practice2_frame():
    """Practice 2's printed frame, and the nearest consistent one with the reason."""
    u, v, w_printed = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 0.0])
    try:
        Camera(np.zeros(3), u, v, w_printed, -1, 1, -1, 1, 1, 1, projection=ORTHOGRAPHIC)
    except CameraError as error:
        reason = str(error)
    else:  # the printed frame would be usable after all
        return u, v, w_printed, None
    w = np.cross(u, v)
    note = (
        f"the problem prints w = [0, 1, 0], parallel to v ({reason}); the nearest consistent "
        f"frame keeps u and v and takes w = u x v = [{w[0]:g}, {w[1]:g}, {w[2]:g}]"
    )
    return u, v, w, note


def practice2():
    e = np.array([4.0, 4.0, 8.0])
    u, v, w, frame_note = practice2_frame()
    camera = Camera(e, u, v, w, -5.0, 5.0, -4.0, 4.0, 10, 10, projection=ORTHOGRAPHIC)
    notes = tuple(x for x in (frame_note,) if x) + (
        "M(4, 3) is taken as the lecture's pixel (i, j) = (4, 3): column i from the left, row j from the bottom",
        _LIGHT_NOTE,
    )
    return Practice(
        name="practice2",
        statement=(
            "Orthographic frame e = [4, 4, 8], u = [1, 0, 0], v = [0, 1, 0], w = [0, 1, 0]; "
            "image plane l = -5, r = 5, t = 4, b = -4; a 10 x 10 image M. Where on the image plane "
            "is the ray origin of M(4, 3), and does its ray meet x^2 + y^2 + z^2 - 5^2 = 0?"
        ),
        camera=camera,
        scene=_scene((0.0, 0.0, 0.0), 5.0, w),
        queries=(("pixel", 4, 3),),
        notes=notes,
    )


def practice3():
    E = np.array([-2.0, 7.0, 17.0])
    U, V, W = np.eye(3)
    length = 25.0
    camera = Camera(E, U, V, W, -15.0, 15.0, -10.0, 10.0, 13, 11, projection=ORTHOGRAPHIC, clip_end=length)
    return Practice(
        name="practice3",
        statement=(
            "Orthographic frame E = [-2, 7, 17], U = [1, 0, 0], V = [0, 1, 0], W = [0, 0, 1]; "
            "image plane l = -15, r = 15, t = 10, b = -10; raster 13 x 11; sphere "
            "(x + 3)^2 + (y - 5)^2 + (z - 3)^2 = 64. Where does the ray of length 25 at the "
            "centre of the raster meet the sphere?"
        ),
        camera=camera,
        scene=_scene((-3.0, 5.0, 3.0), 8.0, W),
        queries=(("pixel", 6, 5),),
        ray_length=length,
        notes=(
            "the centre of the 13 x 11 raster is pixel (6, 5); its pixels are 30/13 x 20/11, not square",
            "the ray has length 25: s = e + 25 (-W), and the camera clips at 25",
            _LIGHT_NOTE,
        ),
    )


def _exercise_ray():
    """The ray (1, 1, 1) + t(-1, -1, -1) of the textbook's exercises 1 and 2, and the camera they are
    given: at e looking at the origin (up z, perspective, l = b = -1, r = t = 1, d = 1, 11 x 11)."""
    e = np.array([1.0, 1.0, 1.0])
    d = np.array([-1.0, -1.0, -1.0])
    u, v, w = look_at(e, (0.0, 0.0, 0.0))
    return e, d, w, Camera(e, u, v, w, -1.0, 1.0, -1.0, 1.0, 11, 11)


def exercise1():
    e, d, w, camera = _exercise_ray()
    return Practice(
        name="exercise1",
        statement=(
            "Textbook exercise 1 (FCG ch. 4): what are the ray parameters t of the intersection points "
            "of the ray (1, 1, 1) + t(-1, -1, -1) and the sphere of radius 1 centred at the origin? "
            "What are the points?"
        ),
        camera=camera,
        scene=_scene((0.0, 0.0, 0.0), 1.0, w),
        queries=(("ray", e, e + d),),
        notes=(
            "the ray p = e + t d with e = [1, 1, 1], d = [-1, -1, -1] is given by e and s = e + d = [0, 0, 0]; "
            "its two points are (1 - t)(1, 1, 1) = +-(1/sqrt(3))(1, 1, 1)",
            "the exercise gives no camera: one at e looking at the origin (up z, perspective, "
            "l = b = -1, r = t = 1, d = 1, 11 x 11 pixels), whose centre pixel (5, 5) sees along d",
            _LIGHT_NOTE,
        ),
    )


def exercise2():
    e, d, w, camera = _exercise_ray()
    triangle = faces_part(FLAT, np.eye(3), [(0, 1, 2)])
    scene = SceneData(
        Shapes.spheres(np.zeros((0, 3)), np.zeros(0)), Materials(kd=[(1.0, 1.0, 1.0)]),
        Lights.from_list([{"kind": "SUN", "P": (1.0, 1.0, 1.0), "direction": -w}]),
        names=("Triangle",), solids=Solids.of([triangle]))
    return Practice(
        name="exercise2",
        statement=(
            "Textbook exercise 2 (FCG ch. 4): what are the barycentric coordinates and the ray parameter t "
            "where the ray (1, 1, 1) + t(-1, -1, -1) hits the triangle (1, 0, 0), (0, 1, 0), (0, 0, 1)?"
        ),
        camera=camera, scene=scene, queries=(("ray", e, e + d),),
        notes=(
            "the ray p = e + t d with e = [1, 1, 1], d = [-1, -1, -1] meets the triangle at "
            "(1/3, 1/3, 1/3): beta = gamma = 1/3, t = 2/3",
            "the exercise gives no camera: one at e looking at the origin (as exercise 1's), whose centre "
            "pixel (5, 5) sees along d",
            _LIGHT_NOTE.replace("sphere", "triangle"),
        ),
    )


# The demos of `explain --demo NAME`: the lecture's practice problems and the textbook's
# exercises, each a function returning a Practice; add new ones here.
PRACTICES = {"practice1": practice1, "practice2": practice2, "practice3": practice3, "exercise1": exercise1,
             "exercise2": exercise2}
PRACTICE_NAMES = tuple(PRACTICES)


def practice(name):
    try:
        return PRACTICES[name]()
    except KeyError:
        raise SettingError(f"unknown practice problem {name!r}; choose from {', '.join(PRACTICE_NAMES)}") from None


def explain_practice(problem, settings=None):
    """Explanations (dicts) of each of the problem's queries, notes attached."""
    explanations = []
    for query in problem.queries:
        if query[0] == "pixel":
            ex = explain_pixel(problem.camera, problem.scene, query[1], query[2], settings,
                               ray_length=problem.ray_length, notes=problem.notes)
        else:
            ex = explain_ray(problem.scene, query[1], query[2], settings, camera=problem.camera, notes=problem.notes)
        explanations.append(ex)
    return explanations
