"""The deterministic code-side roles: the compiler (GenerateCode, CorrectCode) and the static
checker (CodeVerify)."""

from __future__ import annotations

from collections.abc import Sequence

from longvil.agent.roles import (
    CodeFix,
    CodeItem,
    CodeJudgement,
    CodeResult,
    CodeVerifyResult,
    Evidence,
    Scene,
)
from longvil.domain import PlanStep
from longvil.program.check import check_blocks
from longvil.program.compile import compile_steps


class CompilerCode:
    """GenerateCode and CorrectCode by the deterministic compiler (published variable naming)."""

    def generate(self, scene: Scene, steps: Sequence[PlanStep]) -> CodeResult:
        blocks = compile_steps([s.atomic() for s in steps])
        return CodeResult(
            {i + 1: b for i, b in enumerate(blocks)},
            Evidence(summary=f"compiled {len(blocks)} block(s)"),
        )

    def correct(self, scene: Scene, fixes: Sequence[CodeFix]) -> CodeResult:
        blocks = compile_steps([f.step.atomic() for f in fixes])
        return CodeResult(
            {f.number: b for f, b in zip(fixes, blocks, strict=True)},
            Evidence(summary=f"recompiled block(s) {', '.join(str(f.number) for f in fixes)}"),
        )


class StaticCodeVerify:
    """CodeVerify by :func:`longvil.program.check.check_blocks` (language, names, order, drawer,
    strict-world simulation, conformance to the plan step)."""

    def verify(self, scene: Scene, items: Sequence[CodeItem]) -> CodeVerifyResult:
        report = check_blocks(
            [i.block for i in items], scene.objects, [i.step.atomic() for i in items]
        )
        verdicts = {}
        for it, bc in zip(items, report.blocks, strict=False):
            verdicts[it.number] = CodeJudgement(
                it.number, bc.ok, "; ".join(i.message for i in bc.issues)
            )
        return CodeVerifyResult(verdicts, Evidence(summary=report.summary()))
