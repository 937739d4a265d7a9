"""``longvil bench download`` and ``--data hf://`` against a stand-in Hub on 127.0.0.1.

The stand-in (tests/bench/hub_standin.py) answers the calls huggingface_hub makes as the Hub does;
every command runs as a real subprocess with ``HF_ENDPOINT`` pointing at it and its own
``HF_HOME``.  No test reaches the real Hub.
"""

from __future__ import annotations

import io
import json
import os
import random
import socket
import subprocess
import sys
import tarfile
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.bench.hub_standin import StandInHub, StandInRepo, running_hub
from tests.conftest import FIXTURES, SAMPLE_ID, SAMPLE_JSON, SAMPLE_VIDEO

pytest.importorskip("huggingface_hub")

#: each test starts several ``longvil`` processes (seconds each on a shared machine)
slow = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
TOKEN = "hf_standinSECRETtoken1234567890"
BIG = 11 * 1024 * 1024  # over huggingface_hub's 10 MiB write chunk, so a cut leaves bytes behind


def _sample() -> dict[str, Any]:
    path = SAMPLE_JSON if SAMPLE_JSON.is_file() else FIXTURES / f"{SAMPLE_ID}.json"
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data


def _task(level: int, n: int) -> tuple[str, bytes]:
    """A LongVILBench-shaped task of ``level`` (the real sample, cut or repeated to fit)."""
    base = _sample()
    actions = {1: 2, 2: 6, 3: 10}[level]
    seq = (base["action_sequences"] * 2)[:actions]
    tid = f"level{level}_{actions}_blockmanipulation_{n}"
    task = dict(base, id=tid, level=str(level), action_sequences=seq, task_horizon=actions)
    task["clean"], task["complex"] = f"./{tid}_clean.mp4", f"./{tid}_complex.mp4"
    return tid, json.dumps(task, indent=2).encode()


def _video(seed: int, size: int = 4096) -> bytes:
    return b"\x00\x00\x00\x18ftypmp42" + random.Random(seed).randbytes(size)


def tree_files(big: bool = False) -> dict[str, bytes]:
    files: dict[str, bytes] = {"README.md": b"# LongVILBench\n", ".gitattributes": b"*.mp4 lfs\n"}
    for i, level in enumerate((1, 2, 3)):
        tid, data = _task(level, i)
        files[f"level{level}/{tid}/{tid}.json"] = data
        files[f"level{level}/{tid}/{tid}_clean.mp4"] = _video(i)
        size = BIG if big and level == 3 else 4096
        files[f"level{level}/{tid}/{tid}_complex.mp4"] = _video(i + 10, size)
    return files


def archive_files() -> dict[str, bytes]:
    """The same tasks as archives: a zip for level 1 (members under a prefix folder), a tar.gz
    for levels 2 and 3, and a member that tries to climb out of the output."""
    tree = tree_files()
    zbuf = io.BytesIO()
    with zipfile.ZipFile(zbuf, "w") as z:
        for name, data in tree.items():
            if name.startswith("level1/"):
                z.writestr(f"LongVILBench/{name}", data)
        z.writestr("../../escaped/level1_2_x_9/level1_2_x_9.json", b"{}")
    tbuf = io.BytesIO()
    with tarfile.open(fileobj=tbuf, mode="w:gz") as t:
        for name, data in tree.items():
            if name.startswith(("level2/", "level3/")):
                info = tarfile.TarInfo(name)
                info.size = len(data)
                t.addfile(info, io.BytesIO(data))
    return {
        "README.md": b"archives\n",
        "level1.zip": zbuf.getvalue(),
        "rest.tar.gz": tbuf.getvalue(),
    }


@pytest.fixture
def hub() -> Iterator[StandInHub]:
    with running_hub() as h:
        yield h


def _env(hub_url: str, home: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("HF_", "HUGGINGFACE"))}
    env.update(
        HF_ENDPOINT=hub_url,
        HF_HOME=str(home / "hf"),
        HF_TOKEN=TOKEN,
        HF_HUB_DISABLE_TELEMETRY="1",
        HF_HUB_DISABLE_PROGRESS_BARS="1",
        HF_HUB_ETAG_TIMEOUT="5",
        HF_HUB_DOWNLOAD_TIMEOUT="5",
        LONGVIL_CACHE_DIR=str(home / "longvil-cache"),
        PYTHONPATH=str(REPO / "src"),
    )
    env.update(extra)
    return env


