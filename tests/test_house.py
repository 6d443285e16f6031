"""House rules read from the sources: short functions, no import cycle, no citation of a path
outside the repository, and bpy only where the layers allow it. They need neither numpy nor bpy: the files are parsed, not imported."""

import ast
import os
import re
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "raytrace_addon"
# A function longer than this is split into named steps.
MAX_FUNCTION_LINES = 60


def package_modules():
    """{dotted module name: (path, is_package)} of every module of the package."""
    modules = {}
    for folder, _, files in os.walk(os.path.join(ROOT, PACKAGE)):
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                parts = os.path.relpath(path, ROOT)[:-3].split(os.sep)
                is_package = parts[-1] == "__init__"
                modules[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    return modules


def parsed(path):
    with open(path, encoding="utf-8") as f:
        return ast.parse(f.read(), path)


def long_functions(tree, limit):
    """(name, first line, lines) of each function or method of tree longer than limit lines."""
    return [(node.name, node.lineno, node.end_lineno - node.lineno + 1) for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > limit]


def imported_modules(module, is_package, tree, modules):
    """The package's modules that `module` imports anywhere in its file (inside functions too)."""
    found = set()
    base = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                target = ".".join(base[:len(base) - node.level + 1] + ([node.module] if node.module else []))
            else:
                target = node.module
            # `from X import name` imports module X.name where that is a module, X otherwise.
            found.update(f"{target}.{alias.name}" if f"{target}.{alias.name}" in modules else target
                         for alias in node.names)
    return {name for name in found if name in modules and name != module}


def import_graph(modules):
    return {name: imported_modules(name, is_package, parsed(path), modules)
            for name, (path, is_package) in modules.items()}


def cycle_in(graph):
    """One import cycle of graph as a list of modules (first = last), or None."""
    state = {}

    def visit(node, path):
        state[node] = "open"
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                return path[path.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt, path)
                if found:
                    return found
        state[node] = "done"
        path.pop()
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node, [])
            if found:
                return found
    return None


def repository_files():
    """The repository's files: what git tracks (and what is new beside it), else a walk of the tree."""
    try:
        listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                                cwd=ROOT, capture_output=True, check=True, timeout=60).stdout
        return sorted({name for name in listed.decode().split("\0") if name})
    except (OSError, subprocess.SubprocessError):
        skipped = {".git", ".venv", "venvs", "__pycache__", "dist"}
        return sorted(os.path.relpath(os.path.join(folder, name), ROOT)
                      for folder, dirs, files in os.walk(ROOT)
                      if not dirs.__setitem__(slice(None), [d for d in dirs if d not in skipped])
                      for name in files)


# Paths outside the repository that docs and code once cited: the shared notes and the machine's
# work folders. Written as patterns so that this file does not cite them itself.
OUTSIDE = re.compile(r"facts\.md|\.\./shared|(?<![\w.])/wor[k]/")

# Blender's own modules: only a Blender (or its bpy module) has them.
BLENDER_MODULES = ("bpy", "mathutils", "gpu", "blf", "bmesh")
# The layers that never import them, not even through another module of the package.
BPY_FREE = (f"{PACKAGE}.core", f"{PACKAGE}.bridge")
# Where else bpy is imported: the command line and the benchmark, to run on Blender's bpy.
BPY_USERS = (f"{PACKAGE}.blender", f"{PACKAGE}.commands", f"{PACKAGE}.bench")
# Modules of blender/ that reach none of Blender's modules, each with why it is there.
BLENDER_SIDE_WITHOUT_BPY = {
    f"{PACKAGE}.blender": "the package's docstring",
    f"{PACKAGE}.blender.engine_id": "the engine's bl_idname, a leaf so that no import cycle needs it",
    f"{PACKAGE}.blender.verify_cast": "Blender's ray casts object by object: it calls the depsgraph and "
                                      "Object.ray_cast handed to it, with nothing to import from bpy",
}


def in_layer(module, layers):
    return any(module == layer or module.startswith(layer + ".") for layer in layers)


