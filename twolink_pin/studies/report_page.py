"""``index.html``: one page per report, readable from disk with no server and no network.

:func:`comparison_page` (``compare --out``) and :func:`sweep_page`
(``sweep --out``) return the page as bytes; it is written with the report's
other files, all or nothing. The page holds the scenario (as JSON), the
metrics table, every figure of the folder (``<img>`` links to the PNGs beside
it) and, for a comparison, the replay (``replay.html`` beside it, in an
``<iframe>`` and as a link). Everything is inline (style included); nothing is
fetched from elsewhere. Labels are shown as figures show them
(:func:`~twolink_pin.visualization.figure_layout.display_label`).
"""

from __future__ import annotations

import csv
import html
import io
import json
import math
from collections.abc import Mapping, Sequence

from ..visualization.figure_layout import display_label, format_value

__all__ = ["EFFORT_NOTE", "INDEX", "comparison_page", "sweep_page"]

#: File name of the page.
INDEX: str = "index.html"
#: What ``effort`` is, said wherever it is shown.
EFFORT_NOTE: str = (
    "effort = \u222b\u03c4\u00b2 dt over the whole run [N\u00b2 m\u00b2 s]; it includes the "
    "torque that holds the arm against gravity, so it grows with the run's duration."
)

_STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th { background: #f2f2f2; } td.text, th.text { text-align: left; }
figure { margin: 1em 0; } img { max-width: 100%; border: 1px solid #eee; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.8em; }
iframe { width: 100%; height: 560px; border: 1px solid #ccc; }
.note { font-size: 0.85em; color: #555; } .scroll { overflow-x: auto; }
"""


def _page(title: str, body: list[str]) -> bytes:
    head = (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
    )
    return (head + "\n".join(body) + "\n</body>\n</html>\n").encode("utf-8")


def _cell(text: str) -> str:
    """A number rounded for reading (``1.3855377`` -> ``1.386``), other text as it is."""
    try:
        value = float(text)
    except ValueError:
        return html.escape(text)
    if not math.isfinite(value):
        return html.escape(text)
    return f"{value:.4g}" if value != int(value) or abs(value) >= 1e6 else f"{value:g}"


def _table(
    header: Sequence[str], rows: Sequence[Sequence[str]], text_columns: int, name: str
) -> str:
    """An HTML table ``id=name``, the first ``text_columns`` columns left-aligned text."""

    def cls(k: int) -> str:
        return ' class="text"' if k < text_columns else ""

    lines = [f'<div class="scroll"><table id="{name}">', "<tr>" + "".join(
        f"<th{cls(k)}>{html.escape(h)}</th>" for k, h in enumerate(header)) + "</tr>"]  # fmt: skip
    for row in rows:
        lines.append("<tr>" + "".join(
            f"<td{cls(k)}>{html.escape(display_label(c)) if k < text_columns else _cell(c)}</td>"
            for k, c in enumerate(row)) + "</tr>")  # fmt: skip
    lines.append("</table></div>")
    return "\n".join(lines)


def _figures(names: Sequence[str]) -> list[str]:
    out = ["<h2>Figures</h2>"] if names else []
    for name in names:
        link = html.escape(name, quote=True)
        caption = f'<figcaption class="note">{html.escape(name)}</figcaption>'
        image = f'<a href="{link}"><img src="{link}" alt="{link}"></a>'
        out.append(f"<figure>{image}{caption}</figure>")
    return out


def _scenario(doc: Mapping) -> list[str]:
    text = json.dumps(doc, indent=2, allow_nan=False)
    return ["<h2>Scenario</h2>", f'<pre id="scenario">{html.escape(text)}</pre>']


def comparison_page(
    title: str, scenario: Mapping, files: Mapping[str, bytes], notes: Sequence[str] = ()
) -> bytes:
    """The page of a comparison report whose other files are ``files`` (name -> bytes).

    ``metrics.csv`` gives the table (one row per controller and joint), every
    ``*.png`` a figure, ``replay.html`` (when present) the embedded replay;
    ``notes`` are lines said under the title (the plant, runs that diverged).
    """
    body = [f"<h1>{html.escape(title)}</h1>"]
    body += [f'<p class="note">{html.escape(n)}</p>' for n in notes]
    if "metrics.csv" in files:
        rows = list(csv.reader(io.StringIO(files["metrics.csv"].decode("utf-8"))))
        body += ["<h2>Metrics</h2>", _table(rows[0], rows[1:], 4, "metrics"),
                 f'<p class="note">{html.escape(EFFORT_NOTE)} Every file: '
                 '<a href="metrics.csv">metrics.csv</a>, <a href="metrics.json">metrics.json'
                 "</a>.</p>"]  # fmt: skip
    body += _figures([name for name in files if name.endswith(".png")])
    if "replay.html" in files:
        body += ["<h2>Replay</h2>",
                 '<p class="note"><a href="replay.html">replay.html</a> (Meshcat; '
                 "Controls \u2192 Animations to play, pause and scrub)</p>",
                 '<iframe src="replay.html" title="replay"></iframe>']  # fmt: skip
    body += _scenario(scenario)
    return _page(title, body)


def sweep_page(title: str, scenario: Mapping, summary: Mapping, figures: Sequence[str]) -> bytes:
    """The page of a sweep folder: per controller its rows, fastest runs and worst case.

    ``summary`` is ``summary.json``'s content
    (:func:`~twolink_pin.studies.sweep_report.summarize`), ``figures`` the PNGs
    written beside the page.
    """
    body = [f"<h1>{html.escape(title)}</h1>"]
    status = ", ".join(f"{n} {s}" for s, n in summary.get("status", {}).items() if n)
    body.append(f'<p class="note">{summary.get("rows", 0)} rows: {html.escape(status)}. '
                'Every row: <a href="results.csv">results.csv</a>; '
                '<a href="summary.json">summary.json</a>.</p>')  # fmt: skip
    header = ["controller", "rows", "budget [N m]", "fastest: settling [s]", "peak [N m]",
              "values"]  # fmt: skip
    rows = []
    for label, entry in summary.get("controllers", {}).items():
        for budget, best in entry.get("fastest_under", {}).items():
            if best is None:
                rows.append([label, str(entry["rows"]), budget, "none settles", "", ""])
                continue
            values = ", ".join(f"{k.rpartition('.')[2]} = {format_value(k, v)}" for k, v in
                               best.items() if "." in k)  # fmt: skip
            rows.append([label, str(entry["rows"]), budget, repr(best["settling_time"]),
                         repr(best["peak_torque"]), values])  # fmt: skip
    body += ["<h2>Fastest run under each torque budget</h2>", _table(header, rows, 1, "metrics")]
    worst = [(label, e["worst_case"]) for label, e in summary.get("controllers", {}).items()
             if "worst_case" in e]  # fmt: skip
    if worst:
        header = ["controller", "over", "never settles", "worst settling [s]",
                  "worst overshoot [rad]", "worst final error [rad]"]  # fmt: skip
        rows = []
        for label, w in worst:
            over = ", ".join(f"{k.rpartition('.')[2]} {format_value(k, a)}-{format_value(k, b)}"
                             for k, (a, b) in w["over"].items())  # fmt: skip
            cells = [
                "" if w[key] is None or w[key]["value"] is None else repr(w[key]["value"])
                for key in ("settling_time", "overshoot", "steady_state_error")
            ]
            rows.append([label, over, str(w["never_settles"]), *cells])
        body += ["<h2>Worst case over the plant values</h2>", _table(header, rows, 2, "worst-case")]
    body += _figures(figures)
    body += _scenario(scenario)
    return _page(title, body)
