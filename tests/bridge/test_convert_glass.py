"""bridge/convert.py's glass, area-light and note conversions, without bpy (algebra: 1e-12)."""

import math

import numpy as np
import pytest

from raytrace_addon.bridge.convert import (
    AREA_FACTOR, POINT_FACTOR, SUN_FACTOR, glass_terms, light_terms, material_notes, surface_terms,
)
from raytrace_addon.core.shading import Lights, Materials

ALGEBRA = 1e-12


@pytest.mark.parametrize("metallic, transmission", [(0.0, 0.0), (0.0, 1.0), (0.0, 0.4), (0.3, 1.0), (1.0, 1.0)])
def test_principled_transmission_mixes_glass_and_the_opaque_terms(metallic, transmission):
    """w = (1 - metallic) transmission of glass; the diffuse and the dielectric highlight keep 1 - transmission
    of the dielectric part; metal is untouched; the glass's highlight is its own Fresnel F0."""
    base, roughness, f0, ior = np.array([0.9, 0.5, 0.2]), 0.2, 0.04, 1.45
    terms = glass_terms(base, metallic, roughness, f0, transmission, ior)
    kd, ks, p, km = surface_terms(base, metallic, roughness, f0)
    w = (1 - metallic) * transmission
    assert terms["transmission"] == pytest.approx(w, abs=ALGEBRA) and terms["ior"] == ior
    np.testing.assert_allclose(terms["kd"], kd * (1 - transmission), rtol=ALGEBRA)
    lobe = (p + 8) / 8
    glass_f0 = ((ior - 1) / (ior + 1)) ** 2
    expected_ks = ((1 - metallic) * ((1 - transmission) * f0 + transmission * glass_f0) + metallic * base) * lobe
    np.testing.assert_allclose(terms["ks"], expected_ks, rtol=ALGEBRA)
    np.testing.assert_allclose(terms["km"], km, rtol=ALGEBRA)
    np.testing.assert_allclose(terms["kt"], np.sqrt(base))  # tinted glass: through a ball (two interfaces), base
    old = glass_terms(base, metallic, roughness, f0, transmission, ior, blender_version=(3, 4, 1))
    np.testing.assert_allclose(old["kt"], base)  # Cycles 3.x tinted each interface by the base colour
    np.testing.assert_array_equal(terms["kr"], 1.0)  # its reflection white (Specular Tint's default)
    Materials(**{key: np.atleast_1d(np.asarray(value))[None] if np.ndim(value) else [value]
                 for key, value in terms.items()})  # the core takes them


def test_a_glass_bsdf_tints_reflection_and_refraction():
    terms = glass_terms((0.2, 0.8, 0.4), 0.0, 0.0, 0.0, 1.0, 1.5, tint_reflection=True)
    np.testing.assert_allclose(terms["kr"], (0.2, 0.8, 0.4))
    np.testing.assert_allclose(terms["kt"], (0.2, 0.8, 0.4))
    np.testing.assert_array_equal(terms["kd"], 0.0)
    assert terms["transmission"] == 1.0


def test_notes_name_each_ignored_feature_once():
    notes = material_notes("Glass", {"transmission": 1.0, "Roughness": 0.3, "Emission Color": (1, 0, 0),
                                     "Emission Strength": 2.0, "Coat Weight": 0.5, "Alpha": 0.5,
                                     "linked": ["Base Color"]})
    assert len(notes) == 5 and all(note.startswith("material 'Glass': ") for note in notes)
    assert any("rough glass" in note for note in notes)
    assert material_notes("Plain", {"Emission Color": (1, 1, 1), "Emission Strength": 0.0, "Alpha": 1.0,
                                    "linked": []}) == []
    assert material_notes("Smooth", {"transmission": 1.0, "Roughness": 0.0}) == []
    assert material_notes("Opaque", {"transmission": 0.0, "Roughness": 0.5}) == []  # a rough dielectric: Blinn-Phong
    assert "rough metal" in material_notes("Brushed", {"Metallic": 1.0, "Roughness": 0.4})[0]
    assert material_notes("Polished", {"Metallic": 1.0, "Roughness": 0.0}) == []


def rotation_about_x(angle):
    m = np.eye(4)
    c, s = math.cos(angle), math.sin(angle)
    m[1:3, 1:3] = [[c, -s], [s, c]]
    return m


