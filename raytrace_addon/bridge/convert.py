"""Blender's values <-> the core's terms, both directions in one place (bpy-free).

The scene reader (blender/scene.py) reads values out of bpy and calls the Blender -> core
half; the scene builders (demo, practice, bench, tests) call the core -> Blender
half, so that what they build reads back as what they meant. Every function here
takes and returns plain numbers, tuples and numpy arrays (a settings group is
read by attribute), so all of it is tested without bpy (tests/bridge/test_convert.py).
docs/scene.md states each rule with its reason and measurement.

- camera: render_size, image_window, camera_frame <-> camera_settings, frame_matrix
- materials: principled_f0, surface_terms <-> principled_parameters, glass_terms, material_notes,
  material_note_texts
- notes: summarised_notes (notes of one kind about many materials or lights said once)
- lights: light_terms <-> light_strength, and the power factors
- settings: resolve_settings, the one place scene.raytrace and overrides become core.Settings
"""

import math
import re
from dataclasses import fields

import numpy as np

from ..core.camera import ORTHOGRAPHIC, PERSPECTIVE
from ..core.errors import SettingTypeError, UserError
from ..core.scene import Settings


class SceneError(UserError):
    """A scene the tracer cannot read; the message is for the user."""


# --- camera -------------------------------------------------------------------

# Below this ratio of smallest to largest axis length a camera's frame is flat.
ZERO_SCALE_RATIO = 1e-12
# A camera frame whose normalised axes are further than this from orthogonal
# (a parent scaled non-uniformly and rotated: Blender renders a skewed image).
CAMERA_SHEAR_TOLERANCE = 1e-5
# The sensor width the core -> Blender direction builds cameras with (Blender's default).
SENSOR_WIDTH = 36.0


def render_size(resolution_x, resolution_y, percentage):
    """nx, ny as Blender renders them: resolution * percentage // 100 (integer arithmetic)."""
    nx = resolution_x * percentage // 100
    ny = resolution_y * percentage // 100
    return max(nx, 1), max(ny, 1)


def image_window(projection, nx, ny, pixel_aspect, sensor_fit, sensor_width, sensor_height,
                 lens, ortho_scale, shift_x, shift_y):
    """(l, r, b, t, d) of Blender's view plane (BKE_camera_params_compute_viewplane).

    The fitted side of the frame spans 1 (perspective, at d = lens / sensor, as
    Camera.view_frame draws it) or ortho_scale (orthographic, world units).
    Shift moves the window by shift times that fitted side.
    """
    aspect_x, aspect_y = pixel_aspect
    width, height = nx * aspect_x, ny * aspect_y
    if sensor_fit == "AUTO":
        horizontal = width >= height
    else:
        horizontal = sensor_fit == "HORIZONTAL"
    # AUTO fits the sensor width to the longer side; VERTICAL uses the height.
    sensor = sensor_height if sensor_fit == "VERTICAL" else sensor_width
    if horizontal:
        half_x, half_y = 0.5, 0.5 * height / width
    else:
        half_x, half_y = 0.5 * width / height, 0.5
    scale = ortho_scale if projection == ORTHOGRAPHIC else 1.0
    l, r = scale * (shift_x - half_x), scale * (shift_x + half_x)
    b, t = scale * (shift_y - half_y), scale * (shift_y + half_y)
    d = 1.0 if projection == ORTHOGRAPHIC else lens / sensor
    return l, r, b, t, d


