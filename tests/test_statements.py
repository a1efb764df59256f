"""A stated outcome that its numbers contradict fails the book's build (`jupyter-book build -W`)."""
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from erl_lite.statements import StatementError, state


def test_state_shows_a_sentence_that_holds_and_refuses_one_that_does_not():
    assert state("every seed orders the maze", True).data == "every seed orders the maze"
    with pytest.raises(StatementError, match="every seed orders the maze.*ranks 0.99, 0.30"):
        state("every seed orders the maze", False, "ranks 0.99, 0.30")


def build(tmp_path: Path, check: str) -> subprocess.CompletedProcess:
    """A one-page book whose cell glues a count and states 'every seed orders the maze' with ``check``."""
    tmp_path.mkdir()
    (tmp_path / "_config.yml").write_text("title: t\nexecute:\n  execute_notebooks: force\n  allow_errors: false\n")
    (tmp_path / "_toc.yml").write_text("format: jb-book\nroot: page\n")
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(
        "from erl_lite.statements import glue, state\n"
        "ranks = [0.99, 0.30]\n"
        "glue('n_ok', sum(r >= 0.9 for r in ranks))\n"
        f"state('every seed orders the maze', {check}, f'ranks {{ranks}}')"),
        nbformat.v4.new_markdown_cell("# A page\n\n{glue:md}`n_ok` of 2 seeds order the maze.")]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, tmp_path / "page.ipynb")
    jb = shutil.which("jupyter-book", path=str(Path(sys.executable).parent)) or "jupyter-book"
    return subprocess.run([jb, "build", str(tmp_path), "-W"], capture_output=True, text=True, timeout=300)


def test_the_build_fails_on_a_deliberately_wrong_sentence_and_passes_with_a_true_one(tmp_path):
    wrong = build(tmp_path / "wrong", "all(r >= 0.9 for r in ranks)")
    assert wrong.returncode != 0
    assert "Executing notebook failed" in wrong.stdout + wrong.stderr
    right = build(tmp_path / "right", "any(r >= 0.9 for r in ranks)")
    assert right.returncode == 0, right.stdout[-2000:] + right.stderr[-2000:]
    html = (tmp_path / "right" / "_build" / "html" / "page.html").read_text()
    assert "1 of 2 seeds order the maze." in html  # the glued count, computed by the cell
