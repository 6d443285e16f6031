"""The render's notes: every object the tracer skipped and every feature of the scene it
ignores or approximates, one line each, the skipped objects first.

report_render() makes them (scene.render_notes), reports them and remembers them here, per
scene, for the Render Notes panel to show until the next render: F12 (the engine) and Render
to Image call it when they trace. Kept in memory only: the .blend file is never changed by a note.
"""

import textwrap

from .api import skipped_message
from .scene import render_notes

_last = {}  # scene name -> (lines of its skipped objects, lines of its notes) of its last render
MAX_SHOWN = 12


def skipped_lines(skipped):
    """One line per skipped object, in the reader's own words for why."""
    return [f"'{name}' not rendered: {reason}" for name, reason in skipped]


def remember(scene, notes, skipped=()):
    _last[scene.name_full] = (skipped_lines(skipped), list(notes))


def forget(scene):
    _last.pop(scene.name_full, None)


def recall(scene):
    """The lines of the scene's last render, its skipped objects first (None before any)."""
    kept = _last.get(scene.name_full)
    return None if kept is None else kept[0] + kept[1]


def report_render(report, scene, reading, settings):
    """Remember a render's notes and report them: the notes as INFO, then the skipped objects as
    the last report, a WARNING, so that the status bar (which shows the last report) keeps the
    reason an object is missing rather than a lesser note. Returns the notes."""
    notes = render_notes(reading, settings)
    remember(scene, notes, reading.skipped)
    for note in notes:
        report({"INFO"}, note)
    if reading.skipped:
        report({"WARNING"}, skipped_message(reading.skipped))
    return notes


def wrapped(note, width):
    """A note cut into lines of at most `width` characters (a panel's label does not wrap)."""
    return textwrap.wrap(note, width=max(16, width), subsequent_indent="  ") or [""]


def label_width(region_width=None, ui_scale=1.0):
    """The characters a panel's label shows whole in a region `region_width` pixels wide (None: 60):
    about 7 pixels a character at scale 1, less the box's margins."""
    return 60 if region_width is None else int((region_width - 40 * ui_scale) / (7.0 * ui_scale))


def draw(layout, scene, region_width=None, ui_scale=1.0):
    """The last render's skipped objects, then its notes, in a box, each wrapped to the panel's
    width (pixels, if known)."""
    kept = _last.get(scene.name_full)
    if kept is None:
        return
    skipped, notes = kept
    box = layout.box()
    if not skipped and not notes:
        box.label(text="Last render: everything in the scene was modelled", icon="CHECKMARK")
        return
    width = label_width(region_width, ui_scale)
    if skipped:
        box.label(text=f"Skipped {len(skipped)} object{'s' if len(skipped) != 1 else ''}", icon="ERROR")
        _lines(box.column(align=True), skipped, width)
    if notes:
        box.label(text=f"{len(notes)} note{'s' if len(notes) != 1 else ''}", icon="INFO")
        _lines(box.column(align=True), notes, width)


def _lines(col, lines, width):
    for line in lines[:MAX_SHOWN]:
        for part in wrapped(line, width):
            col.label(text=part)
    if len(lines) > MAX_SHOWN:
        col.label(text=f"... and {len(lines) - MAX_SHOWN} more (in the Info editor's reports)")