def camera_frame(matrix_world, name="the camera"):
    """e, u, v, w and whether the frame is mirrored, from a camera's 4x4 world matrix.

    Blender normalises each axis and keeps its sign, so a mirrored camera
    (an odd number of negative scales) renders a mirrored image: its frame is
    left-handed, and the core's Camera takes it as mirrored=True.
    Raises SceneError for a matrix that is not finite, flat or sheared.
    """
    m = np.asarray(matrix_world, dtype=np.float64)
    if not np.isfinite(m).all():
        raise SceneError(f"{name}'s world matrix is not finite (a NaN or infinite location, rotation or scale): "
                         "it has no view")
    e = m[:3, 3].copy()
    axes = m[:3, :3]
    lengths = np.linalg.norm(axes, axis=0)
    if not np.isfinite(lengths).all():
        raise SceneError(f"{name} is scaled beyond floating point: it has no view")
    if lengths.min() <= ZERO_SCALE_RATIO * max(lengths.max(), 1e-300):
        raise SceneError(f"{name} is scaled to zero along an axis: it has no view")
    u, v, w = (axes[:, k] / lengths[k] for k in range(3))
    shear = max(abs(u @ v), abs(v @ w), abs(w @ u))
    if shear > CAMERA_SHEAR_TOLERANCE:
        raise SceneError(
            f"{name}'s axes are not perpendicular (a parent scaled non-uniformly and rotated): "
            "Blender would render a skewed view that a camera frame u, v, w cannot describe"
        )
    return e, u, v, w, bool(np.cross(u, v) @ w < 0)


def camera_settings(camera):
    """Blender camera data, raster and pixel aspect that give a core.Camera's window (the inverse of image_window).

    Returns (camera data properties, (nx, ny), (pixel_aspect_x, pixel_aspect_y)).
    The fitted side (the wider one in pixels times aspect, as sensor fit AUTO
    chooses) spans ortho_scale, or 1 at d = lens / sensor; shift moves the
    window's centre by that side.
    """
    pixel_w, pixel_h = (camera.r - camera.l) / camera.nx, (camera.t - camera.b) / camera.ny
    aspect = pixel_w / pixel_h
    aspect_x, aspect_y = (aspect, 1.0) if aspect >= 1.0 else (1.0, 1.0 / aspect)
    width, height = camera.r - camera.l, camera.t - camera.b
    side = width if camera.nx * aspect_x >= camera.ny * aspect_y else height
    settings = {
        "type": "PERSP" if camera.is_perspective else "ORTHO",
        "sensor_fit": "AUTO", "sensor_width": SENSOR_WIDTH,
        "shift_x": 0.5 * (camera.l + camera.r) / side, "shift_y": 0.5 * (camera.b + camera.t) / side,
        "clip_start": max(camera.clip_start, 1e-6),
        "clip_end": camera.clip_end if np.isfinite(camera.clip_end) else 1e6,
    }
    if camera.is_perspective:
        settings["lens"] = SENSOR_WIDTH * camera.d / side
    else:
        settings["ortho_scale"] = side
    return settings, (camera.nx, camera.ny), (aspect_x, aspect_y)


def frame_matrix(camera):
    """The 4x4 world matrix (numpy) of a camera object with frame e, u, v, w (the inverse of camera_frame)."""
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = camera.u, camera.v, camera.w, camera.e
    return m


def projection_of(camera_type):
    """The core's projection for a Blender camera type 'PERSP' or 'ORTHO' (the reader refuses 'PANO')."""
    return ORTHOGRAPHIC if camera_type == "ORTHO" else PERSPECTIVE


# --- materials ------------------------------------------------------------------

# Phong exponents from roughness stay in this range: p -> inf is a point highlight.
MAX_PHONG_EXPONENT = 1000.0
WHITE = (1.0, 1.0, 1.0)
# Relative agreement demanded of an inverted material in float64, before
# Blender's float32 sockets round it: only algebra lies between the two.
INVERSION_TOLERANCE = 1e-9
# The largest dielectric F0 of Blender's sliders: Specular 1 (3.x), or Specular
# IOR Level 1 at IOR 1.5 (4.x, 5.0).
MAX_F0 = 0.08
# F0 = 0.08 x Specular in Blender 3.x's Principled BSDF and in a material's viewport settings.
SPECULAR_F0 = 0.08


