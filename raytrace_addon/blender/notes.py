"""The render's notes: every feature of the scene the tracer ignores or approximates, one line each.

scene.render_notes(reading, settings) makes them; F12 (the engine) and Render to Image report
them when they trace, and remember them here, per scene, for the panel to show until the next
render. Kept in memory only: the .blend file is never changed by a note.
"""

import textwrap

_last = {}  # scene name -> the notes of its last render
MAX_SHOWN = 12


def remember(scene, notes):
    _last[scene.name_full] = list(notes)


def recall(scene):
    """The notes of the scene's last render (None before any)."""
    return _last.get(scene.name_full)


def wrapped(note, width):
    """A note cut into lines of at most `width` characters (a panel's label does not wrap)."""
    return textwrap.wrap(note, width=max(16, width), subsequent_indent="  ") or [""]


def draw(layout, scene, region_width=None, ui_scale=1.0):
    """The last render's notes in a box, each wrapped to the panel's width (pixels, if known)."""
    notes = recall(scene)
    if notes is None:
        return
    box = layout.box()
    if not notes:
        box.label(text="Last render: everything in the scene was modelled", icon="CHECKMARK")
        return
    box.label(text=f"Last render: {len(notes)} note{'s' if len(notes) != 1 else ''}", icon="INFO")
    # About 7 pixels a character at scale 1, less the box's margins.
    width = 60 if region_width is None else int((region_width - 40 * ui_scale) / (7.0 * ui_scale))
    col = box.column(align=True)
    for note in notes[:MAX_SHOWN]:
        for line in wrapped(note, width):
            col.label(text=line)
    if len(notes) > MAX_SHOWN:
        col.label(text=f"... and {len(notes) - MAX_SHOWN} more (in the Info editor's reports)")
