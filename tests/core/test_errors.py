"""One base class for the user's mistakes, and argument checks that name the argument (no bpy)."""

import os
import subprocess
import sys

import numpy as np
import pytest

from raytrace_addon.core import CameraError, GeometryError, Settings
from raytrace_addon.core.errors import (
    SettingError, SettingTypeError, UserError, check_choice, check_count, check_flag, internal_error_message,
)
from raytrace_addon.core.limits import MAX_REFLECTION_DEPTH, MAX_SAMPLES

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_core_errors_are_user_errors_and_keep_their_value_error_base():
    for cls in (CameraError, GeometryError, SettingError):
        assert issubclass(cls, UserError) and issubclass(cls, ValueError)
    assert issubclass(SettingTypeError, UserError) and issubclass(SettingTypeError, TypeError)
    # A numpy ValueError is not a UserError: the boundaries show it as a bug.
    assert not issubclass(ValueError, UserError)


def test_a_user_error_is_one_line():
    assert str(UserError("cannot open x.blend:\n  Error: not a blend file\n")) == \
        "cannot open x.blend: Error: not a blend file"


def test_internal_error_message_says_it_is_a_bug():
    line = internal_error_message(ValueError("operands could not be broadcast\ntogether"))
    assert line.startswith("internal error: ValueError: operands could not be broadcast together")
    assert "bug in raytrace_addon" in line and "\n" not in line


@pytest.mark.parametrize("value", [3, np.int64(3), np.int32(3), np.uint8(3)])
def test_counts_accept_what_numpy_users_pass(value):
    assert check_count("samples", value, 1) == 3 and type(check_count("samples", value, 1)) is int


@pytest.mark.parametrize("value", [2.5, 3.0, "3", True, np.bool_(True), None, np.float64(2.0)])
def test_counts_refuse_other_types_naming_the_argument(value):
    with pytest.raises(TypeError, match="^samples must be a whole number"):
        check_count("samples", value, 1)


def test_count_range():
    with pytest.raises(ValueError, match="samples must be at least 1, not 0"):
        check_count("samples", 0, 1)
    with pytest.raises(ValueError, match="at most 32, not 33"):
        check_count("samples", 33, 1, 32)


@pytest.mark.parametrize("value", ["no", 0, 1, None, "False"])
def test_flags_refuse_what_is_not_a_bool(value):
    with pytest.raises(TypeError, match="^shadows must be True or False"):
        check_flag("shadows", value)


def test_flags_and_choices_accept():
    assert check_flag("shadows", np.bool_(False)) is False
    assert check_choice("dtype", "float32", ("float32", "float64")) == "float32"
    with pytest.raises(ValueError, match="dtype must be one of float32, float64, not 'float16'"):
        check_choice("dtype", "float16", ("float32", "float64"))
    with pytest.raises(TypeError, match="dtype must be one of"):
        check_choice("dtype", np.float32, ("float32", "float64"))


def test_settings_check_every_field():
    chosen = Settings(samples=np.int64(2), shadows=np.bool_(False), reflection_depth=np.int32(1))
    assert (chosen.samples, chosen.shadows, chosen.reflection_depth) == (2, False, 1)
    assert type(chosen.samples) is int and type(chosen.shadows) is bool
    for bad, words in [({"samples": 2.5}, "samples must be a whole number"),
                       ({"samples": "3"}, "samples must be a whole number"),
                       ({"samples": True}, "samples must be a whole number"),
                       ({"shadows": "no"}, "shadows must be True or False"),
                       ({"specular": 1}, "specular must be True or False"),
                       ({"samples": MAX_SAMPLES + 1}, f"samples must be at most {MAX_SAMPLES}"),
                       ({"reflection_depth": MAX_REFLECTION_DEPTH + 1}, "reflection_depth must be at most"),
                       ({"method": "fast"}, "method must be one of"),
                       ({"threads": 0}, "threads must be at least 1"),
                       # Blender's own maximum: 100,000 worker processes would take the machine down.
                       ({"threads": 100_000}, "threads must be at most 1024, not 100000"),
                       ({"dtype": "float16"}, "dtype must be one of float32, float64, not 'float16'"),
                       ({"dtype": np.float16}, "dtype must be one of float32, float64, not type"),
                       ({"dtype": 32}, "dtype must be one of float32, float64, not int 32")]:
        with pytest.raises((TypeError, ValueError), match=words) as caught:
            Settings(**bad)
        assert isinstance(caught.value, UserError)


def test_settings_dtype_is_numpy_s_float_type_given_either_way():
    """One type for dtype, as the aggregate and the paths take it: np.float32 or np.float64, given by
    name (the front ends) or as the type."""
    assert Settings().dtype is np.float64
    for given, held in [("float32", np.float32), (np.float32, np.float32), ("float64", np.float64),
                        (np.float64, np.float64)]:
        assert Settings(dtype=given).dtype is held
    assert Settings(dtype="float32") == Settings(dtype=np.float32)


def _main_with(code):
    """python -m raytrace_addon's main() after `code` has run in the same process."""
    script = f"import sys\nimport raytrace_addon.__main__ as m\n{code}\nsys.exit(m.main(sys.argv[1:]))"
    return lambda *args: subprocess.run([sys.executable, "-c", script, *args], cwd=ROOT,
                                        capture_output=True, text=True, timeout=60)


BUG = ("import raytrace_addon.commands.explain as e\n"
       "def run(args):\n    import numpy\n    numpy.zeros(3) + numpy.zeros(4)\n"
       "e.run = run")


def test_the_command_line_shows_a_bug_as_a_bug():
    run = _main_with(BUG)("explain", "--pixel", "0", "0")
    assert run.returncode == 70
    (line,) = run.stderr.strip().splitlines()
    assert line.startswith("raytrace_addon explain: internal error: ValueError: operands could not be broadcast")
    assert "--debug" in line and "Traceback" not in run.stderr


def test_the_command_line_traceback_with_debug():
    run = _main_with(BUG)("--debug", "explain", "--pixel", "0", "0")
    assert run.returncode == 70
    assert "Traceback" in run.stderr and "internal error: ValueError" in run.stderr.splitlines()[-1]


def test_a_user_error_escaping_a_command_is_one_line():
    code = ("import raytrace_addon.commands.explain as e\n"
            "from raytrace_addon.core import Settings\n"
            "e.run = lambda args: Settings(samples='3')")
    run = _main_with(code)("explain", "--pixel", "0", "0")
    assert run.returncode == 1
    assert run.stderr == "raytrace_addon explain: samples must be a whole number, not str '3'\n"


def test_argparse_errors_are_one_line():
    for args in (["render"], ["render", "-o", "x.png", "--samples", "2.5"], [], ["paint"]):
        run = subprocess.run([sys.executable, "-m", "raytrace_addon", *args], cwd=ROOT,
                             capture_output=True, text=True, timeout=60)
        assert run.returncode == 2
        assert len(run.stderr.strip().splitlines()) == 1 and "--help" in run.stderr, run.stderr