def principled_f0(ior=None, specular_ior_level=None, specular=None):
    """Dielectric reflectance at normal incidence of a Principled BSDF.

    Blender 4.x and 5.0 (specular_ior_level given): F0 = ((IOR - 1) / (IOR + 1))^2 * 2 level.
    Blender 3.x: F0 = 0.08 * Specular. Both give 0.04 by default.
    """
    if specular_ior_level is not None:
        ior = 1.5 if ior is None else float(ior)
        return ((ior - 1.0) / (ior + 1.0)) ** 2 * 2.0 * float(specular_ior_level)
    return SPECULAR_F0 * (0.5 if specular is None else float(specular))


def phong_exponent(roughness):
    """p = 2 / alpha^2 - 2 with alpha = roughness^2 (Blender's GGX alpha), clamped to [1, 1000]."""
    alpha = roughness * roughness
    if alpha == 0.0:
        return MAX_PHONG_EXPONENT
    return min(max(2.0 / (alpha * alpha) - 2.0, 1.0), MAX_PHONG_EXPONENT)


def surface_terms(base, metallic, roughness, f0):
    """kd, ks, p, km from Principled-style parameters (docs/scene.md, 'Materials')."""
    base = np.asarray(base, dtype=np.float64)
    metallic = min(max(float(metallic), 0.0), 1.0)
    roughness = min(max(float(roughness), 0.0), 1.0)
    p = phong_exponent(roughness)
    kd = base * (1.0 - metallic)
    # Normalised Blinn-Phong: a reflectance F0 peaks at F0 (p + 8) / 8 times P.
    ks = ((1.0 - metallic) * f0 + metallic * base) * (p + 8.0) / 8.0
    km = metallic * (1.0 - roughness) * base
    return kd, ks, p, km


# Blender 4.0's Principled BSDF (v2) tints a ray through glass once by the base colour, not at each interface.
PRINCIPLED_V2_FROM = (4, 0, 0)


def glass_terms(base, metallic, roughness, f0, transmission, ior, tint_reflection=False, blender_version=None):
    """The core's material terms (a dict of Materials' fields) of a Principled BSDF with
    Transmission, or a Glass BSDF (transmission 1, tint_reflection: its Color tints the
    reflection too).

    Blender's Principled BSDF mixes metal (weight metallic) over a dielectric base, and the
    base mixes glass (weight transmission) with the diffuse-and-specular layer, so
    the opaque terms of surface_terms keep (1 - transmission) of the dielectric part and the
    glass gets w = (1 - metallic) transmission: a smooth interface of index `ior` whose
    refracted light is tinted (kt) so that a ray through a ball, two interfaces, is tinted by the
    base colour in Blender 4.x+ (kt = sqrt(base)) and by its square in 3.x (kt = base: Cycles 3.x
    tinted every interface, as the Glass BSDF still does: measured against Cycles 3.4 and 5.0,
    tests/blender/test_glass_cycles.py), its reflection white (kr), and its
    highlight the Fresnel reflectance ((ior - 1)/(ior + 1))^2 of that interface. Roughness
    sets the highlight's exponent only: the glass itself stays sharp.
    """
    base = np.asarray(base, dtype=np.float64)
    metallic = min(max(float(metallic), 0.0), 1.0)
    transmission = min(max(float(transmission), 0.0), 1.0)
    w = (1.0 - metallic) * transmission
    kd, ks, p, km = surface_terms(base, metallic, roughness, f0)
    dielectric = (1.0 - metallic) * (p + 8.0) / 8.0  # ks of the dielectric per unit F0
    kr = base.copy() if tint_reflection else np.ones(3)
    version = None if blender_version is None else tuple(blender_version)[:3]
    per_interface = tint_reflection or (version is not None and version < PRINCIPLED_V2_FROM)
    kt = base.copy() if per_interface else np.sqrt(base)
    ior = float(ior)
    glass_f0 = ((ior - 1.0) / (ior + 1.0)) ** 2
    return {
        "kd": kd * (1.0 - transmission), "ks": ks - dielectric * transmission * f0 + dielectric * transmission * glass_f0 * kr,
        "p": p, "km": km, "transmission": w, "ior": ior, "kt": kt, "kr": kr,
    }


