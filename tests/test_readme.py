"""The README's ```python examples run as written (```py blocks are sketches with placeholders)."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.DOTALL)


def test_readme_has_python_examples():
    assert BLOCKS


@pytest.mark.parametrize("code", BLOCKS)
def test_readme_example_runs(code):
    exec(compile(code, str(README), "exec"), {})


LAYOUT = re.search(r"## Layout\n\n(.*?)\n\n", README.read_text(), flags=re.DOTALL).group(1)
LISTED = [
    path for cell in re.findall(r"^\| (.*?) \|", LAYOUT, flags=re.MULTILINE) for path in re.findall(r"`([^`]+)`", cell)
]


def test_the_layout_table_matches_the_tree():
    root = README.parent
    for path in LISTED:
        assert list(root.glob(path.rstrip("/"))), f"the layout table lists {path}, which is not in the tree"
    modules = {p.relative_to(root).as_posix() for p in (root / "stewart").glob("*.py") if p.name != "__init__.py"}
    covered = {m for m in modules for path in LISTED if Path(m).match(path)}
    assert modules == covered, f"modules missing from the layout table: {sorted(modules - covered)}"


FAULTS = re.search(r"## Faults\n(.*?)\n## ", README.read_text(), flags=re.DOTALL).group(1)


def test_every_test_the_faults_table_names_exists():
    named = re.findall(r"`(?:tests/)?(test_\w+\.py)(?:::(test_\w+))?`|`(test_\w+)`", FAULTS)
    sources = {p.name: p.read_text() for p in (README.parent / "tests").glob("test_*.py")}
    assert len(named) > 10
    for module, function, bare in named:
        if module:
            assert module in sources, f"the faults table names {module}, which does not exist"
        name = function or bare
        if name:
            assert any(f"def {name}(" in text for text in sources.values()), f"no test {name}"
