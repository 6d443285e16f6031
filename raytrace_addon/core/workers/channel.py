"""The parent's side of a child's pipes: framed messages, and polling without a thread.

The parent never blocks on one child: wait_readable() says which channels have a message
(select() on POSIX; PeekNamedPipe on Windows, whose select() takes only sockets), and a
message, once begun, is read whole (children write each frame at once).
"""

import os
import select
import time

from .bootstrap import Channel

# How often wait_readable looks again on Windows (no select() for pipes there).
_WINDOWS_POLL = 0.002


class PipeChannel(Channel):
    """A Channel over a subprocess.Popen's stdout (read) and stdin (write)."""

    def __init__(self, process):
        super().__init__(process.stdout.fileno(), process.stdin.fileno())
        self._files = (process.stdout, process.stdin)
        self.closed = False

    def close(self):
        if not self.closed:
            self.closed = True
            for pipe in self._files:
                try:
                    pipe.close()
                except OSError:
                    pass


def _has_data_windows(channel):
    import _winapi
    import msvcrt

    try:
        available, _ = _winapi.PeekNamedPipe(msvcrt.get_osfhandle(channel.fileno()), 0)
    except OSError:
        return True  # a broken pipe reads as end of file
    return available > 0


def wait_readable(channels, timeout):
    """The channels with a message or end of file, waiting at most `timeout` s (None: no limit)."""
    channels = [c for c in channels if not c.closed]
    if not channels:
        return []
    if os.name != "nt":
        ready, _, _ = select.select(channels, [], [], timeout)
        return ready
    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        ready = [c for c in channels if _has_data_windows(c)]
        if ready or (deadline is not None and time.monotonic() >= deadline):
            return ready
        time.sleep(_WINDOWS_POLL)