def material_notes(name, values):
    """One line per feature of material `name` the tracer ignores or approximates (material_note_texts)."""
    return [f"material '{name}': {text}" for text in material_note_texts(values)]


def material_note_texts(values):
    """What the tracer ignores or approximates of a material, one text per feature (without its name).

    values: what the scene reader found, by Blender's input names (absent when the
    node has no such input): 'Emission Strength' with 'Emission Color' (or 3.x 'Emission'),
    'Subsurface Weight' / 'Subsurface', 'Coat Weight' / 'Clearcoat', 'Sheen Weight' /
    'Sheen', 'Alpha', 'Anisotropic', 'Transmission Roughness' (3.x), 'Metallic', 'Roughness',
    'transmission', 'linked' (the names of inputs driven by links: textures) and
    'node' (what the surface is, when it is no BSDF the tracer reads).
    """
    notes = []
    emission = values.get("Emission Color", values.get("Emission"))
    strength = values.get("Emission Strength", 1.0)
    if emission is not None and strength > 0 and max(emission) > 0:
        notes.append("emission is ignored (it neither shows nor lights the scene)")
    for label, keys in (("subsurface scattering", ("Subsurface Weight", "Subsurface")),
                        ("a coat", ("Coat Weight", "Clearcoat")), ("sheen", ("Sheen Weight", "Sheen")),
                        ("anisotropy", ("Anisotropic",))):
        if any(values.get(key, 0.0) > 0 for key in keys):
            notes.append(f"{label} is ignored")
    if values.get("Alpha", 1.0) < 1.0:
        notes.append(f"alpha {values['Alpha']:.3g} is ignored (traced opaque)")
    if values.get("transmission", 0.0) > 0:
        rough = max(values.get("Roughness", 0.0), values.get("Transmission Roughness", 0.0))
        if rough > 0:
            notes.append(f"rough glass (roughness {rough:.3g}) is traced as smooth glass: sharp reflection and refraction")
    if values.get("Metallic", 0.0) > 0 and values.get("Roughness", 0.0) > 0:
        notes.append(f"rough metal (roughness {values['Roughness']:.3g}): its blurred reflection is traced as "
                     "a sharp mirror of (1 - roughness) its strength plus a broad highlight")
    linked = values.get("linked", ())
    if linked:
        notes.append(f"{', '.join(linked)} {'is' if len(linked) == 1 else 'are'} linked (a texture or node): "
                     "the unlinked value is used")
    if values.get("node"):
        notes.append(values["node"])
    return notes


# A note about one thing of the scene: "material 'Steel': rough metal (roughness 0.25): ...".
_SUBJECT_NOTE = re.compile(r"(material|light|object) '(.*?)': (.*)", re.DOTALL)
# A number in a note's text (not inside a word): what differs between notes of one kind.
_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")
_ITS = re.compile(r"\bits\b")  # said of many: their
NAMES_SHOWN = 5  # names a summary gives (all of them, up to this many)


def note_subject(note):
    """The name of the material, light or object a note is about; None for a note about no one thing."""
    found = _SUBJECT_NOTE.fullmatch(note)
    return None if found is None else found.group(2)


def summarised_notes(notes):
    """The notes with those of one kind said once: notes about different materials (lights,
    objects) whose texts differ only in their numbers become one, at the place of the first,
    naming the first few and giving each differing number as its range:

        "63 materials (sphere_7, sphere_10, sphere_12, sphere_33 and 59 more): rough metal
        (roughness 0.0007 to 0.47): their blurred reflection is traced as a sharp mirror of
        (1 - roughness) their strength plus a broad highlight"

    A kind met once, and a note about no one thing ("shadows are off in the settings"), stays as it is.
    """
    groups = {}  # (subject, text with its numbers taken out) -> [(name, text)]
    order = []  # each note, or the key of its group
    for note in notes:
        found = _SUBJECT_NOTE.fullmatch(note)
        if found is None:
            order.append(note)
            continue
        subject, name, text = found.groups()
        key = (subject, _NUMBER.sub("#", text))
        if key not in groups:
            groups[key] = []
            order.append(key)
        groups[key].append((name, text))
    return [item if isinstance(item, str) else _one_note_for(item[0], groups[item]) for item in order]


