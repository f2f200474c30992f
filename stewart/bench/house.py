"""The shape of the code (``stewart-benchmark house``): modules and their lines, the import graph's layers and
circles, and the longest function. Read from the source with :mod:`ast`; nothing is imported or run."""

from __future__ import annotations

import ast
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from stewart.bench.table import Row
from stewart.core.paths import PROJECT_ROOT

# The subpackages from the ground up: a module may import from its own subpackage or from one of lower rank.
# data and tracking are peers, as are reporting and bench: neither of a pair imports the other.
RANK = {
    "core": 0,
    "data": 1,
    "tracking": 1,
    "model": 2,
    "config": 3,
    "solvers": 4,
    "deploy": 5,
    "training": 6,
    "study": 7,
    "reporting": 8,
    "bench": 8,
    "commands": 9,
}
MAX_LINES = 450  # the house's limit on one module: one near it is split where its ideas part, never trimmed to fit
MAX_FUNCTION_LINES = 60  # and on one function
MAX_PARAMETERS = 12  # a function's parameters, self and cls aside: more, and they become a named structure
MAX_FMT_SKIPS = 10  # `# fmt: skip` markers in the package, each for a table that reads better aligned
# Top-level modules that exist only so that old pickles find their class (each says which).
LEGACY_ALIASES = ("stewart.registry",)


@dataclass(frozen=True)
class House:
    """The package's modules under `root` (a folder holding ``stewart/``), read as text."""

    root: Path = PROJECT_ROOT

    @cached_property
    def modules(self) -> dict[str, Path]:
        """Dotted module name -> file, ``stewart.core.kinematics`` say (packages by their ``__init__``)."""
        found = {}
        for path in sorted((self.root / "stewart").rglob("*.py")):
            parts = path.relative_to(self.root).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
        return found

    @cached_property
    def lines(self) -> dict[str, int]:
        """Lines of each module."""
        return {name: len(path.read_text().splitlines()) for name, path in self.modules.items()}

    @cached_property
    def imports(self) -> dict[str, set[str]]:
        """Each module -> the project modules it imports, at any depth of its code (deferred imports too)."""
        graph: dict[str, set[str]] = {}
        for name, path in self.modules.items():
            targets: set[str] = set()
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("stewart"):
                    for alias in node.names:
                        child = f"{node.module}.{alias.name}"
                        targets.add(child if child in self.modules else node.module)
                elif isinstance(node, ast.Import):
                    targets |= {a.name for a in node.names if a.name.startswith("stewart")}
            graph[name] = {t for t in targets if t in self.modules and t != name}
        return graph

    def layer(self, module: str) -> str:
        """The subpackage a module lives in (``core`` for ``stewart.core._jit.fk``), or "" for ``stewart``."""
        parts = module.split(".")
        return parts[1] if len(parts) > 1 and module not in LEGACY_ALIASES else ""

    def upward(self) -> list[tuple[str, str]]:
        """(importer, imported) pairs that break the layering: into a higher or peer subpackage (of RANK's)."""
        bad = []
        for module, targets in self.imports.items():
            here = self.layer(module)
            for target in targets:
                there = self.layer(target)
                if here in RANK and there in RANK and there != here and RANK[there] >= RANK[here]:
                    bad.append((module, target))
        return sorted(bad)

    def circles(self) -> list[list[str]]:
        """Strongly connected sets of more than one module (Tarjan's algorithm), each sorted."""
        index: dict[str, int] = {}
        low: dict[str, int] = {}
        stack: list[str] = []
        found: list[list[str]] = []

        def visit(v: str) -> None:
            index[v] = low[v] = len(index)
            stack.append(v)
            for w in self.imports[v]:
                if w not in index:
                    visit(w)
                    low[v] = min(low[v], low[w])
                elif w in stack:
                    low[v] = min(low[v], index[w])
            if low[v] == index[v]:
                group = []
                while (w := stack.pop()) != v:
                    group.append(w)
                group.append(v)
                if len(group) > 1:
                    found.append(sorted(group))

        for v in self.modules:
            if v not in index:
                visit(v)
        return found

    def floors(self) -> int:
        """The longest chain of imports, in modules (the import graph's layers); 0 with a circle."""
        if self.circles():
            return 0
        depth: dict[str, int] = {}

        def height(v: str) -> int:
            if v not in depth:
                depth[v] = 1 + max((height(w) for w in self.imports[v]), default=0)
            return depth[v]

        return max(height(v) for v in self.modules)

    @cached_property
    def functions(self) -> dict[str, tuple[int, int]]:
        """Every function and method, ``module:name``, with its lines and its parameters (self and cls aside)."""
        found = {}
        for name, path in self.modules.items():
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    arguments = node.args
                    named = [*arguments.posonlyargs, *arguments.args, *arguments.kwonlyargs]
                    count = len(named) + (arguments.vararg is not None) + (arguments.kwarg is not None)
                    count -= bool(named) and named[0].arg in ("self", "cls")
                    found[f"{name}:{node.name}:{node.lineno}"] = (node.end_lineno - node.lineno + 1, count)
        return found

    def longest_function(self) -> tuple[str, int]:
        """The longest function or method, ``module:name``, and its lines."""
        name, (size, _) = max(self.functions.items(), key=lambda item: item[1][0])
        return name.rsplit(":", 1)[0], size

    def fmt_skips(self) -> int:
        """The ``# fmt: skip`` markers in the package."""
        return sum(path.read_text().count("# fmt: skip") for path in self.modules.values())


def house_rows(root: Path = PROJECT_ROOT) -> list[Row]:
    """The shape of the package under `root` as benchmark rows."""
    house = House(root)
    sizes = np.array(list(house.lines.values()))
    longest, length = house.longest_function()
    widest = max(count for _, count in house.functions.values())
    biggest = max(house.lines, key=house.lines.__getitem__)
    return [
        Row("modules", "files", len(sizes), "stewart/**/*.py", "one job each"),
        Row("lines per module, median", "lines", float(np.median(sizes)), f"mean {sizes.mean():.0f}", ""),
        Row("lines of the longest module", "lines", float(sizes.max()), biggest, f"≤ {MAX_LINES}"),
        Row("import layers", "modules", house.floors(), "the longest chain of imports", ""),
        Row("import circles", "circles", len(house.circles()), "", "0"),
        Row("imports into a higher or peer subpackage", "imports", len(house.upward()), "", "0"),
        Row("longest function", "lines", length, longest, f"≤ {MAX_FUNCTION_LINES}"),
        Row(
            "most parameters of a function",
            "parameters",
            widest,
            "self and cls aside",
            f"≤ {MAX_PARAMETERS}",
        ),
    ]
