"""The chapters' one table helper."""
from erl_lite.figures.style import markdown_table


def test_a_table_has_its_title_header_and_rows_and_escapes_what_markdown_would_read():
    text = markdown_table(["phi", "return"], [["V*", 0.5], ["a|b", 1]], title="U-maze, V*")
    assert text.splitlines() == ["**U-maze, V\\***", "", "| phi | return |", "|---|---|",
                                 "| V\\* | 0.5 |", "| a/b | 1 |"]
    assert markdown_table(["x"], []).splitlines() == ["| x |", "|---|"]
