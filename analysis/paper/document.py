"""The report as a list of blocks, rendered to Markdown and to self-contained HTML.

:func:`render_html` embeds every figure as a data URI (no network needed);
:func:`check_in_browser` opens the page in headless Chromium, takes a screenshot and counts
images that failed to load.
"""

from __future__ import annotations

import base64
import html
import math
import re
import shutil
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .claims import NOT, PARTLY, REPRODUCED


@dataclass
class Block:
    """One block of the report, rendered to Markdown or HTML.

    Attributes
    ----------
    kind : str
        ``"h1"``, ``"h2"``, ``"p"``, ``"table"``, ``"figure"`` or ``"list"``.
    text : str
        Heading or paragraph text.
    frame : pandas.DataFrame or None
        The table of a ``"table"`` block. When its ``attrs["columns"]`` describe its columns
        (:func:`analysis.engine.tables.read_table` puts the sidecar's data dictionary there),
        the headers show each column's label and unit, its description on hover.
    path : pathlib.Path or None
        The image of a ``"figure"`` block.
    caption : str
        Caption of a table or figure.
    items : list of str
        The items of a ``"list"`` block.
    fold_constants : bool
        A table's columns that hold one value on every row are stated once below it.
    paper_caption : bool
        A figure's caption is the paper's (otherwise ours).
    title : str
        A figure's short title, for the contents (default: its file stem).
    name : str
        A figure's name in the run, e.g. ``contact/fig7_time_history`` (default: its file stem).
    anchor_id : str
        The id it gets in the page (set by the renderers: :func:`unique_anchors`).
    """

    kind: str  # "h1", "h2", "p", "table", "figure", "list"
    text: str = ""
    frame: pd.DataFrame | None = None
    path: Path | None = None
    caption: str = ""
    items: list[str] = field(default_factory=list)
    fold_constants: bool = False
    paper_caption: bool = True
    title: str = ""
    name: str = ""
    anchor_id: str = ""

    @property
    def anchor(self) -> str:
        """The id of a heading or figure: ``sec-<slug>`` or ``fig-<file stem>`` (made unique by the renderers)."""
        if self.anchor_id:
            return self.anchor_id
        if self.kind == "figure" and self.path is not None:
            return "fig-" + (self.name or self.path.stem).replace("/", "-")
        words = re.sub(r"^[0-9]+[.] ", "", self.text)  # the section number left out: links survive renumbering
        return "sec-" + re.sub(r"[^a-z0-9]+", "-", words.lower()).strip("-")


def unique_anchors(blocks: Sequence[Block]) -> None:
    """Give every heading and figure an id of its own (a second ``fig7_time_history`` becomes ``...-2``).

    Parameters
    ----------
    blocks : sequence of Block
        The report's content (their ``anchor_id`` is set).
    """
    used: set[str] = set()
    for b in blocks:
        if b.kind in ("h2", "figure"):
            b.anchor_id = ""
            base, n = b.anchor, 1
            while (b.anchor if n == 1 else f"{base}-{n}") in used:
                n += 1
            b.anchor_id = base if n == 1 else f"{base}-{n}"
            used.add(b.anchor_id)


@dataclass
class Table:
    """A table as the report shows it: headers with units, cells rounded, constant columns apart.

    Attributes
    ----------
    headers : list of str
        Each column's label and unit (``"λᵢ [1/s]"``).
    tips : list of str
        Each column's description (the header's tooltip).
    rows : list of list of str
        The cells, formatted.
    constants : list of str
        ``"label = value unit"`` for each column folded out (the same on every row).
    """

    headers: list[str]
    tips: list[str]
    rows: list[list[str]]
    constants: list[str]


def _header(name: str, info: Mapping[str, Any] | None) -> str:
    label = (info or {}).get("label") or name.replace("_", " ")
    unit = (info or {}).get("unit") or ""
    if (info or {}).get("unit_from"):
        unit = f"unit of the {info['unit_from']}"  # type: ignore[index]
    return f"{label} [{unit}]" if unit and unit not in ("1", "-") else label


