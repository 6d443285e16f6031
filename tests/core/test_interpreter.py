"""The interpreter check: a child process runs our code only when its Python, its numpy and where
that numpy lies, and the core's sources equal the parent's (workers.interpreter)."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from raytrace_addon.core.workers import bootstrap, interpreter, pool

# Ask an interpreter directly (not through the check) what it runs.
PROBE = ("import json, os, sys, numpy; print(json.dumps({'python': sys.version, 'numpy': numpy.__version__, "
         "'numpy_location': os.path.realpath(os.path.dirname(numpy.__file__))}))")


def pythons_on_this_machine():
    found = [sys.executable, os.path.join(sys.prefix, "bin", f"python{sys.version_info[0]}.{sys.version_info[1]}")]
    for name in ("python3", "python3.11", "python3.13"):
        found.append(shutil.which(name))
    found += ["/usr/bin/python3.11", "/usr/bin/python3"]
    unique = []
    for path in found:
        if path and os.path.isfile(path) and path not in unique:
            unique.append(path)
    return unique


def asked(executable):
    run = subprocess.run([executable, "-I", "-c", PROBE], capture_output=True, text=True, timeout=120)
    return json.loads(run.stdout) if run.returncode == 0 else None


def test_child_runs_the_parents_interpreter_numpy_and_core():
    child = interpreter.start_checked_child("core.workers.worker")
    try:
        mine = interpreter.parent_identity()
        assert {k: child.identity[k] for k in bootstrap.CHECKED} == {k: mine[k] for k in bootstrap.CHECKED}
        child.channel.send(("config", pool.PACKAGE, 60.0))
        child.channel.send(("ping",))
        kind, pid, variables = child.channel.recv()
        assert kind == "pong" and pid == child.process.pid != os.getpid()
        # BLAS and OpenMP at one thread in the child, set before its numpy was imported; malloc keeps
        # what it frees (unless the user's environment says otherwise).
        assert {name: variables[name] for name in bootstrap.THREAD_VARIABLES} == dict.fromkeys(bootstrap.THREAD_VARIABLES, "1")
        assert {name: variables[name] for name in bootstrap.KEEP_MEMORY} == {
            name: os.environ.get(name, value) for name, value in bootstrap.KEEP_MEMORY.items()}
    finally:
        child.close()
    # End of file on its pipe ends it, cleanly.
    assert child.process.returncode == 0


def test_every_interpreter_here_is_refused_exactly_when_it_differs():
    mine = interpreter.parent_identity()
    differing = 0
    for executable in pythons_on_this_machine():
        theirs = asked(executable)
        why = interpreter.check_interpreter(executable)
        if theirs is None:
            assert why is not None, executable
            continue
        wrong = [key for key in ("python", "numpy", "numpy_location") if theirs[key] != mine[key]]
        if not wrong:
            assert why is None, why
            continue
        differing += 1
        assert why is not None and why.startswith(executable), executable
        if "numpy" in wrong:
            assert f"numpy {theirs['numpy']} (Blender runs {mine['numpy']})" in why
        if "numpy_location" in wrong:
            assert f"numpy at {theirs['numpy_location']}" in why
        if "python" in wrong:
            assert f"Python {theirs['python'].split()[0]}" in why
    if not differing:
        pytest.skip("no interpreter with another Python or numpy on this machine")


def test_blenders_candidates_in_order():
    interpreter._accepted.clear()
    found = interpreter.candidate_interpreters()
    assert found[0] == sys.executable
    version = f"python{sys.version_info[0]}.{sys.version_info[1]}"
    prefix_python = os.path.join(sys.prefix, "bin", version)
    if os.path.isfile(prefix_python) and prefix_python != sys.executable:
        assert found[1] == prefix_python


def test_other_core_sources_are_refused(monkeypatch):
    changed = dict(interpreter.parent_identity(), core="0" * 64)
    monkeypatch.setattr(interpreter, "parent_identity", lambda: changed)
    why = interpreter.check_interpreter(sys.executable)
    assert why is not None and "core sources" in why


def test_no_passing_interpreter_says_why_for_each(monkeypatch):
    changed = dict(interpreter.parent_identity(), numpy="0.0.0")
    monkeypatch.setattr(interpreter, "parent_identity", lambda: changed)
    monkeypatch.setattr(interpreter, "_accepted", [])
    with pytest.raises(interpreter.InterpreterError) as raised:
        interpreter.start_checked_child("core.workers.worker")
    message = str(raised.value)
    assert message.startswith("no Python interpreter runs Blender's own Python, numpy and core: ")
    for executable in interpreter.candidate_interpreters():
        assert f"{executable}: " in message and "(Blender runs 0.0.0)" in message
    assert "\n" not in message


def test_a_candidate_that_cannot_start_is_refused(tmp_path):
    fake = tmp_path / "python3"
    fake.write_text("#!/bin/sh\nexit 3\n")
    fake.chmod(0o755)
    why = interpreter.check_interpreter(str(fake))
    assert why == f"{fake}: exited before it reported (EOFError)"
