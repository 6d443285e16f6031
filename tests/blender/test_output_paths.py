"""Output paths are files we may replace (issue 21, cases 1-4 and 17): every writer of the command
line (render -o, verify --json, explain --save, bench) refuses in one line, before reading or
tracing, anything but a regular file or a new name; a symlink is followed only to a regular file
whose extension names the same format; an input of the command is never written onto; the add-on
rewrites only its own Text. Devices and FIFOs are made here, in the test's own folder (mknod needs
root: otherwise that case is skipped with its reason), never the machine's /dev.

The refusals run in this process (main(argv)), so in the bpy module and in blender -b alike.
"""

import os
import stat

import pytest

bpy = pytest.importorskip("bpy")

from integration_scenes import new_scene  # noqa: E402

import raytrace_addon.blender.construction as construction  # noqa: E402
from raytrace_addon.__main__ import main  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def listing(folder):
    """Every entry of the folder with what lstat says of it (kind, size, mode, inode)."""
    out = {}
    for name in sorted(os.listdir(folder)):
        info = os.lstat(os.path.join(folder, name))
        out[name] = (stat.S_IFMT(info.st_mode), info.st_size, info.st_mode, info.st_ino, info.st_mtime_ns)
    return out


def refused(argv, capsys, folder, words):
    """main(argv) exits 1 with one line naming `words`, and `folder` is left exactly as it was."""
    before = listing(folder)
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert status == 1, err
    lines = err.strip().splitlines()
    assert lines and "Traceback" not in err and words in lines[-1], err
    # One line: nothing but the refusal (no note of a render that was traced first).
    assert len(lines) == 1, err
    assert listing(folder) == before
    return lines[-1]


@pytest.fixture
def blend(tmp_path):
    new_scene(16, 12)
    path = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    return path


def device(path):
    if os.geteuid() != 0:
        pytest.skip("making a character device (mknod) needs root")
    os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))  # what /dev/null is, made here
    return path


def fifo(path):
    os.mkfifo(path)
    return path


# Case 1: verify --json onto a .blend.

def test_verify_json_onto_a_blend_file_is_refused(blend, tmp_path, capsys):
    # --json takes scene.blend as its own argument: verify would check the demo and replace the file.
    refused(["verify", "--json", blend], capsys, tmp_path, "the name must end in .json")
    refused(["verify", blend, "--json", blend], capsys, tmp_path, "the name must end in .json")
    link = tmp_path / "report.json"
    link.symlink_to(blend)
    refused(["verify", "--json", link], capsys, tmp_path, "not a JSON file we may replace")


def test_an_output_that_is_the_input_is_refused(blend, tmp_path, capsys):
    disguised = tmp_path / "scene.png"  # a .blend file under an image's name, read and written by one command
    os.link(blend, disguised)
    refused(["render", disguised, "-o", disguised], capsys, tmp_path, "an input of this command")
    report = tmp_path / "scene.json"
    os.link(blend, report)
    refused(["verify", report, "--json", report], capsys, tmp_path, "an input of this command")


# Case 2: render -o through links to what is not a file we may replace.

