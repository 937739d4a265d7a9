"""Install a package the way pip does, without pip: its files and a ``*.dist-info`` folder with
``METADATA`` and ``entry_points.txt`` in a site folder (what :mod:`importlib.metadata` reads)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path

from tests.conftest import REPO

EXAMPLE_PLUGIN_SOURCE = Path(__file__).resolve().parent / "longvil_example_plugin"

#: every kind of plug-in the example package provides: entry-point group → name → target
EXAMPLE_ENTRY_POINTS: dict[str, dict[str, str]] = {
    "longvil.methods": {"example-method": "longvil_example_plugin.method:ExampleMethod"},
    "longvil.backends": {
        "example-backend": "longvil_example_plugin.backend:ROLES",
        "example-hook": "longvil_example_plugin.backend:register",
    },
    "longvil.vlm_providers": {"example-vlm": "longvil_example_plugin.vlm:make"},
    "longvil.hand_trackers": {"example-tracker": "longvil_example_plugin.hands:DarkestBlobTracker"},
    "longvil.outline_providers": {
        "example-outlines": "longvil_example_plugin.outlines:BoxOutlines"
    },
    "longvil.robots": {"example-robot": "longvil_example_plugin.robot:open_robot"},
    "longvil.metrics": {"LINES": "longvil_example_plugin.metric:SCORER"},
}


def _dist_dir_name(name: str, version: str) -> str:
    return f"{re.sub(r'[-_.]+', '_', name)}-{version}.dist-info"


def write_distribution(
    site: Path,
    name: str,
    entry_points: Mapping[str, Mapping[str, str]],
    version: str = "0.1",
) -> Path:
    """The ``NAME-VERSION.dist-info`` folder of distribution ``name`` in ``site``."""
    info = site / _dist_dir_name(name, version)
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n"
        "Summary: an example longvil plug-in (tests)\n",
        encoding="utf-8",
    )
    lines = []
    for group, eps in entry_points.items():
        lines.append(f"[{group}]")
        lines += [f"{ep} = {target}" for ep, target in eps.items()]
        lines.append("")
    (info / "entry_points.txt").write_text("\n".join(lines), encoding="utf-8")
    (info / "INSTALLER").write_text("longvil-tests\n", encoding="utf-8")
    return info


def install_example_plugin(
    site: Path, entry_points: Mapping[str, Mapping[str, str]] | None = None
) -> Path:
    """``longvil_example_plugin`` (tests/plugins/) installed into ``site`` with its entry points
    (all kinds by default)."""
    shutil.copytree(
        EXAMPLE_PLUGIN_SOURCE,
        site / "longvil_example_plugin",
        ignore=shutil.ignore_patterns("__pycache__"),
        dirs_exist_ok=True,
    )
    write_distribution(
        site,
        "longvil-example-plugin",
        EXAMPLE_ENTRY_POINTS if entry_points is None else entry_points,
    )
    return site


def run_longvil(
    site: Path,
    *args: str | Path,
    cwd: Path | None = None,
    timeout: float = 300,
    block: str = "",
) -> subprocess.CompletedProcess[str]:
    """``python -m longvil ARGS`` in a fresh interpreter with ``site`` on its ``PYTHONPATH``;
    ``block``: packages made unimportable there (``tests/no_extras``), e.g. ``"pybullet"``."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("LONGVIL_")}
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(REPO)])
    if block:
        env["PYTHONPATH"] = os.pathsep.join([str(REPO / "tests" / "no_extras"), env["PYTHONPATH"]])
        env["LONGVIL_BLOCK_IMPORTS"] = block
    env["LONGVIL_CACHE_DIR"] = str(site.parent / "cache")
    return subprocess.run(
        [sys.executable, "-m", "longvil", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd or site.parent,
        env=env,
        timeout=timeout,
    )
