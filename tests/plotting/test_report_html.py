"""The HTML report: self-contained, every figure embedded, the tables from summary.json."""

from __future__ import annotations

import base64
import html
import json
import re
from pathlib import Path
from typing import Any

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


def _undated(text: str) -> str:
    return re.sub(r"generated \d{4}-\d\d-\d\d \d\d:\d\d UTC", "generated", text)


def test_a_report_drawn_in_two_processes_is_the_serial_one_with_plots_pixels(
    run2: Path, run_report: str, tmp_path: Path
) -> None:
    """``jobs`` 2 draws the figures in forked workers, as ``morphq plot`` does: the same page
    as the serial report, each figure the file ``morphq plot --dpi 100`` writes."""
    from morphq.cli import main

    text = build_report(run2, jobs=2)
    assert _undated(text) == _undated(run_report)
    assert main(["plot", str(run2), "--out", str(tmp_path), "--dpi", "100", "-q"]) == 0
    embedded = [base64.b64decode(data) for _, _, data in IMG.findall(text)]
    stems = re.findall(r'<figure id="([^"]+)">', text)
    assert [(tmp_path / f"{s}.png").read_bytes() for s in stems] == embedded


def test_morphq_report_passes_jobs_on(run2: Path, tmp_path: Path, monkeypatch: Any) -> None:
    import morphq.plotting.report
    from morphq.cli import main

    seen: list[int] = []

    def fake(source: Any, progress: bool = False, median_run: bool = True, jobs: int = 1) -> str:
        seen.append(jobs)
        return "<p>r</p>"

    monkeypatch.setattr(morphq.plotting.report, "build_report", fake)
    out = str(tmp_path / "r.html")
    assert main(["report", str(run2), "--out", out, "--jobs", "2", "-q"]) == 0
    assert main(["report", str(run2), "--out", out, "--jobs", "1", "-q"]) == 0
    assert seen == [2, 1]
