"""Blender's ray casts for Verify, object by object: scene.ray_cast's answer without its cost.

scene.ray_cast runs every object of the depsgraph through a bound-box test on each call
(89 ms a ray with 20,000 objects, docs/verify.md, "Speed"). ObjectCaster asks the same
question of each object's own Object.ray_cast (Blender's triangle test on the evaluated
mesh's BVH, in the object's space, as scene.ray_cast does) but only for the objects whose
bounding ball the ray comes near, found for all rays at once by the core's packet culling
(core.accel.packets) over a ball around each instance's Blender bound box; the nearest of
their hits is the answer. The culling is Blender's data only (every visible instance of the
depsgraph, its bound box and matrix), never our scene reader's.

Each ray goes into the object's space in float64 and starts just before the object's
bound box (scene.ray_cast moves a far start there too), so Object.ray_cast's float32
rounding is at most scene.ray_cast's. A depsgraph with anything else that scene.ray_cast
would meet (curves, text, metaballs, geometry-nodes instances of geometry no object owns,
an object in edit mode) has no ObjectCaster: Verify then calls scene.ray_cast.
"""

from dataclasses import dataclass

import numpy as np

from ..core.accel.packets import BallTree, Packets
from ..core.rays import Rays
from ..core.spheres import Shapes, inverse_3x3

# Object types scene.ray_cast never meets: nothing of theirs is a surface.
NO_SURFACE = {"EMPTY", "LIGHT", "CAMERA", "ARMATURE", "LATTICE", "SPEAKER", "LIGHT_PROBE", "LIGHTPROBE"}
# How much a culling ball exceeds its bound box's ball, relative to its radius and place: float32
# hits lie within a few ulps (1.2e-7) of the triangles, and the balls' own arithmetic is float64.
BALL_PAD = 1e-5


