"""G_code and R_code.

G_code — GenerateCode: the deterministic compiler (default) or one model call for all steps (the
compiler stands in when the budget refuses the call or the answer is unusable).  R_code (preset
D) — the static checker (always), the model's CodeVerify when configured, then **one**
CorrectCode call for every failing block with its exact errors; a correction that still fails
the static check, or one the budget does not allow, is replaced by the compiled block.  Without
code reflection a block that names an object outside the list is blanked: an invented object
never reaches the program.
"""

from __future__ import annotations

from longvil.agent.records import PlanDocument
from longvil.agent.run_context import RunContext
from longvil.agent.tools import CodeFix, CodeItem, CodeResult, CodeVerifyResult, Evidence, Scene
from longvil.domain import PlanStep
from longvil.errors import ModelReplyError
from longvil.program.check import IssueKind, check_blocks
from longvil.program.compile import compile_steps


def generate_and_check(
    ctx: RunContext, scene: Scene, steps: list[PlanStep], plan_doc: PlanDocument
) -> list[str]:
    """G_code then R_code: the program's blocks, one per step (``plan_doc.code_issues`` gets
    what is left unresolved)."""
    cfg = ctx.config
    budget = ctx.budget
    if not steps:
        return []
    numbers = list(range(1, len(steps) + 1))
    gen_backend = cfg.role_backend("GenerateCode")
    writer = ctx.role("GenerateCode", gen_backend)
    got = budget.call(
        "GenerateCode", ctx.paid("GenerateCode", gen_backend), lambda: writer.generate(scene, steps)
    )
    if isinstance(got, ModelReplyError):
        ctx.trace.add("G_code", "GenerateCode", gen_backend, steps=numbers, error=str(got))
    gen: CodeResult
    if isinstance(got, CodeResult):
        gen = got
    else:  # refused by the budget, or no usable answer: the compiler writes it
        gen_backend = "compiler"
        gen = ctx.role("GenerateCode", gen_backend).generate(scene, steps)
        budget.spend(gen.evidence)
    blocks = [gen.blocks.get(n, "") for n in numbers]
    ctx.trace.add(
        "G_code",
        "GenerateCode",
        gen_backend,
        gen.evidence,
        numbers,
        f"{len(gen.blocks)} block(s)",
    )

    conformance = cfg.reflection.code_verify == "static" or not cfg.preset.code_reflection
    expected = [s.atomic() for s in steps]
    report = check_blocks(blocks, scene.objects, expected if conformance else None)
    issues = {b.index + 1: [str(i) for i in b.issues] for b in report.blocks if b.issues}
    ctx.trace.add(
        "R_code",
        "CodeVerify",
        "static",
        Evidence(summary=report.summary(), data={"issues": {str(k): v for k, v in issues.items()}}),
        numbers,
        "ok" if report.ok else f"{len(issues)} failing block(s)",
    )

    if not cfg.preset.code_reflection:
        for b in report.blocks:
            if any(i.kind is IssueKind.OBJECT for i in b.issues):
                blocks[b.index] = ""
                ctx.trace.add(
                    "R_code",
                    "CodeVerify",
                    "static",
                    Evidence(summary="blanked: names an object outside the list"),
                    [b.index + 1],
                    "blanked",
                    [f"block {b.index + 1}: blanked (unknown object)"],
                )
        plan_doc.code_issues = report.summary().split("; ") if not report.ok else []
        return blocks

    failing: dict[int, list[str]] = {n: list(v) for n, v in issues.items()}
    reviewed: CodeVerifyResult | ModelReplyError | None = None
    if cfg.reflection.code_verify == "vlm":
        ok_numbers = [n for n in numbers if n not in failing]
        if ok_numbers:  # room for the review and a correction after it
            items = [CodeItem(n, steps[n - 1], blocks[n - 1]) for n in ok_numbers]
            reviewer = ctx.role("CodeVerify")
            reviewed = budget.call(
                "CodeVerify", ctx.paid("CodeVerify"), lambda: reviewer.verify(scene, items), room=2
            )
        if reviewed is not None:
            res = (
                CodeVerifyResult({}, Evidence(summary=f"no usable answer: {reviewed}"))
                if isinstance(reviewed, ModelReplyError)
                else reviewed
            )
            wrong = [n for n, j in res.verdicts.items() if j.ok is False]
            for n in wrong:
                failing[n] = [
                    f"block {n}: {res.verdicts[n].reason or 'the reviewer found it wrong'}"
                ]
            ctx.trace.add(
                "R_code",
                "CodeVerify",
                cfg.role_backend("CodeVerify"),
                res.evidence,
                ok_numbers,
                "ok" if not wrong else f"wrong: {wrong}",
            )
        elif ok_numbers:
            # no room for the model's review and a correction: the exact static
            # conformance check stands in for it
            conformance = True
            strict = check_blocks(blocks, scene.objects, expected)
            for b in strict.blocks:
                if b.issues and (b.index + 1) not in failing:
                    failing[b.index + 1] = [str(i) for i in b.issues]
            ctx.trace.add(
                "R_code",
                "CodeVerify",
                "static",
                Evidence(
                    summary="the model's review is skipped (call budget); " + strict.summary()
                ),
                ok_numbers,
                "ok" if strict.ok else f"{len(strict.failing())} failing block(s)",
            )
    if failing:
        blocks = _correct_code(ctx, scene, steps, blocks, failing, conformance)
    final = check_blocks(blocks, scene.objects, expected if conformance else None)
    plan_doc.code_issues = [str(i) for i in final.issues]
    return blocks


