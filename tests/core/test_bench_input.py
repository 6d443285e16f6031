"""bench's bad input (issue 21, case 15): -o naming a file, --from a corrupt, empty or wrong-shaped
JSON. Each is one line and exit 1, and nothing of the user's is changed; --from needs no bpy."""

import json
import os

import pytest

from raytrace_addon.__main__ import main


def bench(argv, capsys):
    status = main(["bench", *map(str, argv)])
    err = capsys.readouterr().err
    return status, err


@pytest.mark.parametrize("content, words", [
    ("{not json", "not JSON"),
    ("", "not JSON"),
    ("[1, 2, 3]", "not the results.json of a bench run"),
    ('{"mode": "quick"}', "not the results.json of a bench run (no runs, machine, rows ...)"),
    (json.dumps({"mode": "quick", "runs": 1, "machine": {}, "rows": [{"kind": "ours"}], "hard_case_errors": {},
                 "verify": {}, "memory": {}, "targets": [], "notes": []}), "not the results.json of a bench run"),
    (b"\xff\xfe\x00 binary", "not JSON"),
])
def test_from_a_file_that_is_not_a_bench_run(tmp_path, capsys, content, words):
    source = tmp_path / "results.json"
    source.write_bytes(content if isinstance(content, bytes) else content.encode())
    out = tmp_path / "out"
    status, err = bench(["--from", source, "-o", out], capsys)
    assert status == 1, err
    assert err.startswith("raytrace_addon bench: --from ") and words in err and len(err.splitlines()) == 1, err
    assert not out.exists() or os.listdir(out) == [] or sorted(os.listdir(out)) == ["results.json"]


def test_output_naming_an_existing_file_is_refused(tmp_path, capsys):
    out = tmp_path / "notes.txt"
    out.write_text("my notes")
    source = tmp_path / "results.json"
    source.write_text("{}")
    status, err = bench(["--from", source, "-o", out], capsys)
    assert status == 1 and "-o " in err and "not a folder" in err and len(err.splitlines()) == 1, err
    assert out.read_text() == "my notes"