@dataclass
class ObjectCaster:
    """Every visible mesh instance of a depsgraph: its original object, world matrix, its inverse,
    and a ball around its bound box (world)."""

    depsgraph: object
    objects: list
    matrices: np.ndarray  # (n, 4, 4) world
    inverses: np.ndarray
    box_lo: np.ndarray  # (n, 3) local bound box
    box_hi: np.ndarray
    tree: BallTree

    @classmethod
    def of(cls, depsgraph):
        """The caster of the depsgraph's instances, or None where scene.ray_cast must be asked."""
        objects, matrices, boxes, box_of_mesh = [], [], [], {}
        for instance in depsgraph.object_instances:
            evaluated = instance.object
            if evaluated.type in NO_SURFACE:
                continue
            original = evaluated.original
            if evaluated.type != "MESH" or original.mode == "EDIT" or not _owns_mesh(original, evaluated, depsgraph):
                return None
            objects.append(original)
            matrices.append(instance.matrix_world.copy())  # the iterator's own matrix changes as it goes
            mesh = evaluated.data.as_pointer()
            if mesh not in box_of_mesh:
                box_of_mesh[mesh] = [corner[:] for corner in evaluated.bound_box]
            boxes.append(box_of_mesh[mesh])
        n = len(objects)
        matrices = np.array(matrices, dtype=np.float64).reshape(n, 4, 4)
        boxes = np.array(boxes, dtype=np.float64).reshape(n, 8, 3)
        lo, hi = boxes.min(axis=1), boxes.max(axis=1)
        world = np.einsum("nij,nkj->nki", matrices[:, :3, :3], boxes) + matrices[:, None, :3, 3]
        centre = 0.5 * (world.min(axis=1) + world.max(axis=1))
        radius = np.linalg.norm(world - centre[:, None], axis=2).max(axis=1) if n else np.zeros(0)
        radius += BALL_PAD * (radius + np.linalg.norm(centre, axis=1)) + 1e-30
        inverses = np.zeros_like(matrices)
        if n:  # closed form: LAPACK's threads wait for a busy core on each small matrix (core.spheres.inverse_3x3)
            with np.errstate(divide="ignore", invalid="ignore"):
                inverses[:, :3, :3] = inverse_3x3(matrices[:, :3, :3])
            if not np.isfinite(inverses).all():
                return None  # an object scaled to nothing along an axis has no local space: scene.ray_cast
            inverses[:, :3, 3] = -np.einsum("nij,nj->ni", inverses[:, :3, :3], matrices[:, :3, 3])
            inverses[:, 3, 3] = 1.0
        return cls(depsgraph, objects, matrices, inverses, lo, hi, BallTree(Shapes.spheres(centre, radius)))

    def cast(self, origins, directions, distances):
        """scene.ray_cast's tuple (found, location, normal, face, object, matrix) for each ray."""
        n = len(origins)
        hits = [(False, None, None, -1, None, None)] * n
        if not n or not self.objects:
            return hits
        origins, directions = np.asarray(origins, dtype=np.float64), np.asarray(directions, dtype=np.float64)
        distances = np.asarray(distances, dtype=np.float64)
        rays = Rays(origins, directions, np.zeros(n), distances)
        batches = list(Packets(rays).pair_batches(self.tree, float(np.finfo(np.float64).eps)))
        ray = np.concatenate([b[0] for b in batches])
        k = np.concatenate([b[1] for b in batches])
        o, d, start, reach = self._local_rays(origins[ray], directions[ray], distances[ray], k)
        met = np.flatnonzero(np.isfinite(start))
        ray, k, found = ray[met], k[met], self._ray_casts(o[met], d[met], start[met], reach[met], k[met])
        if not len(found):
            return hits
        cast_hit = np.array([f[0] for f in found], dtype=bool)
        ray, k = ray[cast_hit], k[cast_hit]
        local = np.array([f[1][:] for f in found if f[0]], dtype=np.float64).reshape(-1, 3)
        normal = np.array([f[2][:] for f in found if f[0]], dtype=np.float64).reshape(-1, 3)
        face = [f[3] for f in found if f[0]]
        world = np.einsum("nij,nj->ni", self.matrices[k, :3, :3], local) + self.matrices[k, :3, 3]
        t = np.einsum("ij,ij->i", world - origins[ray], directions[ray])
        # The nearest hit of each ray: pairs by ray, then by t.
        order = np.lexsort((t, ray))
        first = order[np.r_[True, ray[order][1:] != ray[order][:-1]]] if len(order) else order
        n_world = np.einsum("nji,nj->ni", self.inverses[k, :3, :3], normal)
        n_world /= np.maximum(np.linalg.norm(n_world, axis=1), 1e-300)[:, None]
        for i in first.tolist():
            hits[ray[i]] = (True, _Vector(world[i]), _Vector(n_world[i]), face[i], self.objects[k[i]],
                            _Matrix(self.matrices[k[i]]))
        return hits

    def _local_rays(self, origin, direction, distance, k):
        """Each (ray, instance) pair in the instance's space: unit direction, the start (a box's size
        before the box: a far start's float32 rounding would exceed scene.ray_cast's; inf where the
        ray misses the box) and how far the cast may go from there."""
        inverse = self.inverses[k]
        o = np.einsum("nij,nj->ni", inverse[:, :3, :3], origin) + inverse[:, :3, 3]
        d = np.einsum("nij,nj->ni", inverse[:, :3, :3], direction)
        scale = np.linalg.norm(d, axis=1)
        d /= scale[:, None]
        lo, hi = self.box_lo[k], self.box_hi[k]
        size = np.linalg.norm(hi - lo, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (lo - o) / d, (hi - o) / d
        inside = (o >= lo) & (o <= hi)
        near = np.where(d == 0, np.where(inside, -np.inf, np.inf), np.fmin(t1, t2)).max(axis=1)
        far = np.where(d == 0, np.where(inside, np.inf, -np.inf), np.fmax(t1, t2)).min(axis=1)
        pad = 1e-6 * (size + np.abs(o).max(axis=1))
        entry = np.maximum(near, 0.0)
        local_distance = distance * scale
        missed = (entry > far + pad) | (entry > local_distance + pad)
        start = np.where(missed, np.inf, np.maximum(0.0, entry - size))
        return o, d, start, local_distance - np.where(missed, 0.0, start)

    def _ray_casts(self, o, d, start, reach, k):
        """Object.ray_cast of each pair: (found, location, normal, face) in the object's space."""
        begin = o + start[:, None] * d
        objects, depsgraph = self.objects, self.depsgraph
        return [objects[kk].ray_cast(b, dd, distance=r, depsgraph=depsgraph)
                for b, dd, r, kk in zip(begin.tolist(), d.tolist(), reach.tolist(), k.tolist())]


def _owns_mesh(original, evaluated, depsgraph):
    """Whether Object.ray_cast of `original` meets this instance's mesh: the instance's mesh is the
    original object's own evaluated mesh (not geometry a geometry-nodes instancer made)."""
    own = original.evaluated_get(depsgraph).data
    return own is not None and evaluated.data is not None and own.as_pointer() == evaluated.data.as_pointer()


class _Vector(tuple):
    """A world point or normal as scene.ray_cast hands it: x[:] gives its three floats."""

    def __new__(cls, values):
        return super().__new__(cls, (float(v) for v in values))


class _Matrix:
    """An instance matrix as scene.ray_cast hands it: matrix.translation[:]."""

    def __init__(self, matrix):
        self.translation = tuple(float(v) for v in matrix[:3, 3])
