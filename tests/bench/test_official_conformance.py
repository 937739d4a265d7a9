"""Official mode agrees with every case the upstream evaluator scored (through the real CLI)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from longvil.cli import main
from longvil.world.official import UpstreamUndefined, score_official
from tests.conftest import FIXTURES, write_json

CASES: list[dict[str, Any]] = [
    json.loads(line)
    for line in (FIXTURES / "official_metric_vectors.jsonl").read_text().splitlines()
    if line.strip()
]


def expected_status(case: dict[str, Any]) -> str:
    official = case["official"]
    return "undefined_upstream" if official.get("error") or official.get("hang") else "ok"


def build_trees(root: Path, cases: list[dict[str, Any]]) -> tuple[Path, Path, dict[str, Any]]:
    """One ground-truth task per case (ids made unique), one prediction folder per case."""
    data, pred = root / "data", root / "pred"
    by_id: dict[str, Any] = {}
    for case in cases:
        gt = dict(case["gt"])
        gt["id"] = f"{gt['id']}__case{case['case']}"
        level = str(gt.get("level", "1"))
        write_json(data / f"level{level}" / gt["id"] / f"{gt['id']}.json", gt)
        write_json(pred / f"{gt['id']}_clean" / "Result.json", case["pred"])
        by_id[gt["id"]] = case
    return data, pred, by_id


def test_cases_cover_every_outcome() -> None:
    assert len(CASES) >= 80
    assert {expected_status(c) for c in CASES} == {"ok", "undefined_upstream"}


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c['case']}-{c['perturbation']}")
def test_engine_matches_upstream(case: dict[str, Any]) -> None:
    official = case["official"]
    if expected_status(case) == "undefined_upstream":
        with pytest.raises(UpstreamUndefined):
            score_official(case["gt"], case["pred"])
    else:
        s = score_official(case["gt"], case["pred"])
        assert (official["EMA"], official["SMS"], official["FSA"]) == (s.EMA, s.SMS, s.FSA)


def test_cli_official_mode_matches_every_case(tmp_path: Path) -> None:
    data, pred, by_id = build_trees(tmp_path, CASES)
    out = tmp_path / "scores.json"
    assert (
        main(
            [
                "eval",
                "--data",
                str(data),
                "--pred",
                str(pred),
                "--mode",
                "official",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    report = json.loads(out.read_text())
    assert report["mode"] == "official"
    assert len(report["samples"]) == len(CASES)
    ok = []
    for row in report["samples"]:
        case = by_id[row["id"]]
        assert row["status"] == expected_status(case), (row, case["official"])
        if row["status"] == "ok":
            want = case["official"]
            assert (row["EMA"], row["SMS"], row["FSA"]) == (want["EMA"], want["SMS"], want["FSA"])
            ok.append(row)
    # Averages leave undefined_upstream out, as upstream does, and round to 3 places.
    overall = report["summary"]["overall"]
    assert overall["n"] == len(ok)
    assert overall["SMS"] == round(sum(r["SMS"] for r in ok) / len(ok), 3)
    assert report["counts"]["undefined_upstream"] == len(CASES) - len(ok)


def test_cyclic_stack_terminates_and_is_reported() -> None:
    """Upstream loops forever here (a stack a→b→a); this engine stops and says so."""
    gt = {
        "object_list": ["a block", "b block", "c block"],
        "positions": {
            "a block": {"x": 0.05, "y": -0.45},
            "b block": {"x": 0.05, "y": -0.55},
            "c block": {"x": 0.25, "y": -0.35},
        },
        "pre_action_sequences": None,
        "code": [
            "b_pos=getpos('b block')", "moveto(b_pos)", "pick()",
            "a_top=getpos('a block','top')", "moveto(a_top)", "place()",
            "a_pos=getpos('a block')", "moveto(a_pos)", "pick()",
            "b_right=getpos('b block','right')", "moveto(b_right)", "place()",
            "c_pos=getpos('c block')", "moveto(c_pos)", "pick()",
            "b_right=getpos('b block','right')", "moveto(b_right)", "place()",
        ],
    }  # fmt: skip
    with pytest.raises(UpstreamUndefined) as info:
        score_official(gt, {"code": gt["code"]})
    assert info.value.hang