def _cell(v: Any, info: Mapping[str, Any] | None = None) -> str:
    if v is pd.NA:  # an empty cell of a nullable column (a Parquet table's integers)
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (float, np.floating)):
        if math.isnan(v):
            return ""
        if (info or {}).get("digits") == 0 and math.isfinite(v):
            return f"{v:.0f}"  # a count
        return f"{v:.4g}"
    return str(v)


def layout_table(frame: pd.DataFrame, fold_constants: bool = False) -> Table:
    """Headers (label and unit from ``frame.attrs["columns"]``), rounded cells, constant columns folded out.

    Parameters
    ----------
    frame : pandas.DataFrame
        The table.
    fold_constants : bool, optional
        State the columns that hold one value on every row once, instead of on every row
        (only for tables of two rows or more).

    Returns
    -------
    Table
        What the renderers draw.
    """
    infos: Mapping[str, Mapping[str, Any]] = frame.attrs.get("columns", {})
    keep, constants = [], []
    for name in frame.columns:
        values = frame[name]
        if fold_constants and len(frame) > 1 and values.nunique(dropna=False) == 1:
            info = infos.get(name)
            unit = (info or {}).get("unit", "")
            text = _cell(values.iloc[0], info)
            if text:
                label = (info or {}).get("label") or str(name).replace("_", " ")
                constants.append(f"{label} = {text}" + (f" {unit}" if unit not in ("", "1", "-") else ""))
            continue
        keep.append(name)
    headers = [_header(str(n), infos.get(n)) for n in keep]
    tips = [str((infos.get(n) or {}).get("description", "")) for n in keep]
    rows = [[_cell(v, infos.get(n)) for n, v in zip(keep, row)] for row in frame[keep].itertuples(index=False)]
    return Table(headers, tips, rows, constants)


def _md_table(table: Table) -> str:
    lines = ["| " + " | ".join(table.headers) + " |", "|" + "---|" * len(table.headers)]
    for row in table.rows:
        # a pipe inside a cell would end it in Markdown
        lines.append("| " + " | ".join(v.replace("|", r"\|") for v in row) + " |")
    if table.constants:
        lines += ["", "On every row: " + "; ".join(table.constants) + "."]
    return "\n".join(lines)


def _headings(blocks: Sequence[Block]) -> list[tuple[Block, list[Block]]]:
    """Each h2 with the figures under it, for the table of contents."""
    toc: list[tuple[Block, list[Block]]] = []
    for b in blocks:
        if b.kind == "h2":
            toc.append((b, []))
        elif b.kind == "figure" and b.path is not None and toc:
            toc[-1][1].append(b)
    return toc


def _caption_title(b: Block) -> str:
    return "The paper's caption" if b.paper_caption else "Caption"


def render_markdown(blocks: Sequence[Block], base: Path) -> str:
    """The report as Markdown: a table of contents after the title, figures linked relative to ``base``.

    Parameters
    ----------
    blocks : sequence of Block
        The report's content.
    base : pathlib.Path
        The directory the Markdown file is written to.

    Returns
    -------
    str
        The Markdown text.
    """
    unique_anchors(blocks)
    out = []
    for b in blocks:
        if b.kind == "h1":
            out.append(f"# {b.text}\n\n**Contents**\n")
            for h, figures in _headings(blocks):
                out.append(f"- [{h.text}](#{h.anchor})")
                out += [f"  - [{f.title or f.path.stem}](#{f.anchor})" for f in figures if f.path is not None]
        elif b.kind == "h2":
            out.append(f'## <a id="{b.anchor}"></a>{b.text}')
        elif b.kind == "p":
            out.append(b.text)
        elif b.kind == "list":
            out.append("\n".join(f"- {item}" for item in b.items))
        elif b.kind == "table" and b.frame is not None:
            if b.caption:
                out.append(f"*{b.caption}*")
            out.append(_md_table(layout_table(b.frame, b.fold_constants)))
        elif b.kind == "figure" and b.path is not None:
            rel = b.path.relative_to(base) if b.path.is_relative_to(base) else b.path
            out.append(f'<a id="{b.anchor}"></a>**{_caption_title(b)}:** {b.caption}\n\n![{b.path.stem}]({rel})')
        out.append("")
    return "\n".join(out)