def _one_note_for(subject, members):
    if len(members) == 1:
        name, text = members[0]
        return f"{subject} '{name}': {text}"
    numbers = [_NUMBER.findall(text) for _, text in members]
    ranges = iter([_number_range(values) for values in zip(*numbers)])
    text = _NUMBER.sub(lambda _: next(ranges), members[0][1])
    names = [name for name, _ in members]
    if len(names) <= NAMES_SHOWN:
        shown = ", ".join(names)
    else:
        shown = ", ".join(names[:NAMES_SHOWN - 1]) + f" and {len(names) - NAMES_SHOWN + 1} more"
    return f"{len(members)} {subject}s ({shown}): {_ITS.sub('their', text)}"


def _number_range(values):
    """One number as written if all are the same, else 'smallest to largest' as written."""
    if len(set(values)) == 1:
        return values[0]
    low, high = min(values, key=float), max(values, key=float)
    return f"{low} to {high}"


def principled_parameters(kd, ks, p, km):
    """Base colour, metallic, roughness and F0 that surface_terms maps to (kd, ks, p, km).

    Inverts docs/scene.md's rules: p = 2 / roughness^4 - 2, km = metallic (1 - roughness) base,
    kd = base (1 - metallic), ks = ((1 - metallic) F0 + metallic base) (p + 8) / 8. The clamped
    p = 1000 holds every roughness up to (2 / 1002)^(1/4): roughness 0 (a perfect mirror) is
    tried first, then the one a pure metal's km / ks gives (a polished metal of small roughness,
    as the One Weekend rebuild's fuzz below 0.21).
    Raises ValueError when no Principled BSDF with its sliders in range (base colour and
    metallic in [0, 1], F0 in [0, MAX_F0]) has these terms.
    """
    kd, ks, km = (np.asarray(a, dtype=np.float64) for a in (kd, ks, km))
    p = float(p)
    lobe = ks * 8.0 / (p + 8.0)  # (1 - metallic) F0 + metallic base
    if p < MAX_PHONG_EXPONENT:
        candidates = [(2.0 / (p + 2.0)) ** 0.25]
    else:
        largest = (2.0 / (MAX_PHONG_EXPONENT + 2.0)) ** 0.25
        candidates = [0.0, min(max(1.0 - km.sum() / lobe.sum(), 0.0), largest) if lobe.sum() > 0.0 else 0.0]
    for roughness in candidates:
        metal = km / (1.0 - roughness)  # metallic * base
        base = kd + metal
        metallic = float(metal.sum() / base.sum()) if base.sum() > 0.0 else 0.0
        f0 = float(np.mean(lobe - metal) / (1.0 - metallic)) if metallic < 1.0 else 0.0
        terms = surface_terms(base, metallic, roughness, f0)
        in_range = (0.0 <= base.min() and base.max() <= 1.0 and 0.0 <= metallic <= 1.0
                    and 0.0 <= f0 <= MAX_F0 * (1.0 + INVERSION_TOLERANCE))
        same = all(np.allclose(got, want, rtol=INVERSION_TOLERANCE, atol=1e-12)
                   for got, want in zip(terms, (kd, ks, p, km)))
        if in_range and same:
            return base, metallic, roughness, f0
    raise ValueError(f"kd {kd}, ks {ks}, p {p}, km {km}: no Principled BSDF has these terms (docs/scene.md)")


