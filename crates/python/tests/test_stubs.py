"""The wheel ships type stubs that describe exactly the module, and everything has a docstring."""

import ast
from pathlib import Path

import gtd

ALIASES = {"Points", "Vec3", "Gripper"}
CLASSES = ["Detection", "Target", "GripperParams", "Plane", "VoxelGrid"]


def stub_tree():
    path = Path(gtd.__file__).with_name("__init__.pyi")
    assert path.is_file(), f"no stubs in the installed package: {path}"
    assert path.with_name("py.typed").is_file()
    return ast.parse(path.read_text())


def test_stubs_name_every_public_name_and_nothing_else():
    tree = stub_tree()
    names = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    names |= {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)}
    # Submodules (`from . import tiles as tiles`).
    names |= {a.asname or a.name for n in tree.body if isinstance(n, ast.ImportFrom) and n.level == 1 for a in n.names}
    public = {n for n in dir(gtd) if not n.startswith("_") and n != "gtd"} | {"__version__"}
    assert names - ALIASES == public
    for cls in CLASSES:
        node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls)
        methods = {m.name for m in node.body if isinstance(m, ast.FunctionDef)} - {"__init__"}
        assert methods == {n for n in dir(getattr(gtd, cls)) if not n.startswith("_")}, cls


def test_every_function_and_class_has_a_docstring():
    for name in dir(gtd):
        obj = getattr(gtd, name)
        if callable(obj) and not name.startswith("_"):
            assert obj.__doc__ and obj.__doc__.strip(), name
    for cls in CLASSES:
        for name, member in vars(getattr(gtd, cls)).items():
            if not name.startswith("_"):
                assert member.__doc__ and member.__doc__.strip(), f"{cls}.{name}"
    assert "points" in gtd.detect.__text_signature__
