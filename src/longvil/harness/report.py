"""A run's ``report.html``: the one function ``imitate``, ``--method`` runs and ``bench run``
all write it with (the page itself is :mod:`longvil.bench.run_report`)."""

from __future__ import annotations

from pathlib import Path

from longvil.bench.run_report import write_run_report
from longvil.errors import DatasetError
from longvil.tasks import TaskSample, load_task


def write_report(
    run_dir: Path,
    task: TaskSample | Path | None = None,
    *,
    title: str | None = None,
    location: Path | None = None,
) -> Path:
    """Write ``run_dir/report.html`` and return its path.

    Only once the method's outputs are written does the ground truth enter: ``task`` (a task,
    or a task file) adds the comparison with it.  A task file that is not a complete task (a
    sample reduced to its object list) shows no ground truth.  ``location`` is the folder the
    report's links are relative to when ``run_dir`` is a staging folder."""
    if isinstance(task, Path):
        try:
            task = load_task(task)
        except DatasetError:
            task = None
    return write_run_report(run_dir, task, title=title, location=location)