def glass_parameters(kd, ks, p, km, transmission, ior, kt, kr, blender_version=None):
    """Base colour, metallic, roughness, F0, transmission and IOR of a Principled BSDF whose
    glass_terms are these Materials fields (the inverse direction, for a dielectric glass), in
    the Blender of blender_version (None: the newest).

    The base colour is the refraction's tint through both interfaces of a ball, kt^2 (from 4.0;
    the tint kt itself in 3.x, which tinted each interface), the roughness comes from p as for an opaque
    surface, and F0 (the specular layer under the glass's own Fresnel highlight) from what is
    left of ks, which transmission 1 leaves free: then the IOR's own reflectance is used.
    Raises ValueError for what no Principled BSDF gives: metal or tinted reflection on glass.
    """
    kd, ks, km, kt, kr = (np.asarray(a, dtype=np.float64) for a in (kd, ks, km, kt, kr))
    p, transmission, ior = float(p), float(transmission), float(ior)
    roughness = 0.0 if p >= MAX_PHONG_EXPONENT else (2.0 / (p + 2.0)) ** 0.25
    glass_f0 = ((ior - 1.0) / (ior + 1.0)) ** 2
    lobe = ks * 8.0 / (p + 8.0)  # (1 - t) F0 + t glass_f0 for a white reflection
    f0 = float(np.mean(lobe - transmission * glass_f0) / (1.0 - transmission)) if transmission < 1.0 else glass_f0
    version = None if blender_version is None else tuple(blender_version)[:3]
    base = kt if version is not None and version < PRINCIPLED_V2_FROM else kt * kt
    back = glass_terms(base, 0.0, roughness, f0, transmission, ior, blender_version=blender_version)
    want = {"kd": kd, "ks": ks, "p": p, "km": km, "transmission": transmission, "ior": ior, "kt": kt, "kr": kr}
    same = all(np.allclose(back[name], value, rtol=INVERSION_TOLERANCE, atol=1e-12) for name, value in want.items())
    if not (same and 0.0 <= f0 <= MAX_F0 * (1.0 + INVERSION_TOLERANCE) and 0.0 <= kt.min() and kt.max() <= 1.0):
        raise ValueError(f"glass kd {kd}, ks {ks}, p {p}, km {km}, transmission {transmission}, kt {kt}, kr {kr}: "
                         "no Principled BSDF has these terms (docs/scene.md)")
    return base, 0.0, roughness, f0, transmission, ior


# --- lights -----------------------------------------------------------------------

# Blender light power -> the core's P (docs/scene.md, 'Lights'). Cycles: a point
# light of power W has intensity W / (4 pi) per steradian, and a white Lambert
# surface turns irradiance E into radiance E / pi; the core's lambert is
# kd P (n.l), so P = W / (4 pi^2) at unit distance. A sun of strength S (W/m^2)
# gives P = S / pi. An area light of power W and area A has radiance W / (pi A),
# W cos(theta) / pi per steradian: P = W / pi^2 at unit distance along its normal,
# times cos(theta) (core.shading.light_P).
POINT_FACTOR = 1.0 / (4.0 * math.pi ** 2)
SUN_FACTOR = 1.0 / math.pi
AREA_FACTOR = 1.0 / math.pi ** 2
POWER_FACTORS = {"SUN": SUN_FACTOR, "POINT": POINT_FACTOR, "SPOT": POINT_FACTOR, "AREA": AREA_FACTOR}
AREA_SHAPES = ("SQUARE", "RECTANGLE", "DISK", "ELLIPSE")
# Cycles before 4.0 lit a point from a lamp of radius R as from a disk of radius R facing it;
# 4.0 made the lamp a sphere, and 4.1's Soft Falloff (on by default) brings the disk's falloff back.
# A 3.x sun of angle 2a delivers (1 + cos a) / 2 of its strength to a surface facing it, a 4.x+
# sun all of it; a 3.x area light has radiance W / (4 A), pi / 4 of 4.x's W / (pi A); a 3.x spot
# also dims by the cosine from its axis (measured against Cycles 3.4 and 5.0:
# tests/blender/test_radiometry.py, test_scene_reader.py).
SPHERE_LIGHTS_FROM = (4, 0, 0)
SOFT_FALLOFF_FROM = (4, 1, 0)


