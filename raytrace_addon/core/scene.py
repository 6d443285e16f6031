"""What the tracer is given: shapes, their materials, lights and the world.

Plain arrays only, so any front end (the Blender layer, the demo, a test) can
build one.
"""

from dataclasses import dataclass, field

import numpy as np

from .errors import check_choice, check_count, check_flag
from .face_materials import FaceMaterials, material_table
from .limits import MAX_REFLECTION_DEPTH, MAX_RESOLUTION, MAX_SAMPLES, MAX_THREADS, MAX_TRANSMISSION_DEPTH
from .shading import Lights, Materials
from .solids import KIND_NAMES, Solids
from .spheres import METHODS, ROBUST, ROOT_METHODS, Shapes

# Settings.dtype by name: what the front ends (a Blender enum, --precision) give.
FLOAT_TYPES = {"float32": np.float32, "float64": np.float64}


def check_float_type(name, value):
    """np.float32 or np.float64, given as the type itself or by its name; returns the type."""
    if isinstance(value, type) and value in FLOAT_TYPES.values():
        return value
    return FLOAT_TYPES[check_choice(name, value, tuple(FLOAT_TYPES))]


@dataclass
class SceneData:
    """The scene's objects: the spheres and ellipsoids (shapes) first, then the flat and convex
    solids (solids: object len(shapes) + s); materials, names and casts_shadow have a row per object."""

    shapes: Shapes
    materials: Materials
    lights: Lights = field(default_factory=Lights)
    ambient: np.ndarray = field(default_factory=lambda: np.zeros(3))  # Ia
    background: np.ndarray = field(default_factory=lambda: np.zeros(3))
    names: tuple = ()
    casts_shadow: np.ndarray = None  # (n,) bool per object; None: every object casts shadows
    solids: Solids = None  # None: none
    face_materials: FaceMaterials = None  # None: every object wears one material

    def __post_init__(self):
        if self.solids is None:
            self.solids = Solids.empty()
        n = self.n_objects
        self.casts_shadow = (np.ones(n, dtype=bool) if self.casts_shadow is None
                             else np.broadcast_to(np.asarray(self.casts_shadow, dtype=bool), (n,)).copy())
        self.ambient = np.asarray(self.ambient, dtype=np.float64).reshape(3)
        self.background = np.asarray(self.background, dtype=np.float64).reshape(3)
        if len(self.materials.kd) != n:
            raise ValueError("one material per object (shape or solid) is needed")
        if not self.names:
            self.names = tuple(f"sphere_{k}" for k in range(len(self.shapes))) + tuple(
                f"{KIND_NAMES[int(kind)]}_{s}" for s, kind in enumerate(self.solids.kind))

    @property
    def material_table(self):
        """The materials a hit's row (face_materials.hit_material_rows) indexes: the objects', then
        their faces' own; `materials` itself when every object wears one."""
        table = self.__dict__.get("_material_table")
        if table is None:
            table = self.__dict__["_material_table"] = material_table(self.materials, self.face_materials)
        return table

    @property
    def n_objects(self):
        """Spheres and solids: the rows of materials, names and casts_shadow."""
        return len(self.shapes) + len(self.solids)

    def bounding_spheres(self):
        """(centres (n, 3), radii (n,)) of every object: the spheres' own, the solids' bounding ones."""
        return (np.concatenate((self.shapes.centre, self.solids.centre)),
                np.concatenate((self.shapes.radius, self.solids.radius)))


@dataclass(frozen=True)
class Settings:
    """How to trace. samples: k for k x k stratified samples per pixel. dtype: the floats the rays
    and roots are computed in, np.float32 or np.float64 (given as the type or by its name).

    tile_size: the side of a tile in pixels; None: about 512 x 512 samples a
    tile (512 pixels at 1 sample, 128 at 4 x 4; limits.BLOCK_SIDE); at most a raster's largest side, so a tile takes about as long
    whatever the samples, and progress and Esc come as often.
    """

    samples: int = 1
    dtype: type = np.float64
    method: str = ROBUST
    shadows: bool = True
    specular: bool = True
    reflection_depth: int = 2
    transmission_depth: int = 12  # refractions a path may take (Cycles' default transmission bounces)
    tile_size: int = None
    threads: int = 2  # worker processes (processes=True) or threads of this process tracing tiles
    processes: bool = True  # tiles traced in worker processes (core.workers); False: in this process
    transparent: bool = False  # alpha = coverage instead of 1

    def __post_init__(self):
        # Checked and normalised here, so every front end refuses the same values in the same words:
        # np.int64 and np.bool_ are accepted, 2.5 samples, "3" samples, shadows="no" and True samples are not.
        checked = {
            "samples": check_count("samples", self.samples, 1, MAX_SAMPLES),
            "dtype": check_float_type("dtype", self.dtype),
            "method": check_choice("method", self.method, METHODS),
            "shadows": check_flag("shadows", self.shadows),
            "specular": check_flag("specular", self.specular),
            "reflection_depth": check_count("reflection_depth", self.reflection_depth, 0, MAX_REFLECTION_DEPTH),
            "transmission_depth": check_count("transmission_depth", self.transmission_depth, 0,
                                              MAX_TRANSMISSION_DEPTH),
            "tile_size": None if self.tile_size is None else check_count("tile_size", self.tile_size, 1,
                                                                               MAX_RESOLUTION),
            "threads": check_count("threads", self.threads, 1, MAX_THREADS),
            "processes": check_flag("processes", self.processes),
            "transparent": check_flag("transparent", self.transparent),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    @property
    def root_method(self):
        """The root method named by `method` (spheres.RootMethod): the one place the name becomes it."""
        return ROOT_METHODS[self.method]
