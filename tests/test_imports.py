"""The package's imports run one way: no module of cohfipy imports, directly or through others, a
module that imports it back (lazy imports inside functions included: they are circles too, held
apart only by when they run)."""
import ast
import os
from collections import defaultdict

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def import_graph(package_dir):
    """module -> the cohfipy modules it imports (relative imports, anywhere in the file)."""
    edges = defaultdict(set)
    top = os.path.dirname(package_dir)
    for folder, _, files in os.walk(package_dir):
        for name in files:
            if not name.endswith(".py"):
                continue
            path = os.path.join(folder, name)
            module = os.path.relpath(path, top)[:-3].replace(os.sep, ".")
            package = module[: -len(".__init__")] if name == "__init__.py" else module.rsplit(".", 1)[0]
            module = package if name == "__init__.py" else module
            edges[module]
            for node in ast.walk(ast.parse(open(path).read())):
                if isinstance(node, ast.ImportFrom) and node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    targets = [".".join(base + [a.name]) for a in node.names] if node.module is None else \
                        [".".join(base + [node.module])]
                    edges[module].update(targets)

    def known(target):   # "pkg.mod.attr" -> the module that defines it
        while target not in edges and "." in target:
            target = target.rsplit(".", 1)[0]
        return target

    return {m: {known(t) for t in ts} - {m} for m, ts in edges.items()}


def cycles(graph):
    """Every strongly connected set of more than one module (Tarjan's algorithm)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = set()
            while True:
                w = stack.pop()
                on.discard(w)
                group.add(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(sorted(group))

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_cohfipy_has_no_import_circle():
    graph = import_graph(os.path.join(ROOT, "cohfipy"))
    assert "cohfipy.fields.coupling" in graph and "cohfipy.params" in graph["cohfipy.model"]
    assert cycles(graph) == []
