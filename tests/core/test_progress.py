"""The command line's progress on stderr (commands.progress), on a clock of the test's own."""

import io

from raytrace_addon.commands.progress import LINE_EVERY, REDRAW_EVERY, Progress, clock_text


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_clock_text_reads_as_blenders_time():
    assert clock_text(3.214) == "00:03.21"
    assert clock_text(62.5) == "01:02.50"
    assert clock_text(3723.25) == "1:02:03.25"


def test_into_a_pipe_a_line_now_and_then_with_time_and_an_estimate():
    clock, out = Clock(), io.StringIO()
    progress = Progress("render", stream=out, clock=clock, tick=False)
    progress.update(0, 10)
    for done in range(1, 10):
        clock.now += 0.3  # a tile every 0.3 s: a line at most every LINE_EVERY
        progress.update(done)
    progress.update(10)
    progress.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "render: Time 00:00.00 | Remaining --:--.-- | Tiles 0/10 (0%)"
    # 4 tiles in 1.2 s: 6 more at 0.3 s each is 1.8 s.
    assert "Time 00:01.20 | Remaining 00:01.80 | Tiles 4/10 (40%)" in lines[1], lines
    assert lines[-1] == "render: Time 00:02.70 | Remaining 00:00.00 | Tiles 10/10 (100%)", lines
    assert "\r" not in out.getvalue()
    # Lines are LINE_EVERY apart (the first and last aside): 2.7 s of tiles make 4 lines.
    assert len(lines) == 4 and LINE_EVERY == 1.0


def test_on_a_terminal_one_line_redrawn_with_a_bar():
    clock, out = Clock(), Terminal()
    progress = Progress("render", stream=out, clock=clock, tick=False)
    progress.update(0, 4)
    for done in range(1, 5):
        clock.now += 2 * REDRAW_EVERY
        progress.update(done)
    progress.close()
    text = out.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")
    redraws = text.rstrip("\n").split("\r")[1:]
    assert len(redraws) == 6  # the first, one per tile, and the last on closing
    assert "[------------------------]   0.0%" in redraws[0] and "[############------------]  50.0%" in redraws[2]
    assert "[########################] 100.0% | Time 00:00.80 | Remaining 00:00.00 | Tiles 4/4" in redraws[-1]


def test_while_no_tile_finishes_its_own_tick_repeats_the_line():
    out = io.StringIO()
    progress = Progress("render", stream=out)
    progress.every = 0.01
    progress.update(0, 2)
    import time

    deadline = time.monotonic() + 10.0
    while out.getvalue().count("\n") < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    progress.close()
    lines = out.getvalue().splitlines()
    assert len(lines) >= 3 and all("Tiles 0/2" in line for line in lines), lines


def test_while_the_file_is_written_the_line_says_so():
    clock, out = Clock(), io.StringIO()
    progress = Progress("render", stream=out, clock=clock, tick=False)
    progress.update(0, 1)
    clock.now += 0.5
    progress.update(1)
    progress.writing("big.png")
    clock.now += 3.0
    progress.show()
    progress.close()
    lines = out.getvalue().splitlines()
    assert lines[2:] == ["render: writing big.png | Time 00:00.50", "render: writing big.png | Time 00:03.50"], lines
