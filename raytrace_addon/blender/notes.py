"""The render's notes: every feature of the scene the tracer ignores or approximates, one line each.

scene.render_notes(reading, settings) makes them; F12 (the engine) and Render to Image report
them when they trace, and remember them here, per scene, for the panel to show until the next
render. Kept in memory only: the .blend file is never changed by a note.
"""

_last = {}  # scene name -> the notes of its last render
MAX_SHOWN = 12


def remember(scene, notes):
    _last[scene.name_full] = list(notes)


def recall(scene):
    """The notes of the scene's last render (None before any)."""
    return _last.get(scene.name_full)


def draw(layout, scene):
    notes = recall(scene)
    if notes is None:
        return
    box = layout.box()
    if not notes:
        box.label(text="Last render: everything in the scene was modelled", icon="CHECKMARK")
        return
    box.label(text=f"Last render: {len(notes)} note{'s' if len(notes) != 1 else ''}", icon="INFO")
    col = box.column(align=True)
    for note in notes[:MAX_SHOWN]:
        col.label(text=note)
    if len(notes) > MAX_SHOWN:
        col.label(text=f"... and {len(notes) - MAX_SHOWN} more (in the Info editor's reports)")
