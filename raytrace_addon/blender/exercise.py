"""A generated exercise as Blender scenes: one scene per camera the problem uses, each built
by blender/practice.py as the practice problems are, construction drawn; the problem's kind
and seed are kept on the scene ("raytrace_exercise"), so the Teaching panel's Exercise section
knows it: the statement goes into a Text when it opens, the solution only when asked for.
The section also checks answers from a Text and grades a student's code (a Text or a file):
only when its button is pressed, never when a file opens.
"""

import functools
import json
import os
import shutil
import tempfile

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..core.errors import UserError
from ..core.exercises import generate
from ..core.exercises.answers import check_answers, report
from ..core.exercises.grade import grade
from ..core.exercises.grade import report as grade_report
from ..core.exercises.sheet import markdown, solution_lines
from .build import RINGS, SEGMENTS, uv_sphere_mesh
from .construction_ops import show_text
from .engine import ENGINE_ID
from .images import OWN_IMAGE
from .practice import build_practice
from .scene import own_depsgraph

EXERCISE_KEY = "raytrace_exercise"


def build_exercise(exercise, scene):
    """Fill the empty `scene` with the exercise's first camera's scene, and a new scene for
    each further camera (projection: orthographic, then perspective); returns the scenes."""
    scenes = []
    for number, practice in enumerate(exercise.practices):
        target = scene if number == 0 else bpy.data.scenes.new(practice.name)
        target.name = practice.name
        build_practice(practice, target)
        target[EXERCISE_KEY] = exercise.name
        scenes.append(target)
    return scenes


def ray_cast_distances(cases):
    """Blender's own scene.ray_cast for each (e, d, c, R) of the grader's intersect cases, on a
    64 x 32 UV sphere of centre c and radius R in a scene of its own (removed afterwards, with
    its mesh: the open file is left as it was): t = (distance along d / |d|), None on a miss."""
    scene = bpy.data.scenes.new("raytrace grading")
    mesh = uv_sphere_mesh("raytrace grading sphere", SEGMENTS, RINGS)
    obj = bpy.data.objects.new("raytrace grading sphere", mesh)
    scene.collection.objects.link(obj)
    found = []
    try:
        for e, d, c, R in cases:
            obj.matrix_world = Matrix.LocRotScale(Vector(c), None, Vector((R, R, R)))
            depsgraph = own_depsgraph(scene)
            depsgraph.update()
            length = float(np.linalg.norm(d))
            hit, location, *_ = scene.ray_cast(depsgraph, Vector(e), Vector(np.asarray(d) / length))
            found.append(float((Vector(location) - Vector(e)).length) / length if hit else None)
    finally:
        bpy.data.objects.remove(obj)
        bpy.data.meshes.remove(mesh)
        bpy.data.scenes.remove(scene)
    return found


# --- the Teaching panel's Exercise section ------------------------------------------------

LAST = {}  # scene name -> {"check": lines, "grade": lines}: what the panel shows last


def own_text(name, body):
    """The Text `name` this add-on made (marked as its images are), written anew; a user's Text of
    that name is never changed: ours is then the first free name ("name.001", ...)."""
    ours = [t for t in bpy.data.texts if t.get(OWN_IMAGE) and t.library is None  # a library's is read-only
            and (t.name == name or t.name.startswith(name + "."))]
    text = min(ours, key=lambda t: t.name, default=None)
    if text is None:
        text = bpy.data.texts.new(name)
        text[OWN_IMAGE] = True
    text.from_string(body)
    return text


def scene_exercise(scene):
    """The Exercise a scene was opened from (kind-seed on the scene), or None."""
    name = scene.get(EXERCISE_KEY) if scene is not None else None
    return _exercise_named(name) if isinstance(name, str) else None


@functools.lru_cache(maxsize=8)
def _exercise_named(name):
    """generate() once per name: the panel asks at every redraw."""
    kind, _, seed = name.rpartition("-")
    try:
        return generate(kind, int(seed))
    except (ValueError, UserError):
        return None


class RAYTRACE_OT_exercise_open(bpy.types.Operator):
    """A new problem of the chosen kind and seed as scenes of its own, its statement in a Text; the solution stays hidden"""

    bl_idname = "raytrace.exercise_open"
    bl_label = "Open Exercise"
    bl_options = {"REGISTER"}

    def execute(self, context):
        props = context.scene.raytrace
        exercise = generate(props.exercise_kind, props.exercise_seed)
        text = own_text(f"Exercise {exercise.name}", markdown(exercise))
        if exercise.practices:
            scenes = build_exercise(exercise, bpy.data.scenes.new(exercise.name))
            for scene in scenes:
                scene.raytrace.exercise_kind, scene.raytrace.exercise_seed = exercise.kind, exercise.seed
                scene.render.engine = ENGINE_ID  # so Properties > Render shows the Teaching panel there
            if context.window is not None:  # none in blender -b: the scenes are made all the same
                context.window.scene = scenes[0]
        show_text(context, text)
        self.report({"INFO"}, f"{exercise.name}: the problem is in the Text '{text.name}'"
                    + (f"; its scene '{exercise.practices[0].name}' is open" if exercise.practices else ""))
        return {"FINISHED"}


class _ExerciseOperator:
    @classmethod
    def poll(cls, context):
        if scene_exercise(context.scene) is None:
            cls.poll_message_set("Open an exercise first: this scene is not one")
            return False
        return True


