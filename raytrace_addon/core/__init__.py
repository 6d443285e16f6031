"""The textbook ray tracer in numpy: camera frame -> viewing rays -> intersection
-> shading -> image. It never imports bpy or mathutils."""

from .aggregate import Aggregate
from .camera import Camera, CameraError, CameraRays, look_at, orthonormal_frame, viewing_rays
from .hit import MISS, HitRecord
from .rays import ParallelRays, Rays, RaysToPoint
from .render import AUX_OUTPUTS, RenderResult, TileTracer, render
from .scene import SceneData, Settings
from .shading import Lights, Materials
from .spheres import ROBUST, TEXTBOOK, GeometryError, Shapes, nearest_hit

__all__ = [
    "AUX_OUTPUTS", "Aggregate", "Camera", "CameraRays", "ParallelRays", "RaysToPoint", "CameraError", "GeometryError", "HitRecord", "Lights", "MISS",
    "Materials", "ROBUST", "Rays", "RenderResult", "SceneData", "Settings", "Shapes", "TEXTBOOK",
    "TileTracer", "look_at", "nearest_hit", "orthonormal_frame", "render", "viewing_rays",
]