@pytest.mark.parametrize("kind, words", [
    ("link to a character device", "a character device, not a file we may replace"),
    ("character device", "it is a character device"),
    ("link to a FIFO", "a FIFO, not a file we may replace"),
    ("FIFO", "it is a FIFO"),
    ("link to a read-only file", "which is read-only"),
    ("read-only file", "it is read-only"),
    ("symlink loop", "a symlink loop"),
    ("link to nothing", "which does not exist"),
    ("link to an EXR", "a .exr file, not a PNG file"),
    ("link to a folder", "a folder, not a file we may replace"),
    ("folder", "it is a folder"),
])
def test_render_refuses_outputs_it_may_not_replace(tmp_path, capsys, kind, words):
    out = tmp_path / "out.png"
    target = tmp_path / "target"
    if kind == "link to a character device":
        out.symlink_to(device(tmp_path / "null"))
    elif kind == "character device":
        device(out)
    elif kind == "link to a FIFO":
        out.symlink_to(fifo(tmp_path / "pipe"))
    elif kind == "FIFO":
        fifo(out)
    elif kind in ("link to a read-only file", "read-only file"):
        kept = tmp_path / "kept.png" if kind.startswith("link") else out
        kept.write_bytes(b"old picture")
        kept.chmod(0o444)
        if kind.startswith("link"):
            out.symlink_to(kept)
    elif kind == "symlink loop":
        out.symlink_to(tmp_path / "other.png")
        (tmp_path / "other.png").symlink_to(out)
    elif kind == "link to nothing":
        out.symlink_to(target)
    elif kind == "link to an EXR":
        (tmp_path / "other.exr").write_bytes(b"an EXR")
        out.symlink_to(tmp_path / "other.exr")
    elif kind == "link to a folder":
        target.mkdir()
        out.symlink_to(target)
    else:
        out.mkdir()
    line = refused(["render", "-o", out, "--resolution", 8, 6], capsys, tmp_path, words)
    assert line.startswith(f"raytrace_addon render: cannot write {out}: ")


def test_render_writes_through_a_link_to_a_file_of_its_format(tmp_path, capsys):
    target = tmp_path / "picture.PNG"
    target.write_bytes(b"old picture")
    out = tmp_path / "out.png"
    out.symlink_to(target)
    assert main(["render", "-o", str(out), "--resolution", "8", "6", "--samples", "1"]) == 0, capsys.readouterr()
    assert out.is_symlink() and target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(os.listdir(tmp_path)) == ["out.png", "picture.PNG"]


# Case 17 (the name's part): the temporary name is not longer than the name allows.

def test_a_name_of_255_bytes_is_written_and_a_longer_one_refused_first(tmp_path, capsys):
    longest = tmp_path / ("n" * 251 + ".png")
    status = main(["render", "-o", str(longest), "--resolution", "8", "6", "--samples", "1"])
    written = capsys.readouterr().err  # its progress lines are not the refusal's
    assert status == 0, written
    assert sorted(os.listdir(tmp_path)) == [longest.name]
    refused(["render", "-o", tmp_path / ("n" * 252 + ".png"), "--resolution", 8, 6], capsys, tmp_path,
            "longer than the 255 bytes")


# Case 3: the user's own Text is never rewritten.

def test_explain_pixel_leaves_the_users_own_text_alone():
    scene = new_scene(16, 12)
    mine = bpy.data.texts.new(construction.TEXT_NAME)
    mine.from_string("my notes\n")
    assert bpy.ops.raytrace.explain_pixel(i=8, j=6) == {"FINISHED"}
    assert mine.as_string() == "my notes\n" and mine.name == construction.TEXT_NAME
    (ours,) = [text for text in bpy.data.texts if text != mine]
    assert ours.name.startswith(construction.TEXT_NAME) and "Nearest hit" in ours.as_string()
    # Explained again: the same Text of ours is rewritten, no third one made.
    assert bpy.ops.raytrace.explain_pixel(i=2, j=2) == {"FINISHED"}
    assert len(bpy.data.texts) == 2 and mine.as_string() == "my notes\n"
    assert scene.name in bpy.data.scenes


# Case 4: nothing left beside a saved .blend (SIGTERM and SIGHUP: test_cli's Ctrl-C test).

def test_explain_save_leaves_only_the_blend_file(tmp_path, capsys):
    out = tmp_path / "p.blend"
    assert main(["explain", "--demo", "practice1", "--save", str(out)]) == 0, capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["p.blend"]
    assert main(["explain", "--demo", "practice2", "--save", str(out)]) == 0, capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["p.blend"]  # replaced, no p.blend1 nor .p.*.part.blend1


def test_explain_save_refuses_before_explaining(tmp_path, capsys):
    (tmp_path / "p.blend").mkdir()
    refused(["explain", "--demo", "practice1", "--save", tmp_path / "p.blend"], capsys, tmp_path, "a folder")
