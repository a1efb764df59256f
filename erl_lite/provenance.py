"""Where a stored result came from: the commit of the code that made it and the machine it ran on.

Written beside every result the command line stores under ``results/`` (``provenance.json``, a run's
``config.json``), so a chapter that reads a stored result can say when, where and with which code it
was made (:func:`erl_lite.scoreboard.stored_source`).
"""
from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path


def git_commit() -> tuple[str | None, bool]:
    """(``git rev-parse HEAD`` of the package's repository or None, whether the package has uncommitted changes)."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=here).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", str(here)], capture_output=True,
                               text=True, check=True, cwd=here).stdout.strip() != ""
        return head, dirty
    except (OSError, subprocess.CalledProcessError):
        return None, False


def machine() -> dict:
    """The machine a result was made on: platform, processor, cores, Python version."""
    return dict(platform=platform.platform(), processor=platform.machine(), cores=os.cpu_count(),
                python=platform.python_version())
