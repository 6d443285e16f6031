"""python -m raytrace_addon.bench.pss [--interval S] -- COMMAND ...

The memory of a command and every process it starts (the worker pool's included), as the sum of
their proportional set sizes: a page shared by k processes (the scene's and the film's arenas,
numpy's libraries) counts 1/k in each, so the sum counts it once. Sampled from
/proc/PID/smaps_rollup every --interval seconds while the command runs (Linux only); prints the
peak of the sum, each process's share at that peak, and the peak of the summed RSS beside it.
"""

import argparse
import os
import subprocess
import sys
import time


def _children(pid):
    """The process IDs under `pid`, its own included (from /proc/PID/task/*/children)."""
    found, todo = [], [pid]
    while todo:
        current = todo.pop()
        found.append(current)
        try:
            for task in os.listdir(f"/proc/{current}/task"):
                with open(f"/proc/{current}/task/{task}/children") as children:
                    todo += [int(child) for child in children.read().split()]
        except OSError:
            pass  # gone meanwhile
    return found


def rollup(pid):
    """(PSS, RSS) of a process in bytes, or None when it has gone."""
    values = {}
    try:
        with open(f"/proc/{pid}/smaps_rollup") as rolled:
            for line in rolled:
                name, _, rest = line.partition(":")
                if name in ("Pss", "Rss"):
                    values[name] = int(rest.split()[0]) * 1024
    except OSError:
        return None
    return (values["Pss"], values["Rss"]) if len(values) == 2 else None


def sample(command, interval):
    """Run `command`; (its exit status, the peak PSS sum with {pid: PSS} at that peak, the peak RSS sum)."""
    process = subprocess.Popen(command)
    peak, at_peak, peak_rss = 0, {}, 0
    while process.poll() is None:
        sizes = {pid: size for pid in _children(process.pid) if (size := rollup(pid)) is not None}
        total = sum(pss for pss, _ in sizes.values())
        if total > peak:
            peak, at_peak = total, {pid: pss for pid, (pss, _) in sizes.items()}
        peak_rss = max(peak_rss, sum(rss for _, rss in sizes.values()))
        time.sleep(interval)
    return process.returncode, peak, at_peak, peak_rss


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m raytrace_addon.bench.pss", description=__doc__.split("\n")[2])
    parser.add_argument("--interval", type=float, default=0.05)
    parser.add_argument("command", nargs=argparse.REMAINDER)
    args = parser.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        parser.error("give the command to measure after --")
    status, peak, at_peak, peak_rss = sample(command, args.interval)
    mib = 1 << 20
    shares = ", ".join(f"{pid}: {pss / mib:.0f}" for pid, pss in sorted(at_peak.items()))
    print(f"peak PSS sum {peak / mib:.0f} MiB over {len(at_peak)} processes (MiB each: {shares}); "
          f"peak RSS sum {peak_rss / mib:.0f} MiB; exit status {status}", file=sys.stderr)
    return status


if __name__ == "__main__":
    raise SystemExit(main())