def _left_out(light_type, P, energy, direction):
    """Why a light is left out whole (a note), or None."""
    if (P < 0).any():
        return f"its power is negative (energy {float(energy):g}): the light is left out"
    if light_type != "POINT" and not np.linalg.norm(direction) > 0:  # its object scaled to 0 along its axis
        return "its object is scaled to 0, so it has no direction: the light is left out"
    return None


def light_terms(light_type, colour, energy, exposure, matrix_world, spot_size=None, spot_blend=None,
                shape="SQUARE", size=0.0, size_y=0.0, angle=0.0, radius=0.0, casts_shadow=True,
                spread=math.pi, soft_falloff=None, normalize=True, factors=None, blender_version=None):
    """A core light dict for a Blender light's values, and the notes on what is approximated.

    colour: the light's colour (times its blackbody colour when it uses a
    temperature); energy and exposure: its power (W, or W/m^2 for a sun) and 2^exposure.
    An area light's shape and size (size_y for a rectangle or ellipse) span its local x
    and y axes as the object's matrix scales them; a sun's angle is its angular diameter;
    radius (shadow_soft_size) makes a point or spot light a disk facing each point it lights
    (soft_falloff on, Blender 4.1+'s default, or a Blender before 4.0, whose lights have no such
    switch: soft_falloff None) or a sphere (soft_falloff off, or Blender 4.0). casts_shadow:
    the light's own shadow switch. normalize off (Blender 4.x+'s "Normalize"): the power is per
    unit of the light's size, so P grows by its area (an area light), 4 pi R^2 (a lamp of radius R;
    4 at R = 0) or pi sin^2 a (a sun of angle 2a; 1 at 0), as measured against Cycles 5.0.
    factors: the light's Diffuse, Specular, ... multipliers by name (Blender 4.x+): any but 1 is a note.
    blender_version: whose Cycles to match (None: the newest's).
    Returns (None, [reason]) for a light type the tracer does not model.
    """
    m = np.asarray(matrix_world, dtype=np.float64)
    factor = POWER_FACTORS.get(light_type)
    if factor is None:
        return None, [f"light type {light_type} is not supported: it is left out"]
    P = np.asarray(colour, dtype=np.float64)[:3] * float(energy) * 2.0 ** float(exposure) * factor
    position, direction = m[:3, 3].copy(), -m[:3, 2]
    left_out = _left_out(light_type, P, energy, direction)
    if left_out:
        return None, [left_out]
    if not normalize:
        P = P * unnormalized_factor(light_type, m, shape, size, size_y, angle, radius)
    entry = {"kind": light_type, "P": P, "casts_shadow": bool(casts_shadow)}
    notes = [f"its {name} factor {value:.3g} is ignored (traced as 1)"
             for name, value in (factors or {}).items() if value != 1.0]
    version = None if blender_version is None else tuple(blender_version)[:3]
    old = version is not None and version < SPHERE_LIGHTS_FROM  # None: the newest Blender's rules
    if light_type == "SUN":
        entry.update(direction=direction, angle=min(float(angle), math.pi))  # 180 deg: float32 pi > pi
        if old:  # Cycles 3.x: the sun's cone delivers its mean cosine (1 + cos a) / 2 of the strength
            entry["P"] = P * 0.5 * (1.0 + math.cos(0.5 * float(angle)))
        return entry, notes
    entry["position"] = position
    if light_type in ("POINT", "SPOT"):
        entry["radius"] = float(radius)
        # Without a Soft Falloff switch: a disk before 4.0, a sphere in 4.0.
        entry["lamp_disk"] = bool(soft_falloff) if soft_falloff is not None else not (
            version is not None and SPHERE_LIGHTS_FROM <= version < SOFT_FALLOFF_FROM)
    if light_type == "SPOT":
        entry.update(direction=direction, spot_cos=math.cos(0.5 * float(spot_size)), spot_blend=float(spot_blend),
                     spot_axis_cosine=old)
    if light_type == "AREA":
        if old:  # Cycles 3.x: an area light's radiance is W / (4 A), not W / (pi A)
            entry["P"] = P * (math.pi / 4.0)
        if shape not in AREA_SHAPES:
            return None, [f"area light shape {shape} is not supported: it is left out"]
        height = float(size) if shape in ("SQUARE", "DISK") else float(size_y)
        entry.update(direction=direction, axis_u=0.5 * float(size) * m[:3, 0], axis_v=0.5 * height * m[:3, 1],
                     ellipse=shape in ("DISK", "ELLIPSE"))
        if spread < math.pi * (1.0 - 1e-6):
            notes.append(f"its spread ({math.degrees(spread):.3g} deg) is ignored: it shines into its whole front half-space")
    return entry, notes


