"""The command-line options of the executor seam (``bench run`` and ``synth``)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

from longvil.bench.executors import DATA_MODES, EXECUTORS, Executor, ExecutorOptions, get_executor
from longvil.cli_types import float_in, int_in

if TYPE_CHECKING:
    from longvil.config import PipelineConfig

log = logging.getLogger(__name__)


def add_executor_options(p: Any) -> None:
    g = p.add_argument_group("where it runs (docs/scale.md)")
    g.add_argument(
        "--executor",
        default="local",
        metavar="local|ray",
        help="local: this machine, --jobs processes (default); ray: a Ray cluster "
        "(pip install 'longvil[ray]')",
    )
    g.add_argument(
        "--ray-address",
        metavar="ADDR",
        help="the Ray cluster to join (host:port, ray://host:port, or auto for the one this "
        "environment names); default: start or join a local instance",
    )
    g.add_argument(
        "--ray-cpus-per-task",
        type=float_in(0.0, 1024.0, open_low=True),
        default=1.0,
        metavar="N",
        help="CPUs Ray reserves for each video (1)",
    )
    g.add_argument(
        "--ray-gpus-per-task",
        type=float_in(0.0, 64.0),
        default=0.0,
        metavar="N",
        help="GPUs Ray reserves for each video, e.g. for a local VLM on a GPU node (0)",
    )
    g.add_argument(
        "--max-inflight",
        type=int_in(1, 100_000),
        metavar="N",
        help="videos in flight at once across the cluster, e.g. for a rate-limited API "
        "(default: twice the cluster's CPUs over --ray-cpus-per-task)",
    )
    g.add_argument(
        "--ray-data",
        choices=DATA_MODES,
        default="auto",
        help="how workers get a video: auto (its path where the worker sees the driver's "
        "file, else its bytes), path, or bytes",
    )


def executor_from_args(args: argparse.Namespace, cache_dir: Path | None = None) -> Executor:
    """The executor the options name (``--executor ray`` without the extra: a ConfigError)."""
    if args.executor not in EXECUTORS:
        raise EXECUTORS.unknown(args.executor)
    if args.executor != "local" and args.jobs != 1:
        log.warning("--jobs is for --executor local; %s sizes itself", args.executor)
    options = ExecutorOptions(
        jobs=args.jobs,
        ray_address=args.ray_address,
        cpus_per_task=args.ray_cpus_per_task,
        gpus_per_task=args.ray_gpus_per_task,
        max_inflight=args.max_inflight,
        data=args.ray_data,
        cache_dir=cache_dir,
    )
    return get_executor(args.executor, options)


def config_cache_dir(config: PipelineConfig) -> Path | None:
    """The driver's request cache folder that ``config`` uses (``None``: caching is off)."""
    if not config.vlm.cache:
        return None
    from longvil.vlm.cache import default_cache_dir

    return Path(config.vlm.cache_dir).expanduser() if config.vlm.cache_dir else default_cache_dir()
