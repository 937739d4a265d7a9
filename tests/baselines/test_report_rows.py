"""LongVIL, SeeDo and GPT-4V side by side: one small ``bench run`` per method against a scripted
server over HTTP, then ``longvil report`` with one row per run folder, named from its run.json."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import pytest

from longvil.cli import main
from longvil.vlm.testing import ChatServer, RecordedRequest
from tests.agent.support import VIDEO, pick_place, plan_json, steps_header
from tests.baselines.support import SeeDoResponder, gpt4v_responder, read_json
from tests.conftest import write_json

pytestmark = pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")

GT = [
    pick_place("green cuboid", "front", "blue hexagonalprism", [43, 75]),
    pick_place("purple triangularprism", "left", "blue hexagonalprism", [138, 169]),
    pick_place("red cylinder", "top", "blue hexagonalprism", [225, 255]),
]


def make_data(root: Path, sample_task: dict[str, Any]) -> list[str]:
    """Two tasks (two ids, the shared sample's video), clean condition only."""
    ids = []
    for k in (6, 7):
        t = dict(sample_task, id=f"level2_{k}_blockmanipulation_5")
        t.pop("complex", None)
        t["clean"] = f"./{t['id']}_clean.mp4"
        folder = write_json(root / "level2" / t["id"] / f"{t['id']}.json", t).parent
        shutil.copy(VIDEO, folder / f"{t['id']}_clean.mp4")
        ids.append(t["id"])
    return ids


class EveryMethod:
    """Answers every role of the three methods (a fresh SeeDo chain per video)."""

    def __init__(self) -> None:
        self.seedo = SeeDoResponder()

    def __call__(self, req: RecordedRequest) -> str:
        role = req.role
        if role.startswith("gpt4v."):
            return gpt4v_responder(req)
        if role.startswith("seedo."):
            if role == "seedo.objects":
                self.seedo = SeeDoResponder()
            return self.seedo(req)
        if role == "GetPlan":
            return plan_json(GT)
        numbers = steps_header(req.steps)
        if role == "TemporalVerify":
            return json.dumps({"verdicts": [{"step": n, "answer": "yes"} for n in numbers]})
        out = []
        for n in numbers:
            acts = GT[n - 1].atomic()
            out.append({"step": n, "object": acts[0].obj, "reference": acts[1].obj,
                        "relation": str(acts[1].rel)})  # fmt: skip
        return json.dumps({"relations": out})


def first_cells(html: str, table: int = 0) -> list[str]:
    body = html.split("<table>")[table + 1].split("</table>")[0]
    return re.findall(r'<tr><td class="l">([^<]*)</td>', body)


def test_report_has_a_row_per_method(
    env: Path, tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "data"
    ids = make_data(data, sample_task)
    runs = {}
    with ChatServer(EveryMethod()) as server:
        for method in ("longvil", "seedo", "gpt4v"):
            pred = tmp_path / "runs" / f"pred_{method}"
            argv = [
                "bench", "run", "--data", str(data), "--out", str(pred), "--method", method,
                "--condition", "clean", "--no-progress", "--backend", "openai",
                "--base-url", server.url, "--backoff", "0.01",
            ]  # fmt: skip
            assert main(argv) == 0
            runs[method] = pred
        roles = server.roles()
    for method, pred in runs.items():
        for i in ids:
            assert (pred / f"{i}_clean" / "Result.json").is_file(), (method, i)
        record = read_json(pred / "run.json")
        assert record["config"]["method"] == method
        assert record["config"]["method_details"]["name"] == method
    seedo_details = read_json(runs["seedo"] / "run.json")["config"]["method_details"]
    assert "GroundingDINO" in seedo_details["visual_prompt"]
    gpt4v_details = read_json(runs["gpt4v"] / "run.json")["config"]["method_details"]
    assert gpt4v_details["sampling"]["task_planner"]["temperature"] == 2.0
    # SeeDo's and LongVIL's second video is answered from the cache; GPT-4V samples (T > 0)
    assert roles.count("seedo.relation") == 3 and roles.count("gpt4v.planner") == 2
    capsys.readouterr()

    out = tmp_path / "report.html"
    preds = [str(runs[m]) for m in ("longvil", "seedo", "gpt4v")]
    assert main(["report", *preds, "--data", str(data), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    html = out.read_text()
    assert first_cells(html) == ["longvil", "seedo", "gpt4v"]
    for name in ("longvil", "seedo", "gpt4v"):
        assert re.search(rf"^{name}\s+[–0-9]", printed, re.M), printed
    # the scores differ as the answers do: GPT-4V cannot say "in front of" or "left of"
    scores = read_json(runs["gpt4v"] / "scores.json")["summary"]["overall"]
    assert scores["EMA"] == 0.0
    assert read_json(runs["seedo"] / "scores.json")["summary"]["overall"]["EMA"] == 1.0
    # two folders of one method are told apart; --name still wins
    twin = tmp_path / "runs" / "pred_seedo_again"
    shutil.copytree(runs["seedo"], twin)
    assert main(["report", preds[1], str(twin), "--data", str(data), "--out", str(out)]) == 0
    assert first_cells(out.read_text()) == ["seedo (pred_seedo)", "seedo (pred_seedo_again)"]
    argv = ["report", preds[0], preds[2], "--name", "Ours", "--data", str(data), "--out", str(out)]
    assert main(argv) == 0
    assert first_cells(out.read_text()) == ["Ours", "gpt4v"]
