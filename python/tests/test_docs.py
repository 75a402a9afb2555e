"""Docstrings on every public function, class, method and property, and the
type stubs (magcal/__init__.pyi) naming the same API as the module."""

import ast
import inspect
from pathlib import Path

import pytest

import magcal


def public(names):
    return {n for n in names if not n.startswith("_")}


def stub_tree():
    path = Path(magcal.__file__).with_name("__init__.pyi")
    assert path.is_file(), f"no stubs beside the package: {path}"
    tree = ast.parse(path.read_text())
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    classes = {}
    for n in tree.body:
        if isinstance(n, ast.ClassDef):
            # Methods and properties; instance attributes (InputError's
            # file, line, ...) are annotations.
            methods = {m.name for m in n.body if isinstance(m, ast.FunctionDef)}
            attributes = {m.target.id for m in n.body
                          if isinstance(m, ast.AnnAssign) and isinstance(m.target, ast.Name)}
            for base in n.bases:  # a base stubbed above: its members too
                if isinstance(base, ast.Name) and base.id in classes:
                    methods |= classes[base.id][0]
                    attributes |= classes[base.id][1]
            classes[n.name] = (methods, attributes)
    return functions, classes


def class_members(cls):
    """The public attributes a class defines itself or inherits from
    magcal's classes (not from object or pybind11's base)."""
    names = set()
    for base in cls.__mro__:
        if base.__module__.startswith("magcal") or base.__module__ == "_magcal":
            names |= public(vars(base))
    return names


def test_every_public_name_has_a_docstring():
    missing = []
    for name in magcal.__all__:
        obj = getattr(magcal, name)
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj):
            for member in class_members(obj):
                attr = inspect.getattr_static(obj, member)
                if not (getattr(attr, "__doc__", None) or "").strip():
                    missing.append(f"{name}.{member}")
    assert not missing, f"no docstring: {missing}"


def test_the_stubs_name_the_modules_api():
    functions, classes = stub_tree()
    runtime = set(magcal.__all__)
    assert runtime == functions | classes.keys(), (
        runtime ^ (functions | classes.keys()))
    for name, (methods, attributes) in classes.items():
        cls = getattr(magcal, name)
        have = class_members(cls)
        assert have <= methods | attributes, (
            f"{name}: not in the stubs: {sorted(have - methods - attributes)}")
        stubbed = public(methods)
        assert stubbed <= have, f"{name}: stubbed but absent: {sorted(stubbed - have)}"


@pytest.mark.parametrize("name", ["calibrate", "simulate_turntable", "simulate_free", "allan",
                                  "crlb_norm_only", "crlb_known_angle"])
def test_the_stubs_keywords_are_the_functions(name):
    """Each stubbed function takes the keywords the stub gives it."""
    path = Path(magcal.__file__).with_name("__init__.pyi")
    tree = ast.parse(path.read_text())
    (node,) = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == name]
    stub = [a.arg for a in node.args.args + node.args.kwonlyargs]
    func = getattr(magcal, name)
    try:
        runtime = list(inspect.signature(func).parameters)
    except ValueError:
        # An extension function: its pybind11 signature is the first line of
        # its docstring, "name(a: ..., *, b: ...) -> ...".
        first = func.__doc__.splitlines()[0]
        args = first[first.index("(") + 1:first.rindex(") ->")]
        runtime = [a.split(":")[0].strip() for a in args.split(", ") if a.strip() != "*"]
    assert stub == runtime


def test_the_readmes_python_example_runs():
    """The README's Python section, as a new user pastes it (from the
    repository's root, where its path to the bundled sample points)."""
    import os
    import subprocess
    import sys
    repo = Path(__file__).resolve().parents[2]
    text = (repo / "README.md").read_text()
    start = text.index("```python\n") + len("```python\n")
    code = text[start:text.index("```\n", start)]
    assert "magcal.calibrate" in code
    r = subprocess.run([sys.executable, "-c", code], cwd=repo, capture_output=True, text=True,
                       env=dict(os.environ), timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("turntable [["), r.stdout