def blender_imports(tree):
    """Blender's modules that a parsed file imports anywhere (inside functions too)."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    return names & set(BLENDER_MODULES)


def reached(graph, start):
    """Every module of the package that importing `start` can import, `start` included."""
    seen, todo = set(), [start]
    while todo:
        module = todo.pop()
        if module not in seen:
            seen.add(module)
            todo.extend(graph[module])
    return seen


def test_no_function_longer_than_60_lines():
    too_long = [f"{os.path.relpath(path, ROOT)}:{line} {name} ({lines} lines)"
                for path, _ in package_modules().values()
                for name, line, lines in long_functions(parsed(path), MAX_FUNCTION_LINES)]
    assert not too_long, "split into named steps: " + "; ".join(too_long)


def test_no_import_cycle_among_the_package_modules():
    cycle = cycle_in(import_graph(package_modules()))
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_file_cites_a_path_outside_the_repository():
    cited = []
    for name in repository_files():
        path = os.path.join(ROOT, name)
        if not os.path.isfile(path):
            continue  # deleted from the work tree, still in the index
        with open(path, "rb") as f:
            text = f.read().decode("utf-8", errors="replace")
        cited += [f"{name}:{text.count(chr(10), 0, m.start()) + 1} {m.group()}" for m in OUTSIDE.finditer(text)]
    assert not cited, "copy the fact into docs instead: " + "; ".join(cited)


def test_core_and_bridge_never_import_blender_modules():
    """core/ and bridge/ run without Blender: none of their modules imports bpy, mathutils, gpu,
    blf or bmesh, nor a module of the package outside core/ and bridge/ (which might)."""
    modules = package_modules()
    graph = import_graph(modules)
    found = []
    for module in sorted(name for name in modules if in_layer(name, BPY_FREE)):
        found += [f"{module} imports {name}" for name in sorted(blender_imports(parsed(modules[module][0])))]
        # No edge out of the two layers, so nothing they reach lies outside them.
        found += [f"{module} imports {other}" for other in sorted(graph[module]) if not in_layer(other, BPY_FREE)]
    assert not found, "; ".join(found)


def test_bpy_is_imported_only_by_the_blender_layer_and_its_front_ends():
    """Outside blender/, only the command line and the benchmark import Blender's modules; and
    every module of blender/ does, itself or through another module of blender/ (a bpy-free one
    belongs in bridge/)."""
    modules = package_modules()
    graph = import_graph(modules)
    uses = {name: bool(blender_imports(parsed(path))) for name, (path, _) in modules.items()}
    outside = [name for name, used in sorted(uses.items()) if used and not in_layer(name, BPY_USERS)]
    assert not outside, "Blender's modules imported outside blender/: " + ", ".join(outside)
    layer = f"{PACKAGE}.blender"
    without = [name for name in sorted(modules) if in_layer(name, (layer,))
               and not any(uses[other] for other in reached(graph, name) if in_layer(other, (layer,)))]
    assert without == sorted(BLENDER_SIDE_WITHOUT_BPY), "bpy-free modules in blender/ (move them to bridge/): " + \
        ", ".join(sorted(set(without) - set(BLENDER_SIDE_WITHOUT_BPY)))


def test_the_rules_find_what_they_look_for():
    """Each check on a small made-up case: a long function, a cycle through an import inside a
    function, and a citation."""
    source = "def f():\n" + "    x = 1\n" * MAX_FUNCTION_LINES + "    return x\n"
    assert [(name, lines) for name, _, lines in long_functions(ast.parse(source), MAX_FUNCTION_LINES)] == [
        ("f", MAX_FUNCTION_LINES + 2)]
    modules = {"p": ("", True), "p.a": ("", False), "p.b": ("", False)}
    a = ast.parse("from . import b\n")
    b = ast.parse("def g():\n    from .a import name\n")
    graph = {"p": set(), "p.a": imported_modules("p.a", False, a, modules),
             "p.b": imported_modules("p.b", False, b, modules)}
    assert cycle_in(graph) == ["p.a", "p.b", "p.a"]
    assert OUTSIDE.search("see " + "facts" + ".md") and OUTSIDE.search("cd " + "/work" + "/main")
    assert not OUTSIDE.search("docs/scene.md and a /tmp/working/ folder")
    assert blender_imports(ast.parse("def f():\n    from mathutils import Vector\n    import numpy\n")) == {"mathutils"}
    assert blender_imports(ast.parse("from .gpu import x\nimport bpy.props\n")) == {"bpy"}
    assert reached(graph, "p.a") == {"p.a", "p.b"} and reached({"p": set()}, "p") == {"p"}
