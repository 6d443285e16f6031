"""Does not load: a syntax error on line 4."""


def viewing_ray(camera, i, j)
    return None
