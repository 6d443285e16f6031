"""bpy.ops.raytrace.pick_pixel: choose the pixel (i, j) to explain by clicking it.

Click on the rendered image in an Image Editor, or in the 3D View's camera
view (inside the camera's frame); Esc or a right click leaves the pixel as it
was. The raster is the render's (nx x ny): a click on an image of another size
(a Verify picture at a lower resolution, say) is scaled to it.
"""

import bpy

from ..bridge.convert import render_size

HELP = "Click a pixel in the Image Editor or in the camera view; Esc or right click: cancel"


def raster_size(scene):
    render = scene.render
    return render_size(render.resolution_x, render.resolution_y, render.resolution_percentage)


def pixel_of_fraction(x, y, nx, ny):
    """(i, j) of a point at fractions x, y across the raster (0..1 from the lower left), or None outside."""
    if not (0.0 <= x < 1.0 and 0.0 <= y < 1.0):
        return None
    return min(int(x * nx), nx - 1), min(int(y * ny), ny - 1)


def area_under(window, x, y):
    """(area, region) of `window` under window coordinates (x, y): the area's main (WINDOW) region."""
    for area in window.screen.areas:
        if area.x <= x < area.x + area.width and area.y <= y < area.y + area.height:
            for region in area.regions:
                if region.type == "WINDOW" and region.x <= x < region.x + region.width \
                        and region.y <= y < region.y + region.height:
                    return area, region
            return area, None
    return None, None


def fraction_in_image_editor(area, region, x, y):
    """Where (x, y) falls on the Image Editor's image, as fractions of its size (0..1), or None."""
    if area.spaces.active.image is None:
        return None
    u, v = region.view2d.region_to_view(x - region.x, y - region.y)  # image-space 0..1
    return u, v


def fraction_in_camera_view(context, area, region, x, y):
    """Where (x, y) falls in the camera frame of a 3D View in camera view, as fractions, or None."""
    from .viewport import camera_view_rectangle

    view = area.spaces.active.region_3d
    scene = context.scene
    if view.view_perspective != "CAMERA" or scene.camera is None or scene.camera.type != "CAMERA":
        return None
    with context.temp_override(area=area, region=region):
        rectangle = camera_view_rectangle(bpy.context, scene, context.evaluated_depsgraph_get())
    if rectangle is None or rectangle[2] <= 0 or rectangle[3] <= 0:
        return None
    left, bottom, width, height = rectangle
    return (x - region.x - left) / width, (y - region.y - bottom) / height


def pixel_at(context, window, x, y):
    """The render raster's pixel (i, j) under window coordinates (x, y), or None."""
    area, region = area_under(window, x, y)
    if area is None or region is None:
        return None
    if area.type == "IMAGE_EDITOR":
        fraction = fraction_in_image_editor(area, region, x, y)
    elif area.type == "VIEW_3D":
        fraction = fraction_in_camera_view(context, area, region, x, y)
    else:
        fraction = None
    return None if fraction is None else pixel_of_fraction(*fraction, *raster_size(context.scene))


class RAYTRACE_OT_pick_pixel(bpy.types.Operator):
    """Choose the pixel to explain by clicking it in the Image Editor or in the camera view"""

    bl_idname = "raytrace.pick_pixel"
    bl_label = "Pick Pixel"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.window is None or getattr(context.scene, "raytrace", None) is None:
            if hasattr(cls, "poll_message_set"):
                cls.poll_message_set("Picking needs Blender's window")
            return False
        return True

    def invoke(self, context, event):
        context.window_manager.modal_handler_add(self)
        context.window.cursor_modal_set("EYEDROPPER")
        context.workspace.status_text_set(HELP)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type in {"ESC", "RIGHTMOUSE"} and event.value == "PRESS":
            self.finish(context)
            return {"CANCELLED"}
        if event.type == "LEFTMOUSE" and event.value == "PRESS":
            pixel = pixel_at(context, context.window, event.mouse_x, event.mouse_y)
            if pixel is None:
                self.report({"WARNING"}, "Not on the image or the camera frame: " + HELP)
                return {"RUNNING_MODAL"}
            settings = context.scene.raytrace
            settings.explain_pixel_i, settings.explain_pixel_j = pixel
            self.report({"INFO"}, f"Pixel (i, j) = ({pixel[0]}, {pixel[1]})")
            self.finish(context)
            return {"FINISHED"}
        return {"PASS_THROUGH"} if event.type in {"MIDDLEMOUSE", "WHEELUPMOUSE", "WHEELDOWNMOUSE",
                                                  "TRACKPADPAN", "TRACKPADZOOM", "MOUSEMOVE"} \
            else {"RUNNING_MODAL"}

    def finish(self, context):
        context.window.cursor_modal_restore()
        context.workspace.status_text_set(None)
        for area in context.screen.areas:
            area.tag_redraw()


classes = (RAYTRACE_OT_pick_pixel,)
