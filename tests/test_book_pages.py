"""What every chapter page must do, read from the notebooks."""
import json
from pathlib import Path


def test_every_exercise_solution_hides_its_output_with_its_code():
    # a solution follows the exercise cell whose markdown says so; Jupyter Book's hide-cell folds both
    book = Path(__file__).resolve().parents[1] / "book"
    for path in sorted(book.glob("*.ipynb")):
        cells = json.loads(path.read_text())["cells"]
        for i, cell in enumerate(cells):
            text = "".join(cell["source"])
            if cell["cell_type"] == "markdown" and "the solution follows it" in text:
                solution = cells[i + 2]
                assert solution["cell_type"] == "code", (path.name, i)
                assert "hide-cell" in solution.get("metadata", {}).get("tags", []), (path.name, i + 2)
