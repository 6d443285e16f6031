"""bench.parallel's machine line and bench.pss: what they measure is what they say (no timing asserted)."""

import json
import sys
import textwrap
import time

from raytrace_addon.bench import parallel, pss


def test_solo_renders_its_rounds_from_the_start_time_on(capsys):
    start = time.time() + 0.5
    assert parallel.main(["--solo", str(start), "2", "field", "1", "16", "9"]) == 0
    times = json.loads(capsys.readouterr().out)
    assert len(times) == 2 and all(wall > 0 and cpu >= 0 for wall, cpu in times)
    assert time.time() >= start


def test_pss_sums_the_command_and_the_processes_it_starts():
    """A parent and its child each touch 64 MiB of their own: the peak PSS sum holds both (more than
    128 MiB), and counts each of the two processes."""
    touch = "import time; b = bytearray(64 << 20); b[::4096] = b'x' * len(b[::4096]); time.sleep(1.5)"
    parent = textwrap.dedent(f"""
        import subprocess, sys
        child = subprocess.Popen([sys.executable, "-c", {touch!r}])
        exec({touch!r})
        child.wait()
    """)
    status, peak, at_peak, peak_rss = pss.sample([sys.executable, "-c", parent], 0.05)
    assert status == 0 and len(at_peak) == 2
    assert peak > 128 << 20 and peak_rss >= peak
