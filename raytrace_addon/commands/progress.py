"""A long render's progress on stderr, as Blender's own blender -b shows a render's.

On a terminal: one status line redrawn in place, a bar, the tiles done, the time
so far and an estimate of what is left (Blender's "Time" and "Remaining"). Into a
file or a pipe (a log, CI): the same facts as a new line every LINE_EVERY seconds.
Between two tiles, and while the file is written, a tick of its own keeps the line
coming, so a long tile or a large file does not look like a hang. --quiet prints none of it.
"""

import sys
import threading
import time

# Seconds between two lines into a file or a pipe (a log grows by about 60 bytes a line).
LINE_EVERY = 1.0
# Seconds between two redraws of the terminal's line (a redraw for every tile would flicker).
REDRAW_EVERY = 0.1
BAR_WIDTH = 24


def clock_text(seconds):
    """00:03.21 or 1:02:03.21, as Blender's Time: and Remaining:."""
    minutes, rest = divmod(max(0.0, seconds), 60.0)
    hours, minutes = divmod(int(minutes), 60)
    return (f"{hours}:" if hours else "") + f"{minutes:02d}:{rest:05.2f}"


class Progress:
    """Tiles done of `total`, shown on `stream` from the first update(done, total) on; close() at the end.

    clock: a monotonic clock in seconds; tick: whether a thread of its own repeats the line
    while no tile finishes (a test passes False and a clock of its own).
    """

    def __init__(self, prefix, total=1, stream=None, clock=time.monotonic, tick=True):
        self.total, self.prefix, self.clock = max(1, int(total)), prefix, clock
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.terminal = bool(isatty and isatty())
        self.every = REDRAW_EVERY if self.terminal else LINE_EVERY
        self.start = clock()
        self.done, self.shown_at, self.closed = 0, None, False
        self.writing_to = None
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.ticker = threading.Thread(target=self._tick, name="raytrace progress", daemon=True) if tick else None

    def text(self):
        elapsed = self.clock() - self.start
        if self.writing_to is not None:
            end = "\x1b[K" if self.terminal else "\n"
            return f"{chr(13) if self.terminal else ''}{self.prefix}: writing {self.writing_to} | Time {clock_text(elapsed)}{end}"
        left = elapsed * (self.total - self.done) / self.done if self.done else None
        remaining = clock_text(left) if left is not None else "--:--.--"
        facts = f"Time {clock_text(elapsed)} | Remaining {remaining} | Tiles {self.done}/{self.total}"
        percent = 100.0 * self.done / self.total
        if self.terminal:
            filled = int(BAR_WIDTH * self.done / self.total)
            return f"\r{self.prefix}: [{'#' * filled}{'-' * (BAR_WIDTH - filled)}] {percent:5.1f}% | {facts}\x1b[K"
        return f"{self.prefix}: {facts} ({percent:.0f}%)\n"

    def show(self, force=False):
        with self.lock:
            now = self.clock()
            if self.closed or not force and self.shown_at is not None and now - self.shown_at < self.every:
                return
            self.shown_at = now
            self.stream.write(self.text())
            self.stream.flush()

    def update(self, done, total=None):
        """`done` tiles of `total` (or of the total given before); the first call shows the first line."""
        if total is not None:
            self.total = max(1, int(total))
        self.done = int(done)
        first = self.shown_at is None
        self.show(force=self.done == self.total)
        if first and self.ticker is not None:
            self.ticker.start()

    def writing(self, name):
        """The tiles are done and the file is being written: the line says so, and goes on ticking."""
        self.writing_to = name
        self.show(force=True)

    def _tick(self):
        while not self.stop.wait(self.every):
            self.show()

    def close(self, failed=False):
        """The last line (once): what was done, and the time it took; a terminal's line ends.
        After a failure (an error, Ctrl-C) only the terminal's line is ended: the error says the rest."""
        self.stop.set()
        if self.ticker is not None and self.ticker.is_alive():
            self.ticker.join()
        if not self.closed and self.shown_at is not None:
            if self.terminal:
                if not failed:
                    self.show(force=True)
                self.stream.write("\n")
                self.stream.flush()
            elif not failed and (self.done != self.total or self.writing_to is not None) and self.clock() != self.shown_at:
                self.show(force=True)
        self.closed = True

    def __enter__(self):
        return self

    def __exit__(self, kind, *_):
        self.close(failed=kind is not None)


class Silent:
    """Progress's interface, printing nothing (--quiet)."""

    def update(self, done, total=None):
        pass

    def writing(self, name):
        pass

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *_):
        pass