def longvil(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "longvil.cli", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )


def one_error_line(proc: subprocess.CompletedProcess[str]) -> str:
    """The run failed with exit 2 and one ``longvil: error:`` line, no traceback."""
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("longvil: error:")]
    assert len(errors) == 1, proc.stderr
    return errors[0]


def _published(root: Path) -> dict[str, bytes]:
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != ".longvil-download.json"
    }


def _expected(files: dict[str, bytes]) -> dict[str, bytes]:
    return {k: v for k, v in files.items() if k.startswith("level")}


def _no_token_anywhere(*roots: Path) -> None:
    for root in roots:
        for p in root.rglob("*"):
            if p.is_file() and not p.is_symlink():
                assert TOKEN.encode() not in p.read_bytes(), p


@slow
def test_tree_download_publishes_the_layout_and_a_second_run_downloads_nothing(
    hub: StandInHub, tmp_path: Path
) -> None:
    files = tree_files()
    hub.repos["cq838/LongVILBench"] = StandInRepo(files)
    env = _env(hub.url, tmp_path)
    out = tmp_path / "LVB"
    first = longvil(["bench", "download", "--out", str(out), "--no-progress"], env)
    assert first.returncode == 0, first.stderr
    assert _published(out) == _expected(files)
    record = json.loads((out / ".longvil-download.json").read_text())
    assert record["commit"] == hub.repos["cq838/LongVILBench"].commit
    assert record["revision"] == "main" and record["tasks"] == 3 and record["files"] == 9
    assert all(r.authorization == f"Bearer {TOKEN}" for r in hub.log if "/api/" in r.path)
    fetched = len(hub.gets())
    assert fetched == 9  # README and .gitattributes are not task files: not fetched

    hub.log.clear()
    second = longvil(["bench", "download", "--out", str(out), "--no-progress"], env)
    assert second.returncode == 0, second.stderr
    assert "0 placed" in second.stdout
    assert [r for r in hub.log if "/resolve/" in r.path or "/lfs/" in r.path] == []
    assert _published(out) == _expected(files)
    # the published files are the Hub cache's bytes (hard links), not second copies
    blob = out / "level1" / "level1_2_blockmanipulation_0" / "level1_2_blockmanipulation_0.json"
    assert blob.stat().st_nlink >= 2
    # a published file that no longer holds the Hub's bytes (same size) is put right
    blob.unlink()
    blob.write_bytes(files[blob.relative_to(out).as_posix()].replace(b"cuboid", b"CUBOID"))
    third = longvil(["bench", "download", "--out", str(out), "--no-progress"], env)
    assert third.returncode == 0 and "1 placed" in third.stdout, third.stderr
    assert _published(out) == _expected(files)
    _no_token_anywhere(out, tmp_path / "hf")


@slow
def test_archives_are_extracted_into_the_published_layout(hub: StandInHub, tmp_path: Path) -> None:
    hub.repos["cq838/LongVILBench"] = StandInRepo(archive_files())
    env = _env(hub.url, tmp_path)
    out = tmp_path / "work" / "LVB"
    proc = longvil(["bench", "download", "--out", str(out), "--no-progress"], env)
    assert proc.returncode == 0, proc.stderr
    assert _published(out) == _expected(tree_files())
    assert not (tmp_path / "work" / "escaped").exists() and not (tmp_path / "escaped").exists()
    assert json.loads((out / ".longvil-download.json").read_text())["layout"] == "archive"
    again = longvil(["bench", "download", "--out", str(out), "--no-progress"], env)
    assert again.returncode == 0 and "0 placed" in again.stdout, again.stderr


