"""A tile worker: the loop a worker process runs (started by interpreter.start_checked_child)."""

import os

from .bootstrap import THREAD_VARIABLES


def main(channel):
    """Answer the parent's messages until its pipe ends (the parent closed it or died)."""
    while True:
        try:
            message = channel.recv()
        except EOFError:
            return
        if message[0] == "ping":
            channel.send(("pong", os.getpid(), {name: os.environ.get(name) for name in THREAD_VARIABLES}))