@pytest.mark.parametrize("shape, size, size_y, ellipse, half_y", [
    ("SQUARE", 2.0, 9.0, False, 1.0), ("RECTANGLE", 2.0, 0.5, False, 0.25),
    ("DISK", 2.0, 9.0, True, 1.0), ("ELLIPSE", 2.0, 0.5, True, 0.25),
])
def test_area_light_shapes_span_the_lights_axes(shape, size, size_y, ellipse, half_y):
    m = rotation_about_x(0.5)
    m[:3, :3] *= 3.0  # the object's scale scales the light
    m[:3, 3] = (1, 2, 3)
    entry, notes = light_terms("AREA", (1, 1, 1), 10.0, 0.0, m, shape=shape, size=size, size_y=size_y)
    assert notes == [] and entry["kind"] == "AREA" and entry["ellipse"] == ellipse
    np.testing.assert_allclose(entry["axis_u"], 0.5 * size * m[:3, 0], rtol=ALGEBRA)  # 3 x the half side
    np.testing.assert_allclose(entry["axis_v"], half_y * m[:3, 1], rtol=ALGEBRA)
    np.testing.assert_allclose(entry["P"], 10.0 * AREA_FACTOR, rtol=ALGEBRA)
    lights = Lights.from_list([entry])
    assert lights.is_soft(0)


def test_light_versions_spread_and_shadow_switch():
    m = np.eye(4)
    sun, _ = light_terms("SUN", (1, 1, 1), 2.0, 0.0, m, angle=0.2)
    old_sun, _ = light_terms("SUN", (1, 1, 1), 2.0, 0.0, m, angle=0.2, blender_version=(3, 4, 1))
    np.testing.assert_allclose(sun["P"], 2.0 * SUN_FACTOR, rtol=ALGEBRA)
    np.testing.assert_allclose(old_sun["P"], 2.0 * SUN_FACTOR * (1 + math.cos(0.1)) / 2, rtol=ALGEBRA)
    area, _ = light_terms("AREA", (1, 1, 1), 2.0, 0.0, m, size=1.0, blender_version=(3, 4, 1))
    np.testing.assert_allclose(area["P"], 2.0 * AREA_FACTOR * math.pi / 4, rtol=ALGEBRA)
    lamps = {version: light_terms("POINT", (1, 1, 1), 2.0, 0.0, m, radius=0.5, blender_version=version)[0]
             for version in ((3, 4, 1), (4, 0, 2), (5, 0, 1))}
    assert [lamps[v]["lamp_disk"] for v in ((3, 4, 1), (4, 0, 2), (5, 0, 1))] == [True, False, True]
    np.testing.assert_allclose(lamps[(5, 0, 1)]["P"], 2.0 * POINT_FACTOR, rtol=ALGEBRA)
    sphere, _ = light_terms("POINT", (1, 1, 1), 2.0, 0.0, m, radius=0.5, soft_falloff=False)
    assert not sphere["lamp_disk"]
    spot, _ = light_terms("SPOT", (1, 1, 1), 2.0, 0.0, m, spot_size=1.0, spot_blend=0.1, blender_version=(3, 4, 1))
    assert spot["spot_axis_cosine"]
    narrow, notes = light_terms("AREA", (1, 1, 1), 2.0, 0.0, m, size=1.0, spread=math.radians(60))
    assert len(notes) == 1 and "spread" in notes[0]
    _, notes = light_terms("POINT", (1, 1, 1), 2.0, 0.0, m, factors={"diffuse": 1.0, "specular": 0.5})
    assert notes == ["its specular factor 0.5 is ignored (traced as 1)"]
    # Normalize off: P grows by the light's size (measured against Cycles 5.0: test_radiometry.py).
    plain, _ = light_terms("AREA", (1, 1, 1), 2.0, 0.0, m, shape="ELLIPSE", size=2.0, size_y=0.5)
    raw, _ = light_terms("AREA", (1, 1, 1), 2.0, 0.0, m, shape="ELLIPSE", size=2.0, size_y=0.5, normalize=False)
    np.testing.assert_allclose(raw["P"], plain["P"] * math.pi / 4 * 2.0 * 0.5, rtol=ALGEBRA)
    off, _ = light_terms("POINT", (1, 1, 1), 2.0, 0.0, m, casts_shadow=False)
    assert not Lights.from_list([off]).casts_shadow[0]
