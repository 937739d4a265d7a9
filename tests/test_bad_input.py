"""The crash table: each command with a bad input, run as ``python -m longvil.cli`` in a fresh
process, exits 2 (1 where the environment is at fault) with one line on stderr naming the
problem, no traceback, and writes nothing (its working folder is unchanged afterwards).

Rows needing an optional package blocked run with ``tests/no_extras`` on ``PYTHONPATH``: a
meta-path finder makes ``import cv2`` (or ``pybullet``, ``matplotlib``, ``openai``) fail exactly
as on a core install without the extra.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from tests.conftest import REPO, SAMPLE_DIR, SAMPLE_ID, SAMPLE_JSON, SAMPLE_VIDEO
from tests.sim.support import BLOCKS

NO_EXTRAS = REPO / "tests" / "no_extras"


@dataclass
class Row:
    """``argv`` (``{tmp}`` is the working folder, ``{video}``/``{sample}`` the real sample),
    the exit code, words stderr's one line must hold; ``block``: modules made unimportable;
    ``setup`` writes the inputs."""

    argv: list[str]
    code: int
    words: str
    block: str = ""
    setup: Callable[[Path], None] | None = None
    marks: list[pytest.MarkDecorator] = field(default_factory=list)


def _task(tmp: Path, name: str, data: object) -> None:
    (tmp / name).write_text(data if isinstance(data, str) else json.dumps(data), encoding="utf-8")


def _inputs(tmp: Path) -> None:
    """A valid task and program, a file where a folder is needed, a prediction folder."""
    _task(tmp, "task.json", BLOCKS)
    _task(tmp, "Result.json", {"code": BLOCKS["code"][:2]})
    (tmp / "a_file").write_text("not a folder\n", encoding="utf-8")
    pred = tmp / "pred" / f"{SAMPLE_ID}_clean"
    pred.mkdir(parents=True)
    _task(pred, "Result.json", {"code": ["x=getpos('green cuboid')\nmoveto(x)\npick()"]})


def _nan_task(tmp: Path) -> None:
    text = json.dumps(BLOCKS).replace('"x": 0.1,', '"x": NaN,', 1)
    assert "NaN" in text
    _task(tmp, "nan.json", text)


def _inf_task(tmp: Path) -> None:
    _task(tmp, "inf.json", json.dumps(BLOCKS).replace('"x": 0.1,', '"x": 1e400,', 1))


def _overlap_task(tmp: Path) -> None:
    data = json.loads(json.dumps(BLOCKS))
    data["positions"]["orange cube"] = dict(data["positions"]["red cylinder"])
    _task(tmp, "overlap.json", data)


def _newline_names(tmp: Path) -> None:
    evil = "red cylinder\nimport os; os.system('touch PWNED')"
    data = json.loads(json.dumps(BLOCKS))
    data["object_list"][0] = evil
    data["positions"][evil] = data["positions"].pop("red cylinder")
    _task(tmp, "evil.json", data)


def _deep_program(tmp: Path) -> None:
    _task(tmp, "deep.json", '{"code": ' + "[" * 1000 + "]" * 1000 + "}")


def _with(*setups: Callable[[Path], None]) -> Callable[[Path], None]:
    def run(tmp: Path) -> None:
        for s in setups:
            s(tmp)

    return run


EXECUTE = ["execute", "--task", "{tmp}/task.json", "--program", "{tmp}/Result.json"]
IMITATE = ["imitate", "{video}", "--objects", "green cuboid,red cylinder", "--out", "{tmp}/run"]
KEYFRAMES = ["keyframes", "{video}", "--out", "{tmp}/kf"]
SYNTH = ["synth", "--out", "{tmp}/synth", "--tasks", "1", "--seed", "1"]
EVAL = ["eval", "--data", "{sample}", "--pred", "{tmp}/pred"]
HUGE = "9" * 100_000

ROWS: dict[str, Row] = {
    # 12: numeric options at parse time, with upper bounds (every option: test_cli_options.py)
    "execute --fps 0": Row([*EXECUTE, "--fps", "0"], 2, "--fps"),
    "execute --fps -5": Row([*EXECUTE, "--fps=-5"], 2, "--fps"),
    "execute --fps nan": Row([*EXECUTE, "--fps", "nan"], 2, "--fps"),
    "execute --size 0x0": Row([*EXECUTE, "--size", "0x0"], 2, "--size"),
    "execute --size 100000x100000": Row([*EXECUTE, "--size", "100000x100000"], 2, "3840x2160"),
    "synth --size 100000x100000": Row([*SYNTH, "--size", "100000x100000"], 2, "--size"),
    "bench run --jobs 100000": Row(
        ["bench", "run", "--data", "{sample}", "--out", "{tmp}/p", "--jobs", "100000"], 2, "--jobs"
    ),
    # 20: a list with a negative frame is not a missing file; a huge integer is not an
    # interpreter setting
    "imitate --keyframes=-5,3": Row([*IMITATE, "--keyframes=-5,3"], 2, "frame numbers"),
    "imitate --keyframes 100000 digits": Row([*IMITATE, "--keyframes", HUGE], 2, "frame numbers"),
    "synth --seed 100000 digits": Row([*SYNTH[:5], "--seed", HUGE], 2, "--seed"),
    # 4: control characters in object names
    "imitate --objects with a newline": Row(
        [*IMITATE[:2], "--objects", "red cylinder\nimport os", *IMITATE[4:]], 2, "control character"
    ),
    "imitate --task with a newline in a name": Row(
        ["imitate", "{video}", "--task", "{tmp}/evil.json", "--out", "{tmp}/run"],
        2,
        "control character",
        setup=_newline_names,
    ),
    "execute --task with a newline in a name": Row(
        [*EXECUTE[:2], "{tmp}/evil.json", *EXECUTE[3:]],
        2,
        "control character",
        setup=_newline_names,
    ),
    # 14: non-finite numbers; 16: an impossible scene; 10: deep JSON
    "execute --task NaN position": Row(
        [*EXECUTE[:2], "{tmp}/nan.json", *EXECUTE[3:]], 2, "NaN", setup=_nan_task
    ),
    "execute --task 1e400 position": Row(
        [*EXECUTE[:2], "{tmp}/inf.json", *EXECUTE[3:]], 2, "out of range", setup=_inf_task
    ),
    "execute --task overlapping objects": Row(
        [*EXECUTE[:2], "{tmp}/overlap.json", *EXECUTE[3:]], 2, "impossible", setup=_overlap_task
    ),
    "execute --program nested 1000 deep": Row(
        [*EXECUTE[:4], "{tmp}/deep.json"], 2, "nested deeper", setup=_deep_program
    ),
    # 11: output locations that cannot be written, found before the work
    "imitate --out under a file": Row([*IMITATE[:5], "{tmp}/a_file/run"], 2, "not a folder"),
    "imitate --out is a file": Row([*IMITATE[:5], "{tmp}/a_file"], 2, "not a folder"),
    "eval --json under a file": Row([*EVAL, "--json", "{tmp}/a_file/s.json"], 2, "not a folder"),
    "eval --markdown is a folder": Row([*EVAL, "--markdown", "{tmp}/pred"], 2, "is a folder"),
    "report --out under a file": Row(
        ["report", "{tmp}/pred", "--data", "{sample}", "--out", "{tmp}/a_file/r.html"],
        2,
        "not a folder",
    ),
    "synth --out under a file": Row([*SYNTH[:2], "{tmp}/a_file/b", *SYNTH[3:]], 2, "not a folder"),
    "keyframes --out under a file": Row([*KEYFRAMES[:3], "{tmp}/a_file/kf"], 2, "not a folder"),
    "execute --json under a file": Row([*EXECUTE, "--json", "{tmp}/a_file/e.json"], 2, "folder"),
    "execute --video is a folder": Row([*EXECUTE, "--video", "{tmp}/pred"], 2, "is a folder"),
    # 13: a core install without the extras
    "imitate without cv2": Row(IMITATE, 2, "pip install 'longvil[video]'", block="cv2"),
    "imitate --model without openai": Row(
        [*IMITATE, "--model", "gpt-4o"], 2, "pip install 'longvil[vlm]'", block="openai"
    ),
    "keyframes without cv2": Row(KEYFRAMES, 2, "pip install 'longvil[video]'", block="cv2"),
    "execute without pybullet": Row(EXECUTE, 2, "pip install 'longvil[sim]'", block="pybullet"),
    "report without matplotlib": Row(
        ["report", "{tmp}/pred", "--data", "{sample}", "--out", "{tmp}/r.html"],
        2,
        "pip install 'longvil[video]'",
        block="matplotlib",
    ),
    "synth without pybullet": Row(SYNTH, 2, "longvil[sim,video]", block="pybullet"),
}


def run_cli(
    argv: list[str], tmp: Path, block: str = "", preexec_fn: Callable[[], None] | None = None
) -> subprocess.CompletedProcess[str]:
    subs = {"{tmp}": str(tmp), "{video}": str(SAMPLE_VIDEO), "{sample}": str(SAMPLE_DIR.parent)}
    args = []
    for a in argv:
        for k, v in subs.items():
            a = a.replace(k, v)
        args.append(a)
    env = {k: v for k, v in os.environ.items() if not k.startswith("LONGVIL_BLOCK")}
    env["LONGVIL_CACHE_DIR"] = str(tmp / ".cache")
    if block:
        env["PYTHONPATH"] = os.pathsep.join([str(NO_EXTRAS), env.get("PYTHONPATH", "")])
        env["LONGVIL_BLOCK_IMPORTS"] = block
    return subprocess.run(
        [sys.executable, "-m", "longvil.cli", *args],
        capture_output=True,
        text=True,
        cwd=tmp,
        env=env,
        timeout=120,
        preexec_fn=preexec_fn,
    )


def snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every path under ``root`` with its size and modification time."""
    out = {}
    for p in sorted(root.rglob("*")):
        st = p.lstat()
        out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns if p.is_file() else 0)
    return out


