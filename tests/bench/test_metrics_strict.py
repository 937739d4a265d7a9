"""Strict-mode acceptance: what must score 1/1/1, what is invalid, and that nothing runs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from longvil.bench.dataset import validate_task
from longvil.bench.metrics import reference_of, score_strict_blocks
from longvil.cli import main
from tests.conftest import FIXTURES, SAMPLE_ID, write_json

GT_CODE = [
    "green_cuboid_pos=getpos('green cuboid')",
    "moveto(green_cuboid_pos)",
    "pick()",
    "blue_hexagonalprism_front=getpos('blue hexagonalprism','front')",
    "moveto(blue_hexagonalprism_front)",
    "place()",
    "purple_triangularprism_pos=getpos('purple triangularprism')",
    "moveto(purple_triangularprism_pos)",
    "pick()",
    "blue_hexagonalprism_left=getpos('blue hexagonalprism','left')",
    "moveto(blue_hexagonalprism_left)",
    "place()",
    "red_cylinder_pos=getpos('red cylinder')",
    "moveto(red_cylinder_pos)",
    "pick()",
    "blue_hexagonalprism_top=getpos('blue hexagonalprism','top')",
    "moveto(blue_hexagonalprism_top)",
    "place()",
]


def score(task: dict[str, Any], blocks: list[str]) -> tuple[float, float, float, str, str]:
    t = validate_task(task)
    out = score_strict_blocks(t, blocks, reference_of(t))
    return out.EMA, out.SMS, out.FSA, out.status, out.detail


def test_ground_truth_scores_one(sample_task: dict[str, Any]) -> None:
    assert score(sample_task, sample_task["code"])[:4] == (1, 1, 1, "ok")


@pytest.mark.parametrize(
    "blocks",
    [
        pytest.param(
            [
                "\n".join(
                    line.replace("green_cuboid_pos", "g").replace("blue_hexagonalprism_top", "t")
                    for line in GT_CODE
                )
            ],
            id="other-variable-names",
        ),
        pytest.param(
            [line.replace("=", " = ").replace("','", "', '") for line in GT_CODE], id="spacing"
        ),
        pytest.param([line.replace("'", '"') for line in GT_CODE], id="double-quotes"),
        pytest.param(
            ["# the plan\n" + "\n".join(f"{line}  # step" for line in GT_CODE)], id="comments"
        ),
        pytest.param(
            ["\n".join(GT_CODE[i : i + 6]) for i in range(0, 18, 6)], id="one-block-per-action"
        ),
        pytest.param(["```python\n" + "\n".join(GT_CODE) + "\n```"], id="markdown-fence"),
        pytest.param(
            [
                "moveto(getpos('green cuboid'))\npick()\nmoveto(getpos('blue hexagonalprism','front'))\nplace()\n"
                + "\n".join(GT_CODE[6:])
            ],
            id="inline-getpos",
        ),
    ],
)
def test_equivalent_programs_score_one(sample_task: dict[str, Any], blocks: list[str]) -> None:
    assert score(sample_task, blocks)[:4] == (1, 1, 1, "ok")


def cleanup_task(**extra: Any) -> dict[str, Any]:
    task = {
        "id": "level1_0_tabletopcleanup_1",
        "object_list": ["drawer", "tomato", "banana", "white bowl", "blue box"],
        "level": "1",
        "class": "tabletopcleanup",
        "positions": {
            "drawer": {"x": -0.05, "y": -0.30, "z": 0.03},
            "tomato": {"x": -0.26, "y": -0.62, "z": 0.03},
            "banana": {"x": 0.09, "y": -0.23, "z": 0.03},
            "white bowl": {"x": 0.25, "y": -0.55, "z": 0.03},
            "blue box": {"x": -0.25, "y": -0.40, "z": 0.03},
        },
        "pre_action_sequences": None,
        "code": [
            "tomato_pos=getpos('tomato')", "moveto(tomato_pos)", "pick()",
            "white_bowl_into=getpos('white bowl','into')", "moveto(white_bowl_into)", "place()",
            "open()",
            "banana_pos=getpos('banana')", "moveto(banana_pos)", "pick()",
            "drawer_into=getpos('drawer','into')", "moveto(drawer_into)", "place()",
            "close()",
        ],
    }  # fmt: skip
    task.update(extra)
    return task


def test_into_bowl_and_box_is_valid() -> None:
    task = cleanup_task()
    assert score(task, task["code"])[:4] == (1, 1, 1, "ok")
    box = [
        c.replace("white bowl", "blue box").replace("white_bowl", "blue_box") for c in task["code"]
    ]
    ema, _sms, fsa, status, detail = score(task, box)
    assert status == "ok" and ema == 0 and fsa == 0 and "tomato" in detail


def test_into_closed_drawer_is_invalid_with_reason() -> None:
    task = cleanup_task()
    no_open = [c for c in task["code"] if c != "open()"]
    ema, sms, fsa, status, detail = score(task, no_open)
    assert (ema, fsa, status) == (0, 0, "invalid")
    assert "closed" in detail and "drawer" in detail
    assert sms == pytest.approx(2 / 6)  # pick tomato, place into bowl; then open() was expected


def test_drawer_open_at_start_when_pre_actions_given() -> None:
    task = cleanup_task(pre_action_sequences=["open()"])
    code = [c for c in task["code"] if c != "open()"]
    task["code"] = code
    assert score(task, code)[:4] == (1, 1, 1, "ok")


@pytest.mark.parametrize(
    "bad",
    [
        "fly_to_moon()",
        "__import__('os').system('touch /tmp/longvil-pwned')",
        "open('/etc/passwd')",
        "import os",
        "x = 1",
        "print('hi')",
        "moveto(undefined_var)",
        "lambda: 0",
    ],
)
def test_anything_else_is_invalid(sample_task: dict[str, Any], bad: str) -> None:
    blocks = ["\n".join(GT_CODE[:6]), bad, "\n".join(GT_CODE[6:])]
    ema, sms, fsa, status, detail = score(sample_task, blocks)
    assert (ema, fsa, status) == (0, 0, "invalid")
    assert detail.startswith("line 7:")
    assert sms == pytest.approx(2 / 6)


def test_empty_prediction_scores_zero(sample_task: dict[str, Any]) -> None:
    ema, sms, fsa, _status, _ = score(sample_task, [])
    assert (ema, sms, fsa) == (0, 0, 0)


@pytest.mark.parametrize("n_lines, share", [(6, 2 / 6), (12, 4 / 6), (15, 5 / 6), (3, 1 / 6)])
def test_truncated_prediction_sms_is_its_share(
    sample_task: dict[str, Any], n_lines: int, share: float
) -> None:
    ema, sms, fsa, status, _ = score(sample_task, ["\n".join(GT_CODE[:n_lines])])
    assert status == "ok" and ema == 0 and fsa == 0
    assert sms == pytest.approx(share)


def test_recorded_gpt4o_strict_values(sample_task: dict[str, Any]) -> None:
    pred = json.loads((FIXTURES / "recorded_gpt4o_Result.json").read_text())
    ema, sms, fsa, status, detail = score(sample_task, pred["code"])
    assert (ema, fsa, status) == (0, 0, "ok")
    assert sms == pytest.approx(5 / 6)
    assert "red cylinder" in detail


def test_nothing_runs_and_eval_exits_zero(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    marker = tmp_path / "pwned"
    data = tmp_path / "data"
    write_json(data / "level2" / SAMPLE_ID / f"{SAMPLE_ID}.json", sample_task)
    evil = [
        f"__import__('os').system('touch {marker}')",
        f"open('{marker}', 'w').write('x')",
        f"exec(\"open('{marker}','w')\")",
    ]
    for i, code in enumerate(evil):
        pred = tmp_path / f"pred{i}"
        write_json(pred / f"{SAMPLE_ID}_clean" / "Result.json", {"code": [code]})
        for mode in ("strict", "official"):
            out = tmp_path / f"s{i}{mode}.json"
            assert (
                main(
                    [
                        "eval",
                        "--data",
                        str(data),
                        "--pred",
                        str(pred),
                        "--mode",
                        mode,
                        "--json",
                        str(out),
                    ]
                )
                == 0
            )
            row = json.loads(out.read_text())["samples"][0]
            if mode == "strict":
                assert row["status"] == "invalid"
    assert not marker.exists()


def test_no_sample_is_dropped(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    data = tmp_path / "data"
    ids = []
    for k in range(4):
        t = dict(sample_task, id=f"level2_{k}_blockmanipulation_5", clean=f"./c{k}.mp4")
        t.pop("complex")
        write_json(data / "level2" / t["id"] / f"{t['id']}.json", t)
        (data / "level2" / t["id"] / f"c{k}.mp4").write_bytes(b"")
        ids.append(t["id"])
    pred = tmp_path / "pred"
    write_json(pred / f"{ids[0]}_clean" / "Result.json", {"code": sample_task["code"]})
    write_json(pred / f"{ids[1]}_clean" / "Result.json", {"code": ["pick()"]})
    (pred / f"{ids[2]}_clean").mkdir(parents=True)
    (pred / f"{ids[2]}_clean" / "Result.json").write_text("{not json")
    out = tmp_path / "s.json"
    assert main(["eval", "--data", str(data), "--pred", str(pred), "--json", str(out)]) == 0
    rep = json.loads(out.read_text())
    statuses = {r["id"]: r["status"] for r in rep["samples"]}
    assert statuses == {ids[0]: "ok", ids[1]: "invalid", ids[2]: "invalid", ids[3]: "missing"}
    assert rep["summary"]["overall"] == {"EMA": 0.25, "FSA": 0.25, "SMS": 0.25, "n": 4}
