"""The render engine's id: what the engine, the render gate and the panels share, in a module
that imports none of them (so none of them imports another for it)."""

ENGINE_ID = "RAYTRACE_EUVW"
