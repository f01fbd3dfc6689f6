"""Small HTML building blocks of the report: escaped tables, embedded figures, the page.

The page is one self-contained file: inline CSS, figures as base64 PNG, no script and no
reference to anything outside the file.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Iterable, Sequence
from typing import Any

from matplotlib.figure import Figure

__all__ = ["cell", "figure_html", "page", "pct", "png_html", "table"]

#: Resolution of the embedded PNGs: the figures are laid out to be read at 100 px per inch.
DPI = 100

_CSS = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: #222;
       margin: 0 auto; max-width: 1240px; padding: 0 24px 48px; background: #fff; }
h1 { font-size: 1.6em; margin: 24px 0 4px; } h2 { border-bottom: 2px solid #ddd;
  padding-bottom: 4px; margin-top: 36px; } h3 { margin-bottom: 6px; }
.meta { color: #555; margin: 0 0 12px; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; vertical-align: top; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
tr:nth-child(even) td { background: #fafafa; }
.good { color: #1a7f37; font-weight: 600; } .bad { color: #b42318; font-weight: 600; }
figure { margin: 16px 0 28px; } figure img { max-width: 100%; height: auto;
  border: 1px solid #e4e4e4; } figcaption { color: #444; font-size: 0.92em; margin-top: 4px; }
code, pre { font-family: ui-monospace, Menlo, Consolas, monospace; font-size: 0.88em; }
pre { background: #f6f8fa; padding: 10px; overflow-x: auto; border: 1px solid #e4e4e4; }
nav a { margin-right: 14px; } .scroll { max-height: 520px; overflow-y: auto; display: inline-block; }
"""


def cell(value: Any, digits: int = 4) -> str:
    """A value as table text: ``-`` for None/nan, floats to ``digits`` significant digits.

    A whole float (a count, or the median of counts) prints as an integer and a float of more
    than ``digits`` integer digits to one decimal: ``10300``, ``10171.5``, never ``1.03e+04``.
    """
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, float):
        if abs(value) < 1e15 and value.is_integer():
            return str(int(value))
        if 10**digits <= abs(value) < 1e15:
            return f"{value:.1f}"
        return f"{value:.{digits}g}"
    return str(value)


def pct(value: Any, digits: int = 2) -> str:
    """A fraction as a percentage (``-`` if missing), its sign joined by a no-break space so
    that a narrow table cell does not wrap it onto a line of its own."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{100 * float(value):.{digits}f}\u00a0%"


def table(header: Sequence[str], rows: Iterable[Sequence[Any]], css: str = "") -> str:
    """An HTML table of already formatted cells (every cell escaped)."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    cls = f' class="{css}"' if css else ""
    return f"<table{cls}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def figure_html(fig: Figure, stem: str, caption: str, command: str) -> str:
    """``fig`` as an embedded PNG (at :data:`DPI`) with its caption and the command that made it."""
    from morphq.plotting.writing import save_figure

    buf = io.BytesIO()
    save_figure(fig, buf, "png", DPI)
    w, h = (float(x) for x in fig.get_size_inches())
    return png_html(buf.getvalue(), (w, h), stem, caption, command)


def png_html(png: bytes, size: tuple[float, float], stem: str, caption: str, command: str) -> str:
    """A figure already drawn at :data:`DPI` (``png``, the file's bytes; ``size``, the
    figure's inches), embedded as :func:`figure_html` embeds a figure."""
    width, height = (round(x * DPI) for x in size)
    data = base64.b64encode(png).decode("ascii")
    return (
        f'<figure id="{html.escape(stem)}"><img alt="{html.escape(caption)}" '
        f'width="{width}" height="{height}" src="data:image/png;base64,{data}">'
        f"<figcaption><b>{html.escape(stem)}</b>: {html.escape(caption)}. "
        f"Made by <code>{html.escape(command)}</code>.</figcaption></figure>"
    )


def page(title: str, body: str) -> str:
    """The whole self-contained page."""
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        '<meta http-equiv="Content-Security-Policy" content="default-src \'none\'; '
        "img-src data:; style-src 'unsafe-inline'\">"
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head>"
        f"<body>{body}</body></html>\n"
    )
