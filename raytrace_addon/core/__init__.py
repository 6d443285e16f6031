"""The textbook ray tracer in numpy: camera frame -> viewing rays -> intersection
-> shading -> image. It never imports bpy or mathutils."""

from .aggregate import Aggregate
from .camera import Camera, CameraError, CameraRays, look_at, orthonormal_frame, viewing_rays
from .film import AUX_OUTPUTS, LINEAR, SRGB8, Film, RenderResult
from .hit import MISS, HitRecord
from .rays import ParallelRays, Rays, RaysToPoint
from .render import TileTracer, render
from .scene import SceneData, Settings
from .shading import Lights, Materials
from .spheres import ROBUST, ROBUST_ROOTS, TEXTBOOK, TEXTBOOK_ROOTS, GeometryError, RootMethod, Shapes, nearest_hit

__all__ = [
    "AUX_OUTPUTS", "Aggregate", "Camera", "CameraError", "CameraRays", "Film", "GeometryError", "HitRecord",
    "LINEAR", "Lights", "MISS", "Materials", "ParallelRays", "ROBUST", "ROBUST_ROOTS", "Rays", "RaysToPoint",
    "RenderResult", "RootMethod", "SRGB8", "SceneData", "Settings", "Shapes", "TEXTBOOK", "TEXTBOOK_ROOTS",
    "TileTracer", "look_at", "nearest_hit", "orthonormal_frame", "render", "viewing_rays",
]
