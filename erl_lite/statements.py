"""Prose that takes its outcomes from the computation.

A chapter never types a measured outcome. Numbers and verdict words reach the prose with MyST-NB's
``glue`` (:func:`glue`, then ``{glue:md}`key``` in a Markdown cell: a key no cell glued is a warning,
and ``jupyter-book build -W`` fails on it). A qualitative outcome ("every seed reaches the far end") is
either written by the cell from the numbers, or, where the chapter's text depends on it, stated with
:func:`state`, which displays the sentence only when its check holds and otherwise raises
:class:`StatementError`: the cell fails, and so does the build (``allow_errors: false``;
``tests/test_statements.py`` builds a book with a deliberately wrong sentence and sees it fail).
"""
from __future__ import annotations


class StatementError(AssertionError):
    """A sentence of the book states an outcome that its computed numbers contradict."""


def state(sentence: str, holds: bool, numbers: str = ""):
    """Display ``sentence`` (Markdown) if ``holds``, the check of its outcome on the computed numbers;
    raise :class:`StatementError` naming the sentence and ``numbers`` if it does not hold."""
    from IPython.display import Markdown

    if not bool(holds):
        raise StatementError(f"the book says {sentence!r}, but its numbers do not"
                             + (f": {numbers}" if numbers else ""))
    return Markdown(sentence)


def glue(name: str, value, fmt: str = "{}") -> str:
    """Glue ``fmt.format(value)`` as Markdown under ``name``, for ``{glue:md}`name``` in the chapter's
    Markdown (not displayed where the cell is); returns the text."""
    from IPython.display import Markdown
    from myst_nb import glue as _glue

    text = fmt.format(value)
    _glue(name, Markdown(text), display=False)
    return text