def assert_one_clear_line(proc: subprocess.CompletedProcess[str], code: int, words: str) -> None:
    err = proc.stderr
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip() and "WARNING" not in ln]
    assert proc.returncode == code, (proc.returncode, err)
    assert len(lines) == 1, err
    assert words in lines[0], lines[0]
    assert "set_int_max_str_digits" not in err
    assert len(lines[0]) < 400, lines[0][:400]


@pytest.mark.skipif(not SAMPLE_JSON.is_file(), reason="the real sample is absent")
@pytest.mark.parametrize("name", list(ROWS))
def test_bad_input_exits_cleanly_and_writes_nothing(tmp_path: Path, name: str) -> None:
    row = ROWS[name]
    _inputs(tmp_path)
    if row.setup is not None:
        row.setup(tmp_path)
    before = snapshot(tmp_path)
    proc = run_cli(row.argv, tmp_path, row.block)
    assert_one_clear_line(proc, row.code, row.words)
    after = {k: v for k, v in snapshot(tmp_path).items() if not k.startswith(".cache")}
    assert after == before, "the command wrote or changed files"


# --- a disk that fills up mid-run (issue J 11): one line, exit 1, what was there is kept ---


def _file_size_limit(limit: int) -> Callable[[], None]:
    """In the child: writes beyond ``limit`` bytes fail with EFBIG, as on a full disk."""

    def apply() -> None:
        import resource
        import signal

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def _eval_into(tmp: Path, folder: Path, preexec: Callable[[], None] | None = None) -> tuple[
    subprocess.CompletedProcess[str], Path
]:  # fmt: skip
    _inputs(tmp)
    target = folder / "scores.json"
    target.write_text('{"earlier": "run"}\n', encoding="utf-8")
    proc = run_cli(
        [*EVAL, "--json", str(target), "--markdown", str(folder / "t.md")], tmp, "", preexec
    )
    return proc, target


