"""Imports point one way: no import circle, no import from a lower layer to a higher one.

Every module of ``femnet`` is parsed with :mod:`ast` (nothing is imported), and
its imports, the function-level (lazy) ones included, make a graph of modules.

Layers, low to high (:data:`LAYERS`, the table of docs/architecture.md): a
module imports only from its own layer or a lower one; the siblings of
:data:`SIBLINGS` share a layer and never import each other.

====  =============================================  ==================================================
rank  layer                                          why there
====  =============================================  ==================================================
0     ``femnet`` (``__version__`` only), ``errors``,  no femnet imports but ``errors``: the exceptions
      ``timing``                                     and stage timers of every layer
1     ``solvers``                                    sparse linear algebra on matrices, knows no network
2     ``frame``                                      the frame model, the one factorized solve, the one
                                                     solution type; it sees arrays, never the generators
3     ``network``                                    generators, on the frame's graph steps
4     ``problem``, ``guard``                         the user-network model (built from polylines, never
                                                     from files); the memory guard, whose dof
                                                     estimates use the network density
                                                     (``network.density``), so it cannot sit at 0
5     ``io``                                         every file format (networks, solutions, problems,
                                                     fibre tables, CT-FIRE, shear curves, CSV, VTU, the
                                                     HDF5 base) and its primitives (atomic writes,
                                                     bounded reading); the model's lazy
                                                     ``Problem.read`` / ``write`` reaches up to them
                                                     (the one allowed exception)
6     ``analysis``, ``continuum``                    mode fits and the n-frame rotation, affine moduli,
                                                     decay-form fits with jackknife errors; the
                                                     continuum references fitted the same way
7     ``runs``                                       the one runner and the results-file base; it is
                                                     given each study's per-network function and store
8     ``bulk``, ``ensemble``, ``greens``,            the studies (and, in ``nonlinear``, the
      ``nonlinear``, ``active``                      corotational engine beside the shear study)
9     ``bench``, ``plot``                            measure and draw the library (never the CLI)
10    ``cli``, ``__main__``                          the ``femnet`` command: flags become Python
                                                     arguments here and only here
====  =============================================  ==================================================
"""

import ast
import collections
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "femnet"

#: layer of each subpackage (or module: the longest name that matches), low to high
LAYERS = (
    ("femnet", "femnet.errors", "femnet.timing"),
    ("femnet.solvers",),
    ("femnet.frame",),
    ("femnet.network",),
    ("femnet.problem", "femnet.guard"),
    ("femnet.io",),
    ("femnet.analysis", "femnet.continuum"),
    ("femnet.runs",),
    ("femnet.bulk", "femnet.ensemble", "femnet.greens", "femnet.nonlinear", "femnet.active"),
    ("femnet.bench", "femnet.plot"),
    ("femnet.cli", "femnet.__main__"),
)
#: layer-mates that never import each other
SIBLINGS = set()
RANK = {pkg: r for r, layer in enumerate(LAYERS) for pkg in layer}

#: the one circle allowed: the problem model's lazy ``Problem.read`` / ``write``
#: convenience to its file formats (as scikit-fem's ``Mesh.load``)
ALLOWED_CIRCLES = [frozenset({"femnet.io.npz", "femnet.io.problemfile", "femnet.problem.convert",
                              "femnet.problem.model"})]
#: (importer, imported) edges allowed to run up a layer: that convenience's lazy imports
ALLOWED_UPWARD = {("femnet.problem.model", "femnet.io.problemfile"),
                  ("femnet.problem.model", "femnet.io.npz")}


