"""The abort-at-exit hunt, outside the test suite: our engine against a Workbench-only control,
driven the same way (stress_session.py), session after session, kinds alternating.

    python3 tests/window/stress.py [--sessions N] [--rounds R] [--out results.json]

Each session is Debian's Blender 3.4 in a window under Xvfb; its exit status and console are
kept. An abort is exit status 134 (SIGABRT) or "terminate called" in the console; a crash any
other death by a signal. Prints one line per session and the counts per kind (docs/blender.md
has the numbers measured).
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def start_file(folder, blender):
    path = os.path.join(folder, "start.blend")
    subprocess.run([blender, "-b", "--factory-startup", "--python-expr",
                    f"import bpy; bpy.ops.wm.save_as_mainfile(filepath={path!r})"],
                   check=True, capture_output=True, timeout=300)
    return path


def session(kind, rounds, folder, blender, xvfb, timeout):
    # A pyenv Python first on PATH left Debian's Blender without its numpy: the system's PATH for it.
    path = os.pathsep.join(p for p in os.environ.get("PATH", "").split(os.pathsep) if ".pyenv" not in p)
    env = dict(os.environ, BLENDER_USER_RESOURCES=os.path.join(folder, f"user-{kind}"), PATH=path)
    for name in [name for name in env if name.startswith("PYENV")]:
        del env[name]
    start = time.monotonic()
    # A session of its own: on a timeout the whole group goes (xvfb-run, Xvfb and Blender).
    process = subprocess.Popen([xvfb, "-a", "-s", "-screen 0 1600x1000x24", blender, "--factory-startup",
                                "--enable-event-simulate", start_file(folder, blender), "--python",
                                os.path.join(HERE, "stress_session.py"), "--", kind, str(rounds)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=folder,
                               start_new_session=True)
    try:
        console, _ = process.communicate(timeout=timeout)
        status = process.returncode
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        console, _ = process.communicate()
        status = "timeout"
    aborted = status == 134 or "terminate called" in console
    return {"kind": kind, "status": status, "seconds": round(time.monotonic() - start, 1),
            "aborted": aborted, "crashed": not aborted and isinstance(status, int) and status > 128,
            "driven": "STRESS: driving done" in console, "step_failed": "STRESS: a step failed" in console,
            "messages": [line for line in console.splitlines() if line.startswith("STRESS")],
            "tail": console[-3000:] if status != 0 or "STRESS: driving done" not in console else ""}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sessions", type=int, default=3, help="sessions of each kind (default 3)")
    parser.add_argument("--rounds", type=int, default=32, help="modal runs per session (default 32: 16 + 16)")
    parser.add_argument("--kinds", default="ours,control")
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds a session may take (default 1800)")
    parser.add_argument("--out", default="stress_results.json")
    args = parser.parse_args()
    blender, xvfb = shutil.which("blender"), shutil.which("xvfb-run")
    if blender is None or xvfb is None:
        sys.exit("stress.py: needs Debian's blender and xvfb-run")
    results = []
    with tempfile.TemporaryDirectory() as folder:
        for number in range(args.sessions):
            for kind in args.kinds.split(","):
                result = session(kind, args.rounds, folder, blender, xvfb, args.timeout)
                results.append(result)
                print(f"{number + 1:2d} {kind:8s} exit {result['status']} {result['seconds']:7.1f} s"
                      f"{' ABORT' if result['aborted'] else ''}{' CRASH' if result['crashed'] else ''}"
                      f"{'' if result['driven'] else ' (driving not finished)'}", flush=True)
                with open(args.out, "w") as out:
                    json.dump(results, out, indent=1)
    for kind in args.kinds.split(","):
        mine = [r for r in results if r["kind"] == kind]
        print(f"{kind}: {len(mine)} sessions, {sum(r['aborted'] for r in mine)} aborts, "
              f"{sum(r['crashed'] for r in mine)} crashes, {sum(not r['driven'] for r in mine)} not driven to the end")


if __name__ == "__main__":
    main()
