"""The integrator's passes over only the rows a term can change give what the passes over every row give."""

import numpy as np

from raytrace_addon.core.camera import pixel_rays
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.integrator import Integrator
from raytrace_addon.core.scene import Settings


def test_highlights_only_where_ks_is_positive():
    """Blinn-Phong runs only on the lit rows whose material has ks > 0; on the others (the demo's
    ground, ks = 0) it adds exactly 0, so the colours equal those of the pass over every lit row,
    mirror bounces included."""
    scene, camera = demo_scene(), demo_camera(64, 36)
    integrator = Integrator(scene, Settings())
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, 1)
    hit = integrator.aggregate.nearest_hit(rays)
    seen = hit.object_index[hit.hit]
    assert (~integrator.shiny[seen]).mean() > 0.3 and integrator.shiny[seen].mean() > 0.1
    got = integrator.shade(rays, hit)
    integrator.shiny[:] = True
    np.testing.assert_array_equal(integrator.shade(rays, hit), got)
