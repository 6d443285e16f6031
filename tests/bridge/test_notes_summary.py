"""convert.summarised_notes without bpy: notes of one kind about many materials or lights said once."""

from raytrace_addon.bridge.convert import material_notes, summarised_notes


def rough_metal(name, roughness):
    (note,) = material_notes(name, {"Metallic": 1.0, "Roughness": roughness})
    return note


def test_notes_of_one_kind_become_one_with_the_range_of_their_numbers():
    roughness = (0.09, 0.0007, 0.47, 0.3, 0.1, 0.2)
    notes = ([rough_metal(f"sphere_{k}", value) for k, value in enumerate(roughness)]
             + material_notes("Water", {"transmission": 1.0, "Roughness": 0.2})
             + ["shadows are off in the settings"])
    assert summarised_notes(notes) == [
        "6 materials (sphere_0, sphere_1, sphere_2, sphere_3 and 2 more): rough metal (roughness 0.0007 to 0.47): their "
        "blurred reflection is traced as a sharp mirror of (1 - roughness) their strength plus a broad highlight",
        "material 'Water': rough glass (roughness 0.2) is traced as smooth glass: sharp reflection and refraction",
        "shadows are off in the settings",
    ]


def test_a_kind_met_once_and_notes_about_no_one_thing_stay_as_they_are():
    notes = [rough_metal("Steel", 0.25), "the world colour comes from a texture: its unlinked colour is used",
             "light 'Sun': its angle is 0.5"]
    assert summarised_notes(notes) == notes
    assert summarised_notes([]) == []


def test_the_same_number_everywhere_stays_one_number_and_subjects_are_kept_apart():
    notes = [rough_metal("A", 0.5), "light 'A': its power is 2 W", rough_metal("B", 0.5),
             "light 'B': its power is 10 W", "light 'C': its power is 2.5 W"]
    assert summarised_notes(notes) == [
        "2 materials (A, B): rough metal (roughness 0.5): their blurred reflection is traced as a sharp mirror of "
        "(1 - roughness) their strength plus a broad highlight",
        "3 lights (A, B, C): their power is 2 to 10 W",
    ]
    five = [f"light 'L{k}': its power is {k} W" for k in range(5)]
    assert summarised_notes(five) == ["5 lights (L0, L1, L2, L3, L4): their power is 0 to 4 W"]  # all named


def test_a_name_with_digits_or_quotes_is_no_number():
    notes = [rough_metal("sphere_7", 0.1), rough_metal("it's 3", 0.2)]
    assert summarised_notes(notes)[0].startswith("2 materials (sphere_7, it's 3): rough metal (roughness 0.1 to 0.2)")