@pytest.mark.skipif(not SAMPLE_JSON.is_file(), reason="the real sample is absent")
def test_a_write_failing_mid_run_is_one_line_and_keeps_what_was_there(tmp_path: Path) -> None:
    proc, target = _eval_into(tmp_path, tmp_path, _file_size_limit(600))
    assert_one_clear_line(proc, 1, f"cannot write {target}: File too large")
    assert "EMA" in proc.stdout  # the scores were computed and printed before the write
    assert target.read_text(encoding="utf-8") == '{"earlier": "run"}\n'  # not truncated
    assert not [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.skipif(
    not SAMPLE_JSON.is_file() or os.geteuid() != 0, reason="needs root to mount a tmpfs"
)
def test_a_full_disk_is_one_line_exit_1(tmp_path: Path) -> None:
    full = tmp_path / "full"
    full.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(full)]).returncode:
        pytest.skip("mounting a tmpfs is not allowed here")
    try:
        target = full / "scores.json"
        target.write_text('{"earlier": "run"}\n', encoding="utf-8")
        with contextlib.suppress(OSError):
            (full / "ballast").write_bytes(b"x" * 65536)  # the rest of the disk
        _inputs(tmp_path)
        proc = run_cli([*EVAL, "--json", str(target)], tmp_path)
        assert_one_clear_line(proc, 1, "No space left on device")
        assert target.read_text(encoding="utf-8") == '{"earlier": "run"}\n'
        assert not [p.name for p in full.iterdir() if p.name.endswith(".tmp")]
    finally:
        subprocess.run(["umount", str(full)])
