"""Make docs/teaching_*.png: a class's walk-through in Blender 3.4's real window (docs/teaching.md).

    blender -b --factory-startup --python-expr "import bpy; bpy.ops.wm.save_as_mainfile(filepath='start.blend')"
    xvfb-run -a -s "-screen 0 1400x900x24" blender --factory-startup --enable-event-simulate start.blend \\
        --python docs/teaching_pictures.py -- docs

The steps run from bpy.app.timers, so the window draws between them, and
bpy.ops.screen.screenshot saves the window as a user sees it: the Teaching panel's
Exercise section in Properties > Render, a Text Editor beside the 3D View.
"""

import os
import sys

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
OUT = sys.argv[sys.argv.index("--") + 1]

import raytrace_addon  # noqa: E402

# The far root instead of the near one: the tests' correct student with its two roots tried the
# wrong way round, as a file arrives.
with open(os.path.join(os.path.dirname(HERE), "tests", "core", "students", "correct.py")) as correct:
    STUDENT = correct.read().replace("for t in (t2, t1):", "for t in (t1, t2):")
assert "for t in (t1, t2):" in STUDENT
# sphere-2's answers, n wrong (p - c turned the wrong way).
ANSWERS = ('{"d": [4, -2, 0], "A": 20, "B": -124, "C": 192, "D": 16, "t1": 3.2, "t2": 3,\n'
           ' "p": [14, 3, -10], "n": [0, -1, 0], "L": 0}\n')


def window_and(kind):
    window = bpy.context.window_manager.windows[0]
    return window, next(a for a in window.screen.areas if a.type == kind)


def screenshot(name):
    show_the_end()
    yield 0.5
    window, area = window_and("PROPERTIES")
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.screen.screenshot(filepath=os.path.join(OUT, name))


def operator(name, **arguments):
    window, area = window_and("PROPERTIES")
    with bpy.context.temp_override(window=window, area=area):
        return getattr(bpy.ops.raytrace, name)(**arguments)


def layout():
    """3D View | Text Editor | Properties (tall, wider), Render tab, every panel but Teaching closed."""
    window, view = window_and("VIEW_3D")
    with bpy.context.temp_override(window=window, area=view):
        bpy.ops.screen.area_split(direction="VERTICAL", factor=0.5)
    yield 0.5
    right = max((a for a in window.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.x)
    right.type = "TEXT_EDITOR"
    space = right.spaces.active
    space.show_word_wrap, space.show_line_numbers, space.show_syntax_highlight = True, False, False
    with bpy.context.temp_override(window=window):
        bpy.ops.screen.area_move(x=1157, y=400, delta=-160)
        bpy.ops.screen.area_move(x=1300, y=599, delta=230)
    _, properties = window_and("PROPERTIES")
    properties.spaces.active.context = "RENDER"
    yield 0.5


def show_the_end():
    """Properties scrolled to its end (the Exercise section sits just above Render Notes), and the
    Text Editor at the top of its text."""
    window, properties = window_and("PROPERTIES")
    for _ in range(40):
        window.event_simulate(type="WHEELDOWNMOUSE", value="PRESS", x=properties.x + 100, y=properties.y + 200)
    window_and("TEXT_EDITOR")[1].spaces.active.top = 0


def frame_the_scene():
    window, view = window_and("VIEW_3D")
    region = next(r for r in view.regions if r.type == "WINDOW")
    with bpy.context.temp_override(window=window, area=view, region=region):
        bpy.ops.view3d.view_all()


def steps():
    raytrace_addon.register()
    scene = bpy.context.scene
    scene.render.engine = "RAYTRACE_EUVW"
    yield from layout()
    scene.raytrace.exercise_kind, scene.raytrace.exercise_seed = "sphere", 2
    yield 0.5
    yield from screenshot("teaching_1_set.png")
    operator("exercise_open")
    yield 0.5
    scene = bpy.context.window.scene
    frame_the_scene()
    yield 1.0
    yield from screenshot("teaching_2_open.png")
    answers = bpy.data.texts.new("answers.json")
    answers.from_string(ANSWERS)
    scene.raytrace.exercise_answers = answers.name
    operator("exercise_check")
    yield 1.0
    yield from screenshot("teaching_3_check.png")
    student = bpy.data.texts.new("student.py")
    student.from_string(STUDENT)
    scene.raytrace.exercise_student = student.name
    operator("exercise_grade", use_text=True)
    yield 1.0
    yield from screenshot("teaching_4_grade.png")
    operator("exercise_solution")
    yield 1.0
    yield from screenshot("teaching_5_solution.png")


def run():
    plan = steps()

    def tick():
        try:
            return next(plan)
        except StopIteration:
            bpy.ops.wm.quit_blender()
        except Exception:
            import traceback

            traceback.print_exc()
            bpy.ops.wm.quit_blender()
        return None

    bpy.app.timers.register(tick, first_interval=1.0)


run()