class RAYTRACE_OT_exercise_solution(_ExerciseOperator, bpy.types.Operator):
    """The worked solution of this scene's exercise (explain's own steps) into a Text"""

    bl_idname = "raytrace.exercise_solution"
    bl_label = "Show Solution"

    def execute(self, context):
        exercise = scene_exercise(context.scene)
        text = own_text(f"Exercise {exercise.name} solution", "\n".join(solution_lines(exercise)) + "\n")
        show_text(context, text)
        self.report({"INFO"}, f"The solution of {exercise.name} is in the Text '{text.name}'")
        return {"FINISHED"}


def _text_named(name, what):
    text = bpy.data.texts.get(name) if name else None
    if text is None:
        raise UserError(f"choose the Text with the {what}")
    return text


class RAYTRACE_OT_exercise_check(_ExerciseOperator, bpy.types.Operator):
    """The answers in the chosen Text (JSON, by the lecture's names) checked to 4 significant digits"""

    bl_idname = "raytrace.exercise_check"
    bl_label = "Check Answers"

    def execute(self, context):
        scene = context.scene
        exercise = scene_exercise(scene)
        try:
            text = _text_named(scene.raytrace.exercise_answers, "answers")
            try:
                answers = json.loads(text.as_string())
            except json.JSONDecodeError as error:
                raise UserError(f"'{text.name}' is not JSON: {error.msg} at line {error.lineno}") from None
            verdicts = check_answers(exercise, answers)
        except UserError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        lines = report(exercise, verdicts).splitlines()
        LAST.setdefault(scene.name_full, {})["check"] = [lines[0]] + [line for line in lines if line.startswith("first")]
        show_text(context, own_text(f"Exercise {exercise.name} check", "\n".join(lines) + "\n"))
        self.report({"INFO"}, lines[0])
        return {"FINISHED"}


class RAYTRACE_OT_exercise_grade(bpy.types.Operator):
    """Run a student's viewing_ray, intersect and lambert (a .py file, or the chosen Text) against the reference and Blender's ray_cast. Not a sandbox: the code runs as you"""

    bl_idname = "raytrace.exercise_grade"
    bl_label = "Grade Student Code"

    filepath: bpy.props.StringProperty(subtype="FILE_PATH", options={"SKIP_SAVE"})
    use_text: bpy.props.BoolProperty(name="From the Text", default=False, options={"SKIP_SAVE"})
    filter_glob: bpy.props.StringProperty(default="*.py", options={"HIDDEN"})

    def invoke(self, context, event):
        if self.use_text or self.filepath:
            return self.execute(context)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        scene = context.scene
        try:
            result = _grade(scene.raytrace.exercise_student if self.use_text else None, self.filepath)
        except UserError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        lines = grade_report(result).splitlines()
        LAST.setdefault(scene.name_full, {})["grade"] = [lines[0]] + [
            line for line in lines[1:] if line.endswith("cases right") or line.startswith(("picture", "verdict"))]
        show_text(context, own_text("Raytrace Grade", "\n".join(lines) + "\n"))
        self.report({"INFO"} if result.passed else {"WARNING"}, lines[-1])
        return {"FINISHED"}


def _grade(text_name, filepath):
    """grade() of the Text's code (written to a temporary file) or of the file."""
    if text_name is None:
        if not filepath or not os.path.isfile(bpy.path.abspath(filepath)):
            raise UserError(f"no such file: {filepath or '(none chosen)'}")
        return grade(bpy.path.abspath(filepath), ray_cast_distances)
    text = _text_named(text_name, "student's code")
    folder = tempfile.mkdtemp(prefix="raytrace-student-")
    try:
        path = os.path.join(folder, "student.py")
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(text.as_string())
        return grade(path, ray_cast_distances, name=f"the Text '{text.name}'")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def draw_exercise_panel(layout, scene):
    """The Exercise section: choose and open a problem; then its solution, answers and code."""
    props = getattr(scene, "raytrace", None)
    if props is None:
        return
    layout.use_property_split = True
    layout.use_property_decorate = False
    col = layout.column(align=True)
    col.prop(props, "exercise_kind")
    col.prop(props, "exercise_seed")
    layout.operator(RAYTRACE_OT_exercise_open.bl_idname, icon="FILE_NEW")
    exercise = scene_exercise(scene)
    if exercise is not None:
        layout.label(text=f"This scene: exercise {exercise.name}", icon="INFO")
        layout.operator(RAYTRACE_OT_exercise_solution.bl_idname, icon="HIDE_OFF")
        layout.prop_search(props, "exercise_answers", bpy.data, "texts", text="Answers")
        layout.operator(RAYTRACE_OT_exercise_check.bl_idname, icon="CHECKMARK")
    layout.prop_search(props, "exercise_student", bpy.data, "texts", text="Student Code")
    row = layout.row(align=True)
    row.operator(RAYTRACE_OT_exercise_grade.bl_idname, text="Grade Text", icon="TEXT").use_text = True
    row.operator(RAYTRACE_OT_exercise_grade.bl_idname, text="Grade File", icon="FILEBROWSER")
    last = LAST.get(scene.name_full, {})
    for key in ("check", "grade"):
        if last.get(key):
            box = layout.box().column(align=True)
            for line in last[key][:12]:
                box.label(text=line.strip())


classes = (RAYTRACE_OT_exercise_open, RAYTRACE_OT_exercise_solution, RAYTRACE_OT_exercise_check,
           RAYTRACE_OT_exercise_grade)
