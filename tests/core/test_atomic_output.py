"""The command line's atomic_output: a Ctrl-C at any moment leaves the old file and no temporary one.

The narrowest moment is the one just after the temporary file is created and before its name
is kept: a SIGINT handled there raised KeyboardInterrupt with nothing to remove it by (the CLI's
Ctrl-C test found such a file left once under load). The test sends the SIGINT exactly there,
from inside tempfile.mkstemp, to this process (pytest runs tests on the main thread, where
Python handles signals).
"""

import os
import signal
import tempfile

import pytest

from raytrace_addon.commands import atomic_output, interrupts_deferred

# Inside Blender, Ctrl-C is Blender's own handler (set outside Python: getsignal gives None),
# which interrupts_deferred leaves alone; these tests need Python's.
pytestmark = pytest.mark.skipif(signal.getsignal(signal.SIGINT) is None,
                                reason="SIGINT is handled outside Python here (Blender's own handler)")


def test_ctrl_c_just_after_the_temporary_file_is_created_leaves_nothing(tmp_path, monkeypatch):
    out = tmp_path / "out.png"
    out.write_bytes(b"old picture")
    create = tempfile.mkstemp

    def create_then_interrupt(*args, **kwargs):
        made = create(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGINT)  # handled (KeyboardInterrupt) at Python's next check
        return made

    monkeypatch.setattr(tempfile, "mkstemp", create_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        with atomic_output(str(out)) as temp:
            raise AssertionError(f"the block ran with the interrupt pending ({temp})")
    assert sorted(os.listdir(tmp_path)) == ["out.png"] and out.read_bytes() == b"old picture"


def test_a_ctrl_c_within_interrupts_deferred_comes_as_it_ends():
    before = signal.getsignal(signal.SIGINT)
    reached_the_end = False
    with pytest.raises(KeyboardInterrupt):
        with interrupts_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):  # many of Python's checks for a pending signal
                pass
            reached_the_end = True
    assert reached_the_end and signal.getsignal(signal.SIGINT) is before
