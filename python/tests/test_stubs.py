"""One source of truth for the package's types and documentation:
sinscal/__init__.py is annotated and documents the public API (no
__init__.pyi shadows it), and sinscal/_sinscal.pyi types exactly what the
compiled module has, with its signatures."""

import ast
import inspect

import sinscal
from sinscal import _sinscal
from conftest import ROOT

PACKAGE = ROOT / "python" / "sinscal"


def _stub():
    """{name: node} of the stub's top level; classes as {member: node}."""
    tree = ast.parse((PACKAGE / "_sinscal.pyi").read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            out[node.name] = {n.name: n for n in node.body if isinstance(n, ast.FunctionDef)}
        elif isinstance(node, ast.FunctionDef):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign):
            out[node.target.id] = node
    return out


def _public(obj):
    return {n for n in dir(obj) if not n.startswith("_")}


def _params(node):
    """(name, default or None) of a stub function's parameters."""
    args = node.args.args
    defaults = [None] * (len(args) - len(node.args.defaults)) + [ast.literal_eval(d) for d in node.args.defaults]
    return [(a.arg, d) for a, d in zip(args, defaults) if a.arg != "self"]


def _signature(fn):
    return [
        (p.name, None if p.default is inspect.Parameter.empty else p.default)
        for p in inspect.signature(fn).parameters.values()
        if p.name != "self"
    ]


def test_no_stub_shadows_the_annotated_package():
    assert not (PACKAGE / "__init__.pyi").exists()


def test_the_extension_stub_lists_what_the_module_has():
    stub = _stub()
    assert set(stub) == _public(_sinscal) | {"__version__"}
    for cls in ("Plan", "Unit"):
        assert set(stub[cls]) == _public(getattr(_sinscal, cls)), cls
        for name, node in stub[cls].items():
            member = getattr(getattr(_sinscal, cls), name)
            if callable(member):
                assert _params(node) == _signature(member), f"{cls}.{name}"


def test_the_extension_stub_has_the_compiled_signatures():
    for name, node in _stub().items():
        fn = getattr(_sinscal, name, None)
        if isinstance(node, ast.FunctionDef) and callable(fn):
            assert _params(node) == _signature(fn), name


def test_the_public_api_is_annotated():
    """Every public function and method of sinscal/__init__.py annotates its
    parameters and its result: the module is its own stub."""
    missing = []
    for name in sinscal.__all__:
        obj = getattr(sinscal, name)
        if inspect.isclass(obj) and obj.__module__ == "sinscal":
            items = [(f"{name}.{m}", f) for m, f in vars(obj).items() if inspect.isfunction(f)]
        elif inspect.isfunction(obj) and obj.__module__ == "sinscal":
            items = [(name, obj)]
        else:
            continue
        for qual, f in items:
            sig = inspect.signature(f)
            if sig.return_annotation is inspect.Signature.empty and not qual.endswith("__init__"):
                missing.append(f"{qual}: result")
            for p in sig.parameters.values():
                if p.name != "self" and p.annotation is inspect.Parameter.empty:
                    missing.append(f"{qual}: {p.name}")
    assert not missing, missing