def modules(root=ROOT):
    """module name -> path of every ``.py`` file under ``root`` (``femnet.x`` for ``x/__init__.py``)."""
    out = {}
    for p in sorted(root.rglob("*.py")):
        parts = p.relative_to(root.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def import_edges(mods):
    """``(importer, imported module, imported names, line)`` for every femnet import of
    every module, at any depth (function-level imports included)."""
    edges = []
    for name, path in mods.items():
        pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [(a.name, ()) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                targets = [(f"{base}.{a.name}", (a.name,)) if f"{base}.{a.name}" in mods
                           else (base, (a.name,)) for a in node.names]
            else:
                continue
            for target, names in targets:
                if target.split(".")[0] != "femnet":
                    continue
                while target not in mods:
                    target = target.rpartition(".")[0]
                if target != name:
                    edges.append((name, target, names, node.lineno))
    return edges


def layer(module):
    """The :data:`LAYERS` entry a module belongs to: the longest of the module
    itself, its subpackage (``femnet.x``) or ``femnet`` that has a rank."""
    parts = module.split(".")
    return next(k for k in (".".join(parts[:i]) for i in range(len(parts), 0, -1)) if k in RANK)


def circles(mods, edges):
    """Strongly connected components (more than one module) of the import graph."""
    graph = collections.defaultdict(set)
    for a, b, _, _ in edges:
        graph[a].add(b)
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):                       # Tarjan; the package is shallow enough for recursion
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(frozenset(comp))

    for v in mods:
        if v not in index:
            visit(v)
    return out


def upward(edges):
    """Imports that run from a layer to a higher one, or between :data:`SIBLINGS`."""
    bad = []
    for a, b, names, line in edges:
        la, lb = layer(a), layer(b)
        if la == lb or (a, b) in ALLOWED_UPWARD:
            continue
        if b == "femnet" and set(names) <= {"__version__"}:
            continue
        if RANK[la] < RANK[lb]:
            bad.append(f"{a}:{line} imports {b} ({la} is layer {RANK[la]}, {lb} layer {RANK[lb]})")
        elif frozenset({la, lb}) in SIBLINGS:
            bad.append(f"{a}:{line} imports {b} (siblings in layer {RANK[la]})")
    return bad


@pytest.fixture(scope="module")
def graph():
    mods = modules()
    return mods, import_edges(mods)


def test_every_subpackage_has_a_layer(graph):
    mods, _ = graph
    assert {layer(m) for m in mods} == set(RANK)


def test_no_import_circle_but_the_allowed_one(graph):
    found = circles(*graph)
    bad = [sorted(c) for c in found if c not in ALLOWED_CIRCLES]
    assert not bad, "\n".join(" <-> ".join(c) for c in bad)
    assert all(c in found for c in ALLOWED_CIRCLES), "stale ALLOWED_CIRCLES entry"


def test_no_import_runs_up_a_layer(graph):
    _, edges = graph
    bad = upward(edges)
    assert not bad, "\n".join(bad)
    assert ALLOWED_UPWARD <= {(a, b) for a, b, _, _ in edges}, "stale ALLOWED_UPWARD entry"


def test_the_root_package_is_imported_for_its_version_only(graph):
    _, edges = graph
    bad = [f"{a}:{line} imports {names} from femnet" for a, b, names, line in edges
           if b == "femnet" and not set(names) <= {"__version__"}]
    assert bad == []


def test_no_private_name_crosses_modules(graph):
    _, edges = graph
    bad = [f"{a}:{line} imports {n} from {b}" for a, b, names, line in edges for n in names
           if n.startswith("_") and not n.startswith("__")]
    assert not bad, "\n".join(bad)


#: modules outside ``femnet.cli`` whose messages still word command-line flags, and why
#: (the lead's part of issue 20 removes them)
FLAG_WORDING = {}
FLAG = re.compile(r"(?<![\w-])--[a-z]")


def flag_strings(mods):
    """``(module, line, text)`` of every string outside ``femnet.cli`` (docstrings
    excepted) that names a command-line flag."""
    out = []
    for name, path in mods.items():
        if name == "femnet.cli" or name.startswith("femnet.cli.") or name == "femnet.__main__":
            continue
        tree = ast.parse(path.read_text(), str(path))
        docs = {id(n.body[0].value) for n in ast.walk(tree)
                if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
                and n.body and isinstance(n.body[0], ast.Expr)
                and isinstance(n.body[0].value, ast.Constant)}
        out += [(name, n.lineno, n.value) for n in ast.walk(tree)
                if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs
                and FLAG.search(n.value)]
    return out


def test_library_messages_name_python_arguments(graph):
    """Errors raised below the command line name the Python argument; the CLI
    words them with its flags (:meth:`femnet.errors.FemnetError.worded`)."""
    mods, _ = graph
    found = flag_strings(mods)
    bad = [f"{m}:{line}: {text!r}" for m, line, text in found if m not in FLAG_WORDING]
    assert not bad, "\n".join(bad)
    assert set(FLAG_WORDING) <= {m for m, _, _ in found}, "stale FLAG_WORDING entry"


def test_no_library_signature_takes_flag_names(graph):
    """No function below the command line takes the names its messages should use
    (``argument_names=``, ``option=``): it marks its arguments (:func:`femnet.errors.arg`)
    and the command line's flag tables word them."""
    mods, _ = graph
    bad = [f"{name}:{n.lineno} {n.name}({a.arg}=)" for name, path in mods.items()
           if not (name == "femnet.cli" or name.startswith("femnet.cli."))
           for n in ast.walk(ast.parse(path.read_text()))
           if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
           for a in n.args.args + n.args.kwonlyargs if a.arg in ("argument_names", "option")]
    assert not bad, "\n".join(bad)


def test_components_are_computed_in_one_module(graph):
    """Connected components (and so representatives and contraction) come from
    :mod:`femnet.frame.graph` alone."""
    mods, _ = graph
    users = sorted(name for name, path in mods.items()
                   for n in ast.walk(ast.parse(path.read_text()))
                   if isinstance(n, ast.ImportFrom) and n.module == "scipy.sparse.csgraph"
                   and any(a.name == "connected_components" for a in n.names))
    assert users == ["femnet.frame.graph"]


def test_the_checks_see_a_circle_and_an_upward_import(tmp_path):
    """The graph and both checks on a made-up package: they are not vacuous."""
    pkg = tmp_path / "femnet"
    for sub in ("frame", "cli"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "frame" / "a.py").write_text("def f():\n    from femnet.frame import b\n")
    (pkg / "frame" / "b.py").write_text("from .a import f\nimport femnet.cli.main\n"
                                        "from femnet.network import x\n")
    (pkg / "network").mkdir()
    (pkg / "network" / "__init__.py").write_text("")
    (pkg / "cli" / "main.py").write_text("import os\n")
    mods = modules(pkg)
    edges = import_edges(mods)
    assert circles(mods, edges) == [frozenset({"femnet.frame.a", "femnet.frame.b"})]
    assert upward(edges) == ["femnet.frame.b:2 imports femnet.cli.main "
                             "(femnet.frame is layer 2, femnet.cli layer 10)",
                             "femnet.frame.b:3 imports femnet.network "
                             "(femnet.frame is layer 2, femnet.network layer 3)"]
    (pkg / "frame" / "c.py").write_text('"""Docstring with --flag."""\n'
                                        'def f():\n    raise ValueError("--steps must be >= 1")\n')
    assert flag_strings(modules(pkg)) == [("femnet.frame.c", 3, "--steps must be >= 1")]


#: the studies: each imports the runs layer and below, never another study (the shear
#: study's two modules sit in ``femnet.nonlinear`` beside the engine, which is no study)
STUDIES = ("femnet.ensemble", "femnet.greens", "femnet.bulk", "femnet.active",
           "femnet.nonlinear.shear", "femnet.nonlinear.shear_store")
#: study-to-study imports not yet removed (issue 31, item 3): Green's functions share the
#: disc ensembles' file format and polar grids and draw the bulk study's periodic networks;
#: shear (in ``femnet.nonlinear``) pins clusters and takes the contraction threshold from bulk.
#: The check fails on any other, and on an entry that no longer holds.
STUDY_EDGES_LEFT = {("femnet.greens", "femnet.ensemble"), ("femnet.greens", "femnet.bulk"),
                    ("femnet.nonlinear.shear", "femnet.bulk")}


def study_of(module):
    """The study of :data:`STUDIES` a module belongs to (its two shear modules: one study), or None."""
    s = next((s for s in STUDIES if module == s or module.startswith(s + ".")), None)
    return "femnet.nonlinear.shear" if s == "femnet.nonlinear.shear_store" else s


def test_no_study_imports_another(graph):
    _, edges = graph
    found = {(study_of(a), study_of(b)) for a, b, _, _ in edges
             if study_of(a) and study_of(b) and study_of(a) != study_of(b)}
    assert found <= STUDY_EDGES_LEFT, sorted(found - STUDY_EDGES_LEFT)
    assert found == STUDY_EDGES_LEFT, f"stale STUDY_EDGES_LEFT entries: {sorted(STUDY_EDGES_LEFT - found)}"


def code_strings(path):
    """``(line, text)`` of the string constants of a module that are no docstring."""
    tree = ast.parse(path.read_text(), str(path))
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
            and n.body and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_the_runs_layer_names_no_study(graph):
    """:mod:`femnet.runs` imports no study and no string of its code names one: each
    study gives the runner its per-network function and its store."""
    mods, edges = graph
    assert any(m.startswith("femnet.runs.") for m in mods)
    assert not [(a, b) for a, b, _, _ in edges if a.startswith("femnet.runs") and study_of(b)]
    words = re.compile(r"\b(disc|greens?|bulk|active|shear|nonlinear|ensemble store)\b", re.I)
    bad = [f"{m}:{line}: {text!r}" for m, p in mods.items() if m.startswith("femnet.runs")
           for line, text in code_strings(p) if words.search(text)]
    assert not bad, "\n".join(bad)


#: calls that write a file (by their name), allowed in ``femnet.io`` only
WRITE_CALLS = {"savez", "savez_compressed", "tofile", "to_csv", "write_text", "write_bytes",
               "atomic_open", "savefig", "np.save", "os.replace", "os.rename", "meshio.write"}
#: modules outside ``femnet.io`` that let a drawing library write a picture into
#: :func:`femnet.io.atomic.atomic_path` (PNG and the like are no data format)
PICTURES = {"femnet.plot.figure", "femnet.plot.view"}


def writes(path):
    """``(line, what)`` of every call in a module that writes a file: :data:`WRITE_CALLS`,
    ``open`` or ``h5py.File`` with a writing mode."""
    out = []
    for n in ast.walk(ast.parse(path.read_text(), str(path))):
        if not isinstance(n, ast.Call):
            continue
        name = n.func.attr if isinstance(n.func, ast.Attribute) else getattr(n.func, "id", "")
        owner = getattr(getattr(n.func, "value", None), "id", "")
        modes = [a.value for a in n.args[1:2] + [k.value for k in n.keywords if k.arg == "mode"]
                 if isinstance(a, ast.Constant) and isinstance(a.value, str)]
        if name in ("open", "File") and any(set(m) & set("wax+") for m in modes):
            out.append((n.lineno, f"{name}({modes[0]!r})"))
        elif name in WRITE_CALLS or f"{owner}.{name}" in WRITE_CALLS:
            out.append((n.lineno, f"{owner}.{name}" if owner else name))
    return out


def test_files_are_written_in_io_only(graph):
    """Every writer is in :mod:`femnet.io` (atomic); studies fill the HDF5 file
    :func:`femnet.io.hdf5.atomic_h5` gives them, the command line prints."""
    mods, _ = graph
    found = {m: w for m, p in mods.items() if not m.startswith("femnet.io")
             for w in [writes(p)] if w}
    pictures = {m for m in found if m in PICTURES and all(what.endswith("savefig") for _, what in found[m])}
    bad = [f"{m}:{line}: {what}" for m, w in found.items() if m not in pictures for line, what in w]
    assert not bad, "\n".join(bad)
    assert any(writes(p) for m, p in mods.items() if m.startswith("femnet.io.")), "the check finds io's writers"


def test_one_call_of_the_solver_factory_outside_solvers(graph):
    """:func:`femnet.solvers.base.make_solver` is called once outside ``femnet.solvers``:
    by :mod:`femnet.frame.factorized`, which every pipeline factors through.  The
    nonlinear engine's own calls (Newton, arc length, stability, the error estimate)
    are the part of issue 31's item 1 left for after issue 32 (which edits them)."""
    mods, _ = graph
    calls = [(m, n.lineno) for m, p in mods.items() if not m.startswith("femnet.solvers")
             for n in ast.walk(ast.parse(p.read_text())) if isinstance(n, ast.Call)
             and (getattr(n.func, "id", None) or getattr(n.func, "attr", None)) == "make_solver"]
    outside = [c for c in calls if not c[0].startswith("femnet.nonlinear")]
    assert [m for m, _ in outside] == ["femnet.frame.factorized"], outside


def test_the_write_check_sees_writers(tmp_path):
    src = tmp_path / "m.py"
    src.write_text('import numpy as np, os\nnp.savez("a", x=1)\nopen("b", "wb")\nopen("c")\n'
                   'os.replace("a", "b")\n"x".replace("a", "b")\nh5py.File("d", mode="a")\n')
    assert writes(src) == [(2, "np.savez"), (3, "open('wb')"), (5, "os.replace"), (7, "File('a')")]
