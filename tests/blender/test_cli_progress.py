"""The command line's progress on stderr, as a user sees it: a bar on a terminal (a pty here),
lines into a pipe, none with --quiet; the image is the same either way."""

import os
import pty
import select
import subprocess
import sys

import pytest

pytest.importorskip("bpy")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# The demo at 320 x 180 and 2 x 2 samples, one worker: blocks of 256 pixels, so 2 x 1 tiles (a render
# shared by several workers has finer ones: core/render.py's balanced_tiles).
ARGS = ["--resolution", "320", "180", "--threads", "1"]


@pytest.fixture(autouse=True)
def outside_blender():
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("python -m raytrace_addon needs the bpy module; inside Blender use blender -b")


def render(out, *extra, **kwargs):
    return subprocess.run([sys.executable, "-m", "raytrace_addon", "render", "-o", str(out), *ARGS, *extra],
                          cwd=ROOT, timeout=300, **kwargs)


def test_into_a_pipe_progress_lines_then_the_image(tmp_path):
    run = render(tmp_path / "a.png", capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    lines = [line for line in run.stderr.splitlines() if "Tiles" in line]
    assert lines[0].startswith("raytrace_addon render: Time 00:00.") and "Remaining --:--.-- | Tiles 0/2" in lines[0]
    assert lines[-1].endswith("Tiles 2/2 (100%)") and "\r" not in run.stderr, run.stderr
    assert run.stderr.splitlines()[-1].startswith(f"raytrace_addon render: writing {tmp_path / 'a.png'} | Time 00:")
    # Our line is the last: bpy 5.3 may log its colour management config on stdout before it.
    assert run.stdout.strip().splitlines()[-1] == f"wrote {tmp_path / 'a.png'}", run.stdout


def test_quiet_prints_no_progress(tmp_path):
    loud = render(tmp_path / "loud.png", capture_output=True, text=True)
    quiet = render(tmp_path / "quiet.png", "--quiet", capture_output=True, text=True)
    assert quiet.returncode == 0 and "Tiles" in loud.stderr
    assert "Tiles" not in quiet.stderr and "writing" not in quiet.stderr, quiet.stderr
    assert (tmp_path / "loud.png").read_bytes() == (tmp_path / "quiet.png").read_bytes()


def test_on_a_terminal_a_bar_redrawn_in_place(tmp_path):
    leader, follower = pty.openpty()
    try:
        process = subprocess.Popen([sys.executable, "-m", "raytrace_addon", "render", "-o", str(tmp_path / "t.png"),
                                    *ARGS], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=follower)
        os.close(follower)
        shown = b""
        while True:
            ready, _, _ = select.select([leader], [], [], 300)
            try:
                chunk = os.read(leader, 4096) if ready else b""
            except OSError:  # the child closed the terminal (Linux: EIO)
                chunk = b""
            if not chunk:
                break
            shown += chunk
        assert process.wait(timeout=60) == 0
    finally:
        os.close(leader)
    text = shown.decode()
    bar = [part for part in text.split("\r") if "Tiles" in part]
    assert bar[0].startswith("raytrace_addon render: [------------------------]   0.0% | Time 00:"), text
    assert "[########################] 100.0%" in bar[-1] and "Tiles 2/2" in bar[-1], text
    # One line redrawn: the bar's line ends once, before "writing".
    assert text.count("Tiles") == len(bar) and "\n" not in "".join(bar[:-1]), text
