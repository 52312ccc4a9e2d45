"""The public names: each documented, each in the stub file with the same members."""

import ast
import inspect
from pathlib import Path

import preselect

STUB = Path(preselect.__file__).with_name("_preselect.pyi")


def public(obj):
    return [n for n in dir(obj) if not n.startswith("_")]


def stub_names():
    tree = ast.parse(STUB.read_text())
    names = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            names[node.name] = {
                n.name for n in node.body if isinstance(n, (ast.FunctionDef, ast.AnnAssign)) and hasattr(n, "name")
            } | {n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}
        elif isinstance(node, ast.FunctionDef):
            names[node.name] = None
    return names


def test_every_public_name_has_a_docstring():
    assert preselect.__doc__ and "Solver" in preselect.__doc__
    for name in preselect.__all__:
        obj = getattr(preselect, name)
        if name == "__version__":
            continue
        assert (obj.__doc__ or "").strip(), name
        if inspect.isclass(obj):
            for member in public(obj):
                assert (getattr(obj, member).__doc__ or "").strip(), f"{name}.{member}"


def test_the_stub_lists_every_name_and_member():
    stub = stub_names()
    for name in preselect.__all__:
        if name == "__version__":
            continue
        assert name in stub, name
        obj = getattr(preselect, name)
        if inspect.isclass(obj):
            assert set(public(obj)) == {m for m in stub[name] if not m.startswith("_")}, name


def test_version_is_the_crates():
    cargo = (Path(__file__).resolve().parents[1] / "Cargo.toml").read_text()
    assert f'version = "{preselect.__version__}"' in cargo
