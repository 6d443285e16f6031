"""The command line's atomic_output: a Ctrl-C at any moment leaves the old file and no temporary one.

The narrowest moment is the one just after the temporary file is created and before its name
is kept: a SIGINT handled there raised KeyboardInterrupt with nothing to remove it by (the CLI's
Ctrl-C test found such a file left once under load). The test sends the SIGINT exactly there,
from inside tempfile.mkstemp, to this process (pytest runs tests on the main thread, where
Python handles signals).
"""

import os
import signal
import subprocess
import sys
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
        with atomic_output(str(out), {".png": "PNG"}) as temp:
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


@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP"])
def test_a_termination_within_the_block_removes_the_temporary_file_and_ends_the_process(tmp_path, name):
    """As Ctrl-C does, and then the process ends by the signal as it would have (in a child process)."""
    out = tmp_path / "out.png"
    out.write_bytes(b"old picture")
    child = ("import os, signal, sys\n"
             "from raytrace_addon.commands import atomic_output\n"
             f"with atomic_output({str(out)!r}, {{'.png': 'PNG'}}) as temp:\n"
             "    open(temp, 'wb').write(b'half a picture')\n"
             f"    os.kill(os.getpid(), signal.{name})\n"
             "    for _ in range(10**6): pass\n"
             "print('survived')\n")
    run = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=60,
                         cwd=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    assert run.returncode == -getattr(signal, name) and "survived" not in run.stdout, run.stderr
    assert sorted(os.listdir(tmp_path)) == ["out.png"] and out.read_bytes() == b"old picture"
