"""Reading the shape of a package: its circles, its upward imports, its layers and its longest function."""

from pathlib import Path

from stewart.bench.house import House, house_rows


def tree(root: Path, files: dict[str, str]) -> House:
    for name, text in files.items():
        path = root / "stewart" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return House(root)


def test_a_circle_and_an_upward_import_are_found(tmp_path):
    house = tree(
        tmp_path,
        {
            "__init__.py": "",
            "core/__init__.py": "",
            "core/a.py": "from stewart.core.b import x\n",
            "core/b.py": "def f():\n    from stewart.core import a\n",
            "model/__init__.py": "",
            "model/m.py": "import stewart.core.a\n",
            "data/d.py": "from stewart.model.m import y\n",
        },
    )
    assert house.circles() == [["stewart.core.a", "stewart.core.b"]]
    assert house.upward() == [("stewart.data.d", "stewart.model.m")]
    assert house.floors() == 0  # undefined with a circle


def test_layers_count_the_longest_chain_and_the_longest_function_is_named(tmp_path):
    house = tree(
        tmp_path,
        {
            "core/a.py": "def short():\n    return 1\n",
            "core/b.py": "from stewart.core.a import short\n\n\ndef long():\n    x = 1\n    y = 2\n    return x + y\n",
            "data/c.py": "from stewart.core.b import long\n",
        },
    )
    assert house.floors() == 3
    assert house.longest_function() == ("stewart.core.b:long", 4)
    rows = {row.measurement: row.value for row in house_rows(tmp_path)}
    assert rows["modules"] == 3
    assert rows["import circles"] == 0