def unnormalized_factor(light_type, matrix_world, shape, size, size_y, angle, radius):
    """How much brighter a light whose Normalize is off is than the normalised one (Cycles 5.0, measured)."""
    if light_type == "AREA":
        height = size if shape in ("SQUARE", "DISK") else size_y
        scale = np.linalg.norm(matrix_world[:3, 0]) * np.linalg.norm(matrix_world[:3, 1])
        rectangle = float(size) * float(height) * scale
        return rectangle * (math.pi / 4.0 if shape in ("DISK", "ELLIPSE") else 1.0)
    if light_type == "SUN":
        return math.pi * math.sin(0.5 * angle) ** 2 if angle > 0 else 1.0
    return 4.0 * math.pi * radius * radius if radius > 0 else 4.0


def light_strength(P, light_type):
    """(colour, energy) of a Blender light whose light_terms give the core's P (the inverse direction).

    The colour is P over its largest component (Blender's colours stay in [0, 1]).
    """
    P = np.asarray(P, dtype=np.float64)
    brightest = float(P.max())
    if not brightest > 0.0:
        return (0.0, 0.0, 0.0), 0.0
    return tuple(P / brightest), brightest / POWER_FACTORS[light_type]


# --- settings -----------------------------------------------------------------------

SETTING_NAMES = tuple(f.name for f in fields(Settings))


def check_setting_names(settings):
    """Refuse keyword arguments that are not core.Settings fields (a TypeError, as Python does)."""
    unknown = sorted(set(settings) - set(SETTING_NAMES))
    if unknown:
        raise SettingTypeError(f"unknown setting(s) {', '.join(unknown)}; choose from {', '.join(SETTING_NAMES)}")


def scene_setting_keys(props):
    """core.Settings keys from a scene.raytrace settings group; {} for None (the add-on not registered)."""
    if props is None:
        return {}
    return {
        "samples": int(props.samples),
        "dtype": str(props.precision),
        "method": str(props.method),
        "shadows": bool(props.shadows),
        "specular": bool(props.specular),
        "reflection_depth": int(props.reflection_depth),
    }


def resolve_settings(props=None, overrides=None, film_transparent=None, threads=None):
    """The core.Settings of a trace: scene.raytrace (props; None where the add-on is not
    registered), then the render's film transparency (engine renders only) and the scene's
    Performance > Threads (`threads`: worker processes), then `overrides`.

    The one place where settings are resolved: the API, the engine, verify and
    explain all call it. Raises SettingTypeError (a TypeError) for an unknown
    override name, and core.Settings' SettingError for a value it refuses.
    """
    overrides = dict(overrides or {})
    check_setting_names(overrides)
    keys = scene_setting_keys(props)
    if film_transparent is not None:
        keys["transparent"] = bool(film_transparent)
    if threads is not None:
        keys["threads"] = int(threads)
    return Settings(**{**keys, **overrides})
