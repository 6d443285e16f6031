"""bench.sweep runs its kinds against the reference and reports them (a tiny raster: this checks the
script and the equality it prints, not speed)."""

from raytrace_addon.bench import sweep


def test_the_sweep_renders_its_kinds_as_the_reference_does(capsys):
    kinds = ["soft 2x2", "ellipsoids", "sheet 10000", "transparent glass 2x2"]
    assert sweep.main(["--size", "16", "9", "--repeats", "1", "--only", *kinds]) == 0
    printed = capsys.readouterr().out
    rows = [line for line in printed.splitlines() if line.split(" ")[0] in {k.split(" ")[0] for k in kinds}]
    assert len(rows) == len(kinds)
    # Every kind's counts of differing rgba, distance and object_index pixels are 0.
    assert all(row.split()[-4:-1] == ["0", "0", "0"] for row in rows), printed
