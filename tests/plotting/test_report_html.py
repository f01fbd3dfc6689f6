"""The HTML report: self-contained, every figure embedded, the tables from summary.json."""

from __future__ import annotations

import base64
import html
import json
import re
from pathlib import Path

from morphq.plotting.figures import run_figures
from morphq.plotting.report import build_report, median_seed
from morphq.plotting.source import as_run, read_study

IMG = re.compile(
    r'<img alt="[^"]*" width="(\d+)" height="(\d+)" src="data:image/png;base64,([^"]+)"'
)


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def _self_contained(text: str) -> None:
    assert "<script" not in text.lower()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//|file:)""", text, re.I)
    assert "url(" not in text and "@import" not in text


def test_run_report_embeds_every_figure(run2: Path, run_report: str) -> None:
    _self_contained(run_report)
    stems = list(run_figures(as_run(run2)))
    assert re.findall(r'<figure id="([^"]+)">', run_report) == stems
    images = IMG.findall(run_report)
    assert len(images) == len(stems)
    for w, h, data in images:
        assert _png_size(base64.b64decode(data)) == (int(w), int(h))


def test_run_report_tables(run2: Path, run_report: str) -> None:
    summary = json.loads((run2 / "summary.json").read_text())
    levels = re.search(r"<h2 id=levels>.*?</table>", run_report, re.S)
    assert levels is not None
    assert levels.group(0).count("<tr>") == 1 + len(summary["levels"])
    for name in ("Table 3 parameter", "Fig. 5 figure", "[181 359 2003]", "Configuration"):
        assert name in run_report
    assert "failure classes (share of D, exact)" in run_report
    assert html.escape((run2 / "config.toml").read_text()) in run_report


def test_exact_figure_and_failure_classes_rendered_when_present(run2: Path) -> None:
    from morphq.plotting.report import _end_to_end

    summary = json.loads((run2 / "summary.json").read_text())
    summary["end_to_end_exact"] = 0.99875
    summary["verification"] = {
        "failure_share": {"dead_end": 0.00125, "straddling_cycle": 0.0},
        "failures": [
            {"kind": "dead_end", "level": 2, "entry": 17, "share": 0.00125, "starts": 1,
             "coords": [[12.5, 1.25]], "values": [0.3125]},
        ],
        "optimum_misses": [0, 3],
    }  # fmt: skip
    text = _end_to_end(summary)
    assert "exact, from every non-goal node" in text and "99.875\u00a0%" in text
    assert "failure classes" in text and "dead_end" in text and "0.125\u00a0%" in text
    assert "where the controller fails" in text and "(12.5, 1.25)" in text and ">17<" in text
    assert "misses the goal: 0, 3" in text
    del summary["verification"]
    assert "records no exact verification" in _end_to_end(summary)


def test_study_report(study3: Path) -> None:
    text = build_report(study3, median_run=False)
    _self_contained(text)
    study = read_study(study3)
    seeds = re.search(r"<h2 id=seeds>.*?</table>", text, re.S)
    assert seeds is not None and seeds.group(0).count("<tr>") == 1 + len(study.seeds)
    assert '<figure id="study_success">' in text and '<figure id="study_distributions">' in text
    totals = sorted(
        (s["total_episodes"], seed) for seed, s in zip(study.seeds, study.summaries, strict=True)
    )
    assert median_seed(study) == totals[(len(totals) - 1) // 2][1]
    assert "The median run" not in text
