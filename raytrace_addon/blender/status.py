"""A modal operator's progress in the status bar of every window that has one.

workspace.status_text_set() stores the text on the workspace but redraws only the status bar of
the context's window; a modal run's context is the window with focus, which after Render to Image
or Verify opens a render window of its own is that window, and a render window has no status bar.
So the text is set once per window showing the workspace: each redraws its own status bar.
"""

import bpy


def show(context, text):
    """Set (None: clear) the status-bar text of the context's workspace in every window showing it."""
    workspace, window_manager = context.workspace, context.window_manager
    if workspace is None or window_manager is None:
        return
    for window in window_manager.windows:
        if window.workspace == workspace:
            with context.temp_override(window=window):
                bpy.context.workspace.status_text_set(text)
