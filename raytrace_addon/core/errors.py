"""The one line between the user's mistakes and ours.

A UserError is a failure the user can fix (a scene, a setting, a file, an
argument); its message is written for them, in one line, and every boundary
(the operators, the render engine, the command line) shows exactly that message.
Any other exception is a bug in the add-on: the boundaries show it as a bug
(``internal_error_message``), never as if the user had made a mistake.

Errors that name a bad argument of the Python API are also ValueError or
TypeError (``SettingError``, ``SettingTypeError``), as Python code expects.
"""

import numbers

import numpy as np

REPORT_HINT = ("this is a bug in raytrace_addon, not in your scene: please report it "
               "with the steps that led to it and the traceback")


class UserError(Exception):
    """A failure the user can fix; str(error) is the one-line message for them."""

    def __str__(self):
        # One line, whatever the message was built from (a Blender error, a path with newlines).
        return " ".join(super().__str__().split())


class SettingError(UserError, ValueError):
    """A setting or argument with a value out of its range or choices."""


class SettingTypeError(UserError, TypeError):
    """A setting or argument of the wrong type."""


def internal_error_message(error):
    """One line for a bug: what failed, and that it is ours to fix."""
    detail = " ".join(str(error).split())
    return f"internal error: {type(error).__name__}{': ' + detail if detail else ''} ({REPORT_HINT})"


# Argument checks for the API, bpy-free. Each names the argument it refuses.

def check_count(name, value, minimum=0, maximum=None):
    """An int (Python or numpy integer, not bool, not float) in [minimum, maximum]; returns int."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral, np.integer)):
        raise SettingTypeError(f"{name} must be a whole number, not {type(value).__name__} {value!r}")
    value = int(value)
    if value < minimum:
        raise SettingError(f"{name} must be at least {minimum}, not {value}")
    if maximum is not None and value > maximum:
        raise SettingError(f"{name} must be at most {maximum}, not {value}")
    return value


def check_flag(name, value):
    """A bool (Python or numpy); returns bool. 0/1 and strings are refused: "no" is not False."""
    if not isinstance(value, (bool, np.bool_)):
        raise SettingTypeError(f"{name} must be True or False, not {type(value).__name__} {value!r}")
    return bool(value)


def check_choice(name, value, choices):
    """One of `choices` (strings); returns it."""
    if not isinstance(value, str):
        raise SettingTypeError(f"{name} must be one of {', '.join(choices)}, not {type(value).__name__} {value!r}")
    if value not in choices:
        raise SettingError(f"{name} must be one of {', '.join(choices)}, not {value!r}")
    return value
