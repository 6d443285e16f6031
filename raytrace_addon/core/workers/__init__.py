"""Worker processes: the interpreter Blender runs, checked (interpreter.start_checked_child),
and the pool of workers that trace tiles with the core (pool)."""
