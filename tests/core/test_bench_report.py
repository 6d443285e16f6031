"""Benchmark bookkeeping: timing statistics, the machine record, the README section."""

import pytest

from raytrace_addon.__main__ import main
from raytrace_addon.bench.report import (README_BEGIN, README_END, SPREAD_WARNING, machine, machine_markdown,
                                         reading_paragraphs, replace_readme_section, summarise)


def test_summarise_takes_the_median_and_flags_wide_spreads():
    calm = summarise([1.0, 1.2, 1.1])
    assert calm["median"] == 1.1 and not calm["spread_warning"]
    noisy = summarise([1.0, 1.0, SPREAD_WARNING * 1.01])
    assert noisy["median"] == 1.0 and noisy["spread_warning"]


def test_machine_names_cpu_cores_and_numpy():
    info = machine()
    assert info["cpu"] and info["cores"] >= 1 and info["numpy"]


def test_the_readme_section_is_replaced_between_its_markers_only():
    text = f"# Title\nbefore\n{README_BEGIN}\nold table\n{README_END}\nafter\n"
    new = replace_readme_section(text, "new table")
    assert new == f"# Title\nbefore\n{README_BEGIN}\nnew table\n{README_END}\nafter\n"
    assert replace_readme_section(new, "new table") == new
    with pytest.raises(ValueError, match="no section"):
        replace_readme_section("# no markers\n", "new table")


@pytest.mark.parametrize("make_args, message", [
    (lambda d: ["--readme", str(d / "README.md")], "--readme needs --docs"),
    (lambda d: ["--docs", str(d), "--readme", str(d / "missing.md")], "No such file"),
    (lambda d: ["--docs", str(d), "--readme", str(d / "plain.md")], "no section"),
])
def test_bench_refuses_a_readme_it_cannot_write_before_measuring(tmp_path, capsys, make_args, message):
    """Checked before any measuring (these runs would need bpy and minutes otherwise)."""
    (tmp_path / "README.md").write_text(f"{README_BEGIN}\n{README_END}\n")
    (tmp_path / "plain.md").write_text("# a README without the markers\n")
    before = {p.name: p.read_text() for p in tmp_path.iterdir()}
    assert main(["bench", *make_args(tmp_path)]) == 1
    assert message in capsys.readouterr().err
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == before


def test_a_busy_machine_is_said_beside_the_numbers():
    info = {"cpu": "x", "cores": 2, "python": "3", "numpy": "1", "blas": "b", "platform": "p",
            "load_average_start": [0.5, 0.4, 0.3], "load_average_end": [1.9, 1.0, 0.5]}
    assert "busy" not in machine_markdown(info)
    info["load_average_end"] = [8.2, 10.2, 11.6]
    assert "The machine was busy (a load average of 11.6 on 2 cores)" in machine_markdown(info)


def test_the_glass_paragraph_says_only_what_is_about_glass():
    """The reader's notes about the glass balls (by object or material name) in the Glass paragraph;
    all of the scene's notes, metals included, in a paragraph of their own."""
    notes = ["material 'Ball': rough glass (roughness 0.2) is traced as smooth glass: sharp reflection and refraction",
             "material 'Steel': rough metal (roughness 0.3): its blurred reflection is traced as a sharp mirror",
             "material 'Iron': rough metal (roughness 0.4): its blurred reflection is traced as a sharp mirror",
             "object 'glass_2': Blender hides it from glossy rays; the tracer's reflected and refracted rays still see it",
             "shadows are off in the settings"]
    entry = {"family": "weekend", "glass": 2, "glass_as_read": {"transmission": 1.0, "ior": 1.5},
             "glass_subjects": ["Ball", "glass_1", "glass_2"], "notes": notes}
    glass, scene = reading_paragraphs({"weekend 11": entry, "field 100": {"family": "field", "notes": []}})
    assert glass.startswith("Glass: the 2 glass balls of the weekend scene") and "refracts them" in glass
    assert "rough glass" in glass and "hides it from glossy rays" in glass
    assert "metal" not in glass and "shadows" not in glass, glass
    assert scene.startswith("The scene reader's notes on the weekend scene: ") and "2 materials (Steel, Iron)" in scene
    assert all(kind in scene for kind in ("rough glass", "glossy rays", "shadows are off")), scene
    # Without glass notes it says so; from results that did not keep the subjects it says nothing of notes.
    entry.update(notes=notes[1:3])
    assert "(its notes about them: none)" in reading_paragraphs({"weekend 11": entry})[0]
    del entry["glass_subjects"]
    assert "notes" not in reading_paragraphs({"weekend 11": entry})[0]
