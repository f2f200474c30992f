"""The README and the guides say what the code does: their ```python examples run as written (```py blocks are
sketches with placeholders), the layout, the faults table and the equation index name what exists."""

import re

import pytest

from stewart.core.paths import PROJECT_ROOT

README = PROJECT_ROOT / "README.md"
DOCS = sorted((PROJECT_ROOT / "docs").glob("*.md"))
PAGES = [README, *DOCS]
EXAMPLES = [
    pytest.param(code, id=f"{page.name}-{k}")
    for page in PAGES
    for k, code in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.DOTALL))
]


def test_the_readme_is_short_and_its_example_checks_what_it_shows():
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)
    assert any("from stewart" in block and "assert " in block for block in blocks)


@pytest.mark.parametrize("code", EXAMPLES)
def test_every_python_example_runs(code):
    exec(compile(code, "<example>", "exec"), {})


def test_the_layout_names_every_subpackage_once_and_nothing_else():
    layout = re.search(r"## Layout\n(.*?)(?:\n## |\Z)", README.read_text(), flags=re.DOTALL).group(1)
    listed = re.findall(r"^- `stewart/(\w+)/`", layout, flags=re.MULTILINE)
    present = sorted(p.name for p in (PROJECT_ROOT / "stewart").iterdir() if (p / "__init__.py").exists())
    assert sorted(listed) == present
    assert len(listed) == len(set(listed))


def test_every_test_the_faults_table_names_exists():
    faults = (PROJECT_ROOT / "docs" / "faults.md").read_text()
    named = re.findall(r"`(tests/[\w/]+\.py)(?:::(test_\w+))?`", faults)
    assert len(named) > 10
    for path, function in named:
        assert (PROJECT_ROOT / path).is_file(), f"the faults table names {path}, which does not exist"
        if function:
            assert f"def {function}(" in (PROJECT_ROOT / path).read_text(), f"no test {path}::{function}"


def test_every_place_the_equation_index_names_exists_and_defines_what_it_names():
    spec = (PROJECT_ROOT / "docs" / "spec.md").read_text()
    index = spec[spec.index("## Equation index") :]
    places = re.findall(r"`((?:stewart|conf|sweeps)/[\w/.-]*)`((?::\s*`[\w.]+`(?:,\s*`[\w.]+`)*)?)", index)
    assert len(places) > 20
    for path, names in places:
        target = PROJECT_ROOT / path
        assert target.exists(), f"docs/spec.md's equation index names {path}, which does not exist"
        source = target.read_text() if target.is_file() else ""
        for name in re.findall(r"`([\w.]+)`", names):
            leaf = name.split(".")[-1]
            assert re.search(rf"(def|class) {leaf}\b|^{leaf} = |^    {leaf}: ", source, re.M), f"{path} has no {name}"