def _correct_code(
    ctx: RunContext,
    scene: Scene,
    steps: list[PlanStep],
    blocks: list[str],
    failing: dict[int, list[str]],
    conformance: bool,
) -> list[str]:
    """One CorrectCode call for every failing block; a correction that still fails the static
    check (or one the budget does not allow) is replaced by the block compiled from the plan."""
    cfg = ctx.config
    budget = ctx.budget
    blocks = list(blocks)
    fixes = [CodeFix(n, steps[n - 1], blocks[n - 1], tuple(failing[n])) for n in sorted(failing)]
    backend = cfg.role_backend("CorrectCode")
    corrector = ctx.role("CorrectCode", backend)
    paid = ctx.paid("CorrectCode", backend)
    got = budget.call("CorrectCode", paid, lambda: corrector.correct(scene, fixes))
    if got is None:  # refused by the budget: the compiler corrects
        backend = "compiler"
        compiler = ctx.role("CorrectCode", backend)
        got = budget.call("CorrectCode", False, lambda: compiler.correct(scene, fixes))
    if isinstance(got, ModelReplyError) or got is None:  # the compiler below stands in
        res = CodeResult({}, Evidence(summary=f"no usable answer: {got}"))
    else:
        res = got
    candidate = list(blocks)
    for n, code in res.blocks.items():
        candidate[n - 1] = code
    expected = [s.atomic() for s in steps]
    check = check_blocks(candidate, scene.objects, expected if conformance else None)
    still = {b.index + 1 for b in check.blocks if b.issues} & set(failing)
    changed = []
    for f in fixes:
        if f.number in res.blocks and f.number not in still and res.blocks[f.number] != f.block:
            changed.append(f"block {f.number}: corrected ({'; '.join(f.errors)[:200]})")
    ctx.trace.add(
        "R_code",
        "CorrectCode",
        backend,
        res.evidence,
        [f.number for f in fixes],
        "fixed" if not still else f"still failing: {sorted(still)}",
        changed,
    )
    blocks = [candidate[i] if (i + 1) not in still else blocks[i] for i in range(len(blocks))]
    if still:
        compiled = compile_steps([steps[n - 1].atomic() for n in sorted(still)])
        for n, code in zip(sorted(still), compiled, strict=True):
            blocks[n - 1] = code
        ctx.trace.add(
            "R_code",
            "CorrectCode",
            "compiler",
            Evidence(
                summary="the correction did not pass the static check; compiled from the plan"
            ),
            sorted(still),
            "recompiled",
            [f"block {n}: recompiled from the plan" for n in sorted(still)],
        )
    return blocks