CSS = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { border-bottom: 2px solid #444; } h2 { margin-top: 2em; border-bottom: 1px solid #bbb; }
h2 a.top { float: right; font-size: 0.6em; font-weight: normal; text-decoration: none; color: #777; }
nav.toc { background: #f7f7f7; border: 1px solid #ddd; padding: 0.6em 1.2em; margin: 1em 0 2em; columns: 2; font-size: 0.92em; }
nav.toc ul { margin: 0.2em 0; padding-left: 1.2em; } nav.toc > ul { padding-left: 0; list-style: none; }
nav.toc li { break-inside: avoid; } nav.toc a { text-decoration: none; }
table { border-collapse: collapse; margin: 1em 0 0.3em; font-size: 0.88em; display: block; overflow-x: auto; max-width: 100%; }
th, td { border: 1px solid #ccc; padding: 4px 7px; vertical-align: top; text-align: left; }
th { background: #f1f1f1; } th[title] { cursor: help; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.reproduced { background: #e3f4e1; } td.partly { background: #fdf4d6; } td.not { background: #f9dede; }
p.constants { font-size: 0.88em; color: #444; margin: 0.2em 0 1em; }
figure { display: grid; grid-template-columns: 280px 1fr; gap: 1.2em; margin: 1.5em 0; align-items: start; }
figure img { max-width: 100%; border: 1px solid #ddd; cursor: zoom-in; display: block; }
figure .hint { font-size: 0.8em; color: #777; }
figcaption { font-size: 0.92em; background: #f7f7f7; padding: 0.8em; border-left: 3px solid #888; }
figure a.close { display: none; }
figure:target { position: fixed; inset: 0; z-index: 10; margin: 0; display: block; background: rgba(25, 25, 25, 0.96); overflow: auto; padding: 3em 1em 1em; }
figure:target figcaption { max-width: 1000px; margin: 0 auto 1em; }
figure:target .frame { text-align: center; }
figure:target .frame img { max-width: none; margin: 0 auto; cursor: default; border: 0; }
figure:target .frame .hint { display: none; }
figure:target a.close { display: block; position: fixed; top: 0.3em; right: 0.8em; z-index: 11; color: #fff; font-size: 1.6em; text-decoration: none; }
.caption-table { font-style: italic; color: #555; margin-bottom: 0; }
"""

CHECK_SCRIPT = """
<script>
window.addEventListener('load', function () {
  var imgs = document.images, broken = 0;
  for (var i = 0; i < imgs.length; i++) { if (!imgs[i].complete || imgs[i].naturalWidth === 0) broken++; }
  document.title = 'report-check images=' + imgs.length + ' broken=' + broken;
});
</script>
"""

NUMBER = re.compile(r"^[-+]?(\d[\d.]*(e[-+]?\d+)?|inf|nan)$", re.IGNORECASE)


def _html_table(table: Table) -> str:
    head = "".join(
        f"<th title='{html.escape(tip)}'>{html.escape(h)}</th>" if tip else f"<th>{html.escape(h)}</th>"
        for h, tip in zip(table.headers, table.tips)
    )
    rows = []
    for row in table.rows:
        cells = []
        for text in row:
            css = {REPRODUCED: "reproduced", PARTLY: "partly", NOT: "not"}.get(
                text, "num" if NUMBER.match(text) else ""
            )
            cells.append(f"<td class='{css}'>{_inline(text)}</td>" if css else f"<td>{_inline(text)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    out = f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"
    if table.constants:
        out += "<p class='constants'>On every row: " + "; ".join(_inline(c) for c in table.constants) + ".</p>"
    return out


def _html_toc(blocks: Sequence[Block]) -> str:
    items = []
    for h, figures in _headings(blocks):
        sub = "".join(
            f"<li><a href='#{f.anchor}'>{html.escape(f.title or f.path.stem)}</a></li>"
            for f in figures
            if f.path is not None
        )
        items.append(
            f"<li><a href='#{h.anchor}'>{html.escape(h.text)}</a>" + (f"<ul>{sub}</ul>" if sub else "") + "</li>"
        )
    return f"<nav class='toc' id='contents'><b>Contents</b><ul>{''.join(items)}</ul></nav>"


def _html_figure(b: Block) -> str:
    assert b.path is not None
    data = base64.b64encode(b.path.read_bytes()).decode()
    stem = html.escape(b.anchor.removeprefix("fig-"))
    # Full size without script: while open, the figure is the URL's target and covers the page
    # (figure:target in the CSS; fixed, so opening it does not scroll); close returns to its place.
    return (
        f"<span id='back-{stem}'></span><figure id='{b.anchor}'>"
        f"<figcaption><b>{_caption_title(b)}</b><br>{html.escape(b.caption)}</figcaption>"
        f"<div class='frame'><a class='close' href='#back-{stem}' title='close'>&times; close</a>"
        f"<a href='#{b.anchor}' title='open at full size'><img alt='{stem}' src='data:image/png;base64,{data}'></a>"
        f"<span class='hint'>click to open at full size</span></div></figure>"
    )


def render_html(blocks: Sequence[Block], title: str) -> str:
    """The report as one self-contained HTML page: contents, anchors, figures embedded and opening at full size.

    Figures are data URIs (no network); clicking one shows it at its full size over the page
    (CSS ``:target``, no script), the close link returns to it.

    Parameters
    ----------
    blocks : sequence of Block
        The report's content.
    title : str
        The page title.

    Returns
    -------
    str
        The HTML text.
    """
    unique_anchors(blocks)
    out = [
        f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{CSS}</style></head><body id='top'>"
    ]
    for b in blocks:
        if b.kind == "h1":
            out.append(f"<h1>{html.escape(b.text)}</h1>" + _html_toc(blocks))
        elif b.kind == "h2":
            out.append(f"<h2 id='{b.anchor}'>{html.escape(b.text)}<a class='top' href='#contents'>contents</a></h2>")
        elif b.kind == "p":
            out.append(f"<p>{_inline(b.text)}</p>")
        elif b.kind == "list":
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif b.kind == "table" and b.frame is not None:
            if b.caption:
                out.append(f"<p class='caption-table'>{html.escape(b.caption)}</p>")
            out.append(_html_table(layout_table(b.frame, b.fold_constants)))
        elif b.kind == "figure" and b.path is not None:
            out.append(_html_figure(b))
    out.append(CHECK_SCRIPT + "</body></html>")
    return "\n".join(out)


def _inline(text: str) -> str:
    escaped = html.escape(text)
    escaped = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", escaped)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", escaped)


def check_in_browser(page: Path, screenshot: Path) -> dict[str, Any] | None:
    """Open ``page`` in headless Chromium: a screenshot, and the count of images that did not load.

    Parameters
    ----------
    page : pathlib.Path
        The HTML file.
    screenshot : pathlib.Path
        Where to save the PNG.

    Returns
    -------
    dict or None
        ``images``, ``broken``, ``external_references`` and ``screenshot``; None when no
        Chromium is installed.
    """
    exe = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
    if exe is None:
        return None
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--virtual-time-budget=10000",
        f"--user-data-dir={screenshot.parent / '.chromium'}",
    ]
    url = page.resolve().as_uri()
    dom = subprocess.run([exe, *flags, "--dump-dom", url], capture_output=True, text=True, timeout=120).stdout
    subprocess.run(
        [exe, *flags, "--window-size=1280,4000", f"--screenshot={screenshot}", url], capture_output=True, timeout=120
    )
    shutil.rmtree(screenshot.parent / ".chromium", ignore_errors=True)
    match = re.search(r"report-check images=(\d+) broken=(\d+)", dom)
    return {
        "images": int(match.group(1)) if match else -1,
        "broken": int(match.group(2)) if match else -1,
        "screenshot": str(screenshot) if screenshot.exists() else None,
        "external_references": len(re.findall(r"(?:src|href)=['\"](?:https?:)?//", page.read_text())),
    }
