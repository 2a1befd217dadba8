"""The package's layers: imports point down only, and importing SACSBD does not import composition."""

import ast
import pathlib
import subprocess
import sys

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "sb3_sbd"
#: Each layer may import its own and the layers before it; the package face (__init__.py) may import all.
LAYERS = ("common", "envs", "sac_sbd", "composition", "joint_sbd", "analysis", "experiments", "tools")


def layer_of(module: str) -> int:
    """The layer of a module path ``sb3_sbd.<layer>...`` (the face, ``sb3_sbd`` itself: above all)."""
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 else len(LAYERS)


def imported_modules(path: pathlib.Path) -> list[tuple[int, str, bool]]:
    """(line, module, at module level) of every import of an sb3_sbd module in a file."""
    tree = ast.parse(path.read_text())
    top_level = {id(node) for node in tree.body} | {
        id(child)
        for node in tree.body
        if isinstance(node, ast.If)
        for child in node.body  # TYPE_CHECKING blocks
    }
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("sb3_sbd"):
            names = [node.module] if node.module != "sb3_sbd" else [f"sb3_sbd.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names if a.name.startswith("sb3_sbd.")]
        else:
            continue
        found += [(node.lineno, name, id(node) in top_level) for name in names]
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.parent != PACKAGE)


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(PACKAGE)) for p in MODULES])
def test_imports_point_down(path):
    own = LAYERS.index(path.relative_to(PACKAGE).parts[0])
    upward = [f"{line}: {name}" for line, name, _ in imported_modules(path) if layer_of(name) > own]
    assert not upward, f"{path.relative_to(PACKAGE)} imports a layer above its own ({LAYERS[own]}): {upward}"


def test_the_library_never_imports_experiments():
    library = [p for p in MODULES if p.relative_to(PACKAGE).parts[0] not in ("experiments", "tools")]
    imports = [(p, name) for p in library for _, name, _ in imported_modules(p) if name.startswith("sb3_sbd.experiments")]
    assert not imports


def test_importing_sacsbd_imports_no_composition():
    code = (
        "import sys; from sb3_sbd.sac_sbd import SACSBD; "
        "print(sorted(m for m in sys.modules if m.startswith(('sb3_sbd.composition', 'sb3_sbd.joint_sbd', "
        "'sb3_sbd.analysis', 'sb3_sbd.experiments'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_public_names_are_the_modules_own():
    import sb3_sbd
    from sb3_sbd import composition, joint_sbd, sac_sbd
    from sb3_sbd.analysis import evaluation

    assert sb3_sbd.SACSBD is sac_sbd.SACSBD and sb3_sbd.JointSBD is joint_sbd.JointSBD
    assert sb3_sbd.evaluate_success is evaluation.evaluate_success
    for name in ("HierarchicalSkillEnv", "FlatHybridAction", "MetaPolicy", "FrozenPrimitive", "load_primitive"):
        assert getattr(sb3_sbd, name) is getattr(composition, name)
    assert set(sb3_sbd.__all__) <= set(dir(sb3_sbd))


EXPERIMENTS = PACKAGE / "experiments"
#: The modules of the paper's layer that run commands rather than answer questions: the registry imports none.
COMMANDS = ("sb3_sbd.experiments.methods", "sb3_sbd.experiments.cli", "sb3_sbd.experiments.ray_sweep")


def dotted_imports(path: pathlib.Path) -> list[tuple[int, str]]:
    """(line, name) of every sb3_sbd module or name a file imports: ``from a.b import c`` gives ``a.b`` and ``a.b.c``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("sb3_sbd"):
            found += [(node.lineno, node.module)] + [(node.lineno, f"{node.module}.{a.name}") for a in node.names]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("sb3_sbd")]
    return found


def test_the_registry_imports_no_command():
    imports = [(line, name) for line, name in dotted_imports(EXPERIMENTS / "registry.py") if name.startswith(COMMANDS)]
    assert imports == [], "the registry (tasks, methods, configs) must not import the method runner or the command line"


def test_no_module_imports_the_method_runner():
    """The library-like modules read the tasks and methods from the registry; the command line runs the runner by name."""
    imports = [
        (str(p.relative_to(PACKAGE)), line)
        for p in MODULES
        for line, name in dotted_imports(p)
        if name == "sb3_sbd.experiments.methods" or name.startswith("sb3_sbd.experiments.methods.")
    ]
    assert imports == []
    # the check sees `from sb3_sbd.experiments import methods` too (this file's form)
    assert "sb3_sbd.experiments.methods" in {name for _, name in dotted_imports(pathlib.Path(__file__))}


def test_the_method_runner_still_gives_the_registry_names():
    """Code written before the split (``from sb3_sbd.experiments.methods import TASKS, hyperparams``) keeps working."""
    from sb3_sbd.experiments import methods, registry

    names = ["TASKS", "METHODS", "Method", "get_method", "check_task", "hyperparams", "hierarchical_kwargs"]
    names += ["primitive_paths", "primitive_available", "primitive_recipe", "primitive_command", "load_meta_run"]
    names += ["missing_primitives", "missing_primitives_message"]
    assert [name for name in names if getattr(methods, name) is not getattr(registry, name)] == []
