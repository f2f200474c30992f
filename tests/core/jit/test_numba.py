"""The compiled kernels' caches: numba checks only a cached kernel's own file, so the folder's caches are deleted
whenever any of its sources changes, and a kernel then runs the helper it inlines from another file as it is now."""

import subprocess
import sys
import textwrap

from stewart.core._jit.numba import purge_stale_caches


def test_the_caches_go_when_a_source_of_the_folder_changes_and_stay_while_none_does(tmp_path):
    (tmp_path / "a.py").write_text("A = 1\n")
    (tmp_path / "b.py").write_text("B = 1\n")
    caches = tmp_path / "__pycache__"
    caches.mkdir()
    for name in ("k.nbi", "k.1.nbc", "a.cpython-311.pyc"):
        (caches / name).write_text("")
    assert purge_stale_caches(tmp_path)  # no digest yet: nothing says what the caches came from
    assert sorted(p.name for p in caches.iterdir()) == ["a.cpython-311.pyc", "sources.sha256"]
    (caches / "k.nbi").write_text("")
    assert not purge_stale_caches(tmp_path)
    assert (caches / "k.nbi").exists()
    (tmp_path / "b.py").write_text("B = 2\n")
    assert purge_stale_caches(tmp_path)
    assert not (caches / "k.nbi").exists()


def test_a_cached_kernel_runs_the_helper_it_inlines_from_another_file_as_changed(tmp_path):
    package = tmp_path / "kernels"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "kernel.py").write_text(
        textwrap.dedent("""
            from pathlib import Path

            from stewart.core._jit.numba import kernel, purge_stale_caches

            purge_stale_caches(Path(__file__).parent)

            from kernels.helper import value


            @kernel
            def run():
                return value()
        """)
    )
    command = [sys.executable, "-c", "from kernels.kernel import run; print(run())"]
    for answer in (1, 2):
        helper = f"from stewart.core._jit.numba import inline\n\n\n@inline\ndef value():\n    return {answer}\n"
        (package / "helper.py").write_text(helper)
        ran = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=120, check=True)
        assert ran.stdout.strip() == str(answer)
        assert list((package / "__pycache__").glob("kernel.run-*.nbi"))  # it was cached, and read the second time