@slow
def test_levels_condition_and_annotations_only_fetch_only_what_is_asked(
    hub: StandInHub, tmp_path: Path
) -> None:
    files = tree_files()
    hub.repos["cq838/LongVILBench"] = StandInRepo(files)
    env = _env(hub.url, tmp_path)
    out = tmp_path / "L1clean"
    proc = longvil(
        ["bench", "download", "--out", str(out), "--levels", "1", "--condition", "clean"], env
    )
    assert proc.returncode == 0, proc.stderr
    assert sorted(_published(out)) == sorted(
        k for k in _expected(files) if k.startswith("level1/") and not k.endswith("_complex.mp4")
    )
    hub.log.clear()
    ann = tmp_path / "ann"
    proc = longvil(["bench", "download", "--out", str(ann), "--annotations-only"], env)
    assert proc.returncode == 0, proc.stderr
    assert all(k.endswith(".json") for k in _published(ann)) and len(_published(ann)) == 3
    assert not [r for r in hub.gets() if r.path.endswith(".mp4") or "/lfs/" in r.path]
    check = longvil(["bench", "check", str(ann), "--no-progress"], env)
    # annotations only: the counts are held against 150 tasks and no videos, none looked for
    assert "tasks: 3, the published benchmark has 150" in check.stdout
    assert "videos: 0, the published" not in check.stdout and "missing" not in check.stdout
    check = longvil(["bench", "check", str(out), "--no-progress"], env)
    # level 1, clean only: 50 tasks and 50 clean videos expected, the complex one not looked for
    # (the stand-in's videos are random bytes, so the one clean video is undecodable)
    assert "tasks: 1, the published benchmark has 50" in check.stdout
    assert "clean videos: 0, the published benchmark has 50" in check.stdout
    assert "undecodable" in check.stdout and "_complex.mp4" not in check.stdout


@slow
def test_an_interrupted_download_resumes_where_it_stopped(hub: StandInHub, tmp_path: Path) -> None:
    files = tree_files(big=True)
    hub.repos["cq838/LongVILBench"] = StandInRepo(files)
    big = next(k for k, v in files.items() if len(v) > BIG)
    hub.cut_after[big] = BIG - 512 * 1024  # the network drops half a MiB before the end
    env = _env(hub.url, tmp_path)
    out = tmp_path / "LVB"
    first = longvil(["bench", "download", "--out", str(out), "--no-progress"], env)
    line = one_error_line(first)
    assert "run the command again" in line and TOKEN not in first.stderr
    assert not (out / big).exists()
    partial = list((tmp_path / "hf").rglob("*.incomplete"))
    assert len(partial) == 1
    kept = partial[0].stat().st_size
    assert kept >= 10 * 1024 * 1024

    hub.log.clear()
    second = longvil(["bench", "download", "--out", str(out), "--no-progress"], env)
    assert second.returncode == 0, second.stderr
    ranged = [r for r in hub.gets() if r.range]
    assert len(ranged) == 1 and ranged[0].range == f"bytes={kept}-"
    # the files that had arrived are not fetched again
    assert len(hub.gets()) == 1
    assert _published(out) == _expected(files)


@slow
def test_a_wrong_revision_is_one_clear_error(hub: StandInHub, tmp_path: Path) -> None:
    hub.repos["cq838/LongVILBench"] = StandInRepo(tree_files(), branches={"v1.0": "f" * 40})
    env = _env(hub.url, tmp_path)
    line = one_error_line(
        longvil(["bench", "download", "--revision", "v9", "--out", str(tmp_path / "o")], env)
    )
    assert "no revision 'v9'" in line
    ok = longvil(["bench", "download", "--revision", "v1.0", "--out", str(tmp_path / "v1")], env)
    assert ok.returncode == 0, ok.stderr
    assert (
        json.loads((tmp_path / "v1" / ".longvil-download.json").read_text())["commit"] == "f" * 40
    )


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@slow
def test_an_unreachable_endpoint_is_one_clear_error(tmp_path: Path) -> None:
    env = _env(f"http://127.0.0.1:{_closed_port()}", tmp_path)
    line = one_error_line(longvil(["bench", "download", "--out", str(tmp_path / "o")], env))
    assert "cannot reach http://127.0.0.1:" in line and "not in the Hub cache" in line
    assert not (tmp_path / "o").exists()
    offline = dict(env, HF_HUB_OFFLINE="1")
    line = one_error_line(longvil(["bench", "download", "--out", str(tmp_path / "o")], offline))
    assert "HF_HUB_OFFLINE is set and cq838/LongVILBench@main is not in the Hub cache" in line


