"""Building blocks for self-contained HTML reports: escaping, tables, inline images and videos."""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

STYLE = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:24px auto;max-width:1200px;
color:#1d2330;line-height:1.45;padding:0 16px}
h1{font-size:1.6em;margin-bottom:0.1em}h2{font-size:1.25em;margin-top:1.6em;border-bottom:1px solid #dde;
padding-bottom:4px}h3{font-size:1.05em}
.sub{color:#667;margin-top:0}
table{border-collapse:collapse;margin:10px 0;font-size:0.92em}
th,td{border:1px solid #d7dbe5;padding:4px 8px;text-align:center}
th{background:#f2f4f8}td.l,th.l{text-align:left}
tr.bad td{background:#fff3f1}tr.good td{background:#f1fbf3}
.best{font-weight:700}
code,pre{font-family:SFMono-Regular,Menlo,Consolas,monospace;font-size:0.88em}
pre{background:#f6f8fa;padding:10px;border-radius:6px;overflow-x:auto}
.tag{display:inline-block;border-radius:4px;padding:0 6px;font-size:0.85em;color:#fff}
.ok{background:#2e7d32}.no{background:#c62828}.unclear{background:#f9a825}.info{background:#546e7a}
img.wide{max-width:100%;border:1px solid #dde;border-radius:4px}
.muted{color:#778}.diff-del{background:#ffe0e0}.diff-add{background:#dcffe0}
.grid{display:flex;flex-wrap:wrap;gap:12px}
.legend{color:#556;font-size:0.9em}
.swatch{display:inline-block;width:1.1em;height:0.9em;border:2px solid;vertical-align:-0.1em}
.swatch.good{background:#f1fbf3;border-color:#6fb472}.swatch.bad{background:#fff3f1;border-color:#e0867a}
details{margin:8px 0}summary{cursor:pointer;color:#445}
"""


def esc(value: object) -> str:
    return html.escape(str(value), quote=True)


def page(title: str, body: str, subtitle: str = "") -> str:
    sub = f'<p class="sub">{esc(subtitle)}</p>' if subtitle else ""
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1"><title>{esc(title)}</title>'
        f"<style>{STYLE}</style></head><body><h1>{esc(title)}</h1>{sub}\n{body}\n</body></html>\n"
    )


def table(
    header: Sequence[str] | Sequence[Sequence[tuple[str, int]]],
    rows: Iterable[Sequence[object]],
    row_classes: Sequence[str] | None = None,
    left_cols: int = 1,
    raw: bool = False,
) -> str:
    """A table.  ``header`` is a list of names, or rows of (name, colspan) for grouped headers.
    Cells are escaped unless ``raw``."""
    out = ["<table>"]
    header_rows: list[Sequence[tuple[str, int]]]
    if header and isinstance(header[0], str):
        header_rows = [[(str(h), 1) for h in header]]
    else:
        header_rows = header  # type: ignore[assignment]
    for hrow in header_rows:
        cells = "".join(
            f'<th colspan="{span}">{esc(name)}</th>' if span > 1 else f"<th>{esc(name)}</th>"
            for name, span in hrow
        )
        out.append(f"<tr>{cells}</tr>")
    for i, row in enumerate(rows):
        cls = f' class="{row_classes[i]}"' if row_classes and row_classes[i] else ""
        cells = "".join(
            f'<td class="l">{c if raw else esc(c)}</td>'
            if j < left_cols
            else f"<td>{c if raw else esc(c)}</td>"
            for j, c in enumerate(row)
        )
        out.append(f"<tr{cls}>{cells}</tr>")
    out.append("</table>")
    return "\n".join(out)


def data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def img(data: bytes, alt: str, mime: str = "image/png", cls: str = "wide") -> str:
    return f'<img class="{cls}" alt="{esc(alt)}" src="{data_uri(data, mime)}">'


def img_file(path: Path, alt: str) -> str:
    mime = "image/jpeg" if path.suffix.lower() in (".jpg", ".jpeg") else "image/png"
    return img(path.read_bytes(), alt, mime)


def video_file(path: Path, max_bytes: int = 40_000_000) -> str:
    if path.stat().st_size > max_bytes:
        return f'<p class="muted">video {esc(path.name)} is too large to inline</p>'
    return (
        '<video controls muted playsinline style="max-width:100%">'
        f'<source type="video/mp4" src="{data_uri(path.read_bytes(), "video/mp4")}"></video>'
    )


def figure_png(fig: Any, dpi: int = 110) -> bytes:
    """Render a matplotlib figure to PNG bytes and close it."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def tag(text: str, kind: str) -> str:
    return f'<span class="tag {kind}">{esc(text)}</span>'