@slow
def test_missing_gated_and_unknown_layout_repositories(hub: StandInHub, tmp_path: Path) -> None:
    env = _env(hub.url, tmp_path)
    line = one_error_line(longvil(["bench", "download", "--repo", "nobody/Nothing"], env))
    assert "nobody/Nothing: no such dataset" in line

    hub.repos["cq838/LongVILBench"] = StandInRepo(tree_files(), gated_token=TOKEN)
    no_token = {k: v for k, v in env.items() if k != "HF_TOKEN"}
    line = one_error_line(longvil(["bench", "download", "--out", str(tmp_path / "g")], no_token))
    assert "is gated" in line and "HF_TOKEN" in line
    wrong = dict(env, HF_TOKEN="hf_wrong")
    line = one_error_line(longvil(["bench", "download", "--out", str(tmp_path / "g")], wrong))
    assert "is gated" in line and "hf_wrong" not in line
    ok = longvil(["bench", "download", "--out", str(tmp_path / "g"), "--no-progress"], env)
    assert ok.returncode == 0, ok.stderr
    _no_token_anywhere(tmp_path)

    hub.repos["someone/Parquet"] = StandInRepo(
        {"README.md": b"x", "data/train-00000-of-00001.parquet": b"PAR1"}
    )
    line = one_error_line(longvil(["bench", "download", "--repo", "someone/Parquet"], env))
    assert "unknown layout" in line and "data/train-00000-of-00001.parquet" in line


def test_without_the_hub_extra_one_line_names_it(tmp_path: Path) -> None:
    code = (
        "import sys; sys.modules['huggingface_hub'] = None\n"
        "from longvil.cli import main\n"
        f"sys.exit(main(['bench', 'download', '--out', {str(tmp_path / 'o')!r}]))"
    )
    env = _env("http://127.0.0.1:9", tmp_path)
    proc = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
    )
    line = one_error_line(proc)
    assert "pip install 'longvil[hub]'" in line


@slow
@pytest.mark.skipif(not SAMPLE_VIDEO.is_file(), reason="../shared sample video absent")
def test_data_hf_uri_is_fetched_on_first_use_and_served_from_the_cache_after(
    hub: StandInHub, tmp_path: Path
) -> None:
    task = dict(json.loads(SAMPLE_JSON.read_bytes()), complex=None)  # its complex video is absent
    sample = json.dumps(task).encode()
    files = {
        f"level2/{SAMPLE_ID}/{SAMPLE_ID}.json": sample,
        f"level2/{SAMPLE_ID}/{SAMPLE_ID}_clean.mp4": SAMPLE_VIDEO.read_bytes(),
    }
    hub.repos["cq838/LongVILBench"] = StandInRepo(files)
    pred = tmp_path / "pred" / f"{SAMPLE_ID}_clean"
    pred.mkdir(parents=True)
    (pred / "Result.json").write_text(json.dumps({"action_sequences": [], "code": task["code"]}))
    env = _env(hub.url, tmp_path)
    args = ["eval", "--data", "hf://cq838/LongVILBench", "--pred", str(tmp_path / "pred")]
    args += ["--condition", "clean", "--json", str(tmp_path / "s.json")]
    proc = longvil(args, env)
    assert proc.returncode == 0, proc.stderr
    scores = json.loads((tmp_path / "s.json").read_text())
    assert scores["summary"]["overall"]["EMA"] == 1.0
    root = tmp_path / "longvil-cache" / "datasets" / "cq838--LongVILBench" / "main"
    assert (root / "level2" / SAMPLE_ID / f"{SAMPLE_ID}_clean.mp4").is_file()

    # the Hub goes away: the cached snapshot serves the next run
    hub.log.clear()
    offline = _env(f"http://127.0.0.1:{_closed_port()}", tmp_path)
    again = longvil(args, offline)
    assert again.returncode == 0, again.stderr
    assert "using the cached snapshot" in again.stderr
    check = longvil(["bench", "check", "hf://cq838/LongVILBench", "--subset"], offline)
    assert check.returncode == 0, check.stdout + check.stderr
