"""``morphq report``: one self-contained HTML page of a run or a study.

A run's report holds, in order: the end-to-end success (with the exact figure and the failure
classes when summary.json has them), the levels table, the paper's Table 3 and its reported
figures beside the run's, every figure of :func:`morphq.plotting.figures.run_figures`, and the
resolved configuration. A study's report holds the across-seed tables (the aggregate, the
paper beside the median and range, one row per seed) and figures
(:mod:`morphq.plotting.study`), then every figure of its median run (by total episodes).

The page has no script and loads nothing: figures are base64 PNGs, styles inline, and a
Content-Security-Policy forbids any other source.
"""

from __future__ import annotations

import datetime as _dt
import html
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from morphq.learn.records import ExperimentResult
from morphq.plotting.html import DPI, cell, figure_html, page, pct, png_html, table
from morphq.plotting.paper import PAPER_FIGURES, lookup, table3_rows
from morphq.plotting.source import Run, StudyRuns, as_run, is_study, read_study, summary
from morphq.plotting.writing import render_figures

__all__ = ["build_report", "run_sections", "study_sections"]


def _h(text: str) -> str:
    return html.escape(text)


def _end_to_end(summary: dict[str, Any]) -> str:
    rows = [
        (
            "greedy, from sampled non-goal shapes",
            pct(summary.get("end_to_end_success")),
            f"[{pct(summary.get('end_to_end_low'))}, {pct(summary.get('end_to_end_high'))}]",
            cell(summary.get("end_to_end_trials")),
        )
    ]
    if summary.get("end_to_end_exact") is not None:
        rows.append(
            ("exact, from every non-goal node", pct(summary["end_to_end_exact"], 3), "exact", "all")
        )
    if summary.get("end_to_end_last_level") is not None:
        rows.append(
            (
                "reached through the last level's own policy",
                pct(summary["end_to_end_last_level"]),
                "-",
                "-",
            )
        )
    out = table(("end-to-end success", "value", "95 % interval", "trials"), rows)
    return out + _failures(summary.get("verification"))


def _failures(verification: Any) -> str:
    """The exact verification's failure classes and the shapes where they occur."""
    if not isinstance(verification, dict):
        return "<p class=meta>This run's summary.json records no exact verification.</p>"
    shares = verification.get("failure_share") or {}
    out = "<h3>failure classes (share of D, exact)</h3>" + table(
        ("class", "share of D"), [(k, _failure_value(v)) for k, v in shares.items()]
    )
    failures = verification.get("failures") or []
    if failures:
        rows = [
            (
                f.get("kind"),
                f.get("level"),
                cell(f.get("entry")),
                _failure_value(f.get("share")),
                cell(f.get("starts")),
                "; ".join(
                    "(" + ", ".join(cell(x, 4) for x in c) + ")" for c in f.get("coords") or []
                ),
                ", ".join(cell(x, 4) for x in f.get("values") or []),
            )
            for f in failures
        ]
        out += "<h3>where the controller fails</h3>" + table(
            ("class", "level", "entry node", "share of D", "level-1 starts", "shapes", "values"),
            rows,
        )
    misses = verification.get("optimum_misses")
    if misses:
        out += (
            "<p class=meta>Nodes per level from which even the discounted optimum (value "
            f"iteration) misses the goal: {', '.join(cell(m) for m in misses)}.</p>"
        )
    return out


def _failure_value(v: Any) -> str:
    if isinstance(v, dict):
        return ", ".join(f"{k} {cell(x)}" for k, x in v.items())
    if isinstance(v, float) and 0 <= v <= 1:
        return pct(v, 3)
    return cell(v)


def _levels(summary: dict[str, Any]) -> str:
    header = (
        "level",
        "nodes",
        "pseudogoals",
        "goal range",
        "episodes",
        "first at threshold",
        "success",
        "95 % interval",
        "method",
        "δπ",
        "stop",
        "aero evals",
        "time (s)",
    )
    rows = [
        (
            lv.get("level"),
            cell(lv.get("nodes")),
            cell(lv.get("pseudogoals")),
            f"±{cell(lv.get('goal_range'))}",
            cell(lv.get("episodes")),
            cell(lv.get("first_success_episode"))
            if lv.get("first_success_episode") is not None
            else "never",
            pct(lv.get("success")),
            f"[{pct(lv.get('success_low'))}, {pct(lv.get('success_high'))}]",
            lv.get("success_method", "-"),
            pct(lv.get("policy_change")),
            lv.get("stop_reason", "-"),
            cell(lv.get("aero_evaluations")),
            cell(lv.get("wall_time_s"), 3),
        )
        for lv in summary.get("levels", [])
    ]
    return table(header, rows)


def _paper(summary: dict[str, Any], config: dict[str, Any]) -> str:
    t3 = table(("Table 3 parameter", "paper", "this run"), table3_rows(config))
    figs = table(
        ("Fig. 5 figure (section 7.1)", "paper", "this run"),
        [
            (what, paper, cell(lookup(summary, key)) if key else "-")
            for what, paper, key in PAPER_FIGURES
        ],
    )
    return t3 + figs


def run_sections(
    run: Run,
    on_figure: Callable[[str], None] | None = None,
    path: Path | None = None,
    jobs: int = 1,
) -> str:
    """The report body of a run (HTML); ``path`` is its run directory (None: in memory).

    The figures are drawn over ``jobs`` forked processes, as ``morphq plot`` draws them.
    """
    from morphq.plotting.figures import FIGURES, figure_cost, figure_makers, warm_up

    s = summary(run)
    config = dict(s.get("config", {}))
    parts = [
        f"<h2 id=e2e>End-to-end success</h2>{_end_to_end(s)}",
        f"<h2 id=levels>Levels</h2>{_levels(s)}",
        "<p class=meta>Totals: "
        + ", ".join(
            f"{k.replace('_', ' ')} {cell(s.get(k))}"
            for k in (
                "total_nodes",
                "total_state_action_pairs",
                "total_episodes",
                "aero_evaluations",
                "q_updates",
                "wall_time_s",
            )
        )
        + ".</p>",
        f"<h2 id=paper>The paper beside this run</h2>{_paper(s, config)}",
        "<h2 id=figures>Figures</h2>",
    ]
    command = (
        f"morphq plot {path}" if path is not None else "morphq.plotting.figures.run_figures(result)"
    )
    makers = figure_makers(run)
    if jobs > 1:
        warm_up(run)
    drawn = render_figures(makers, dpi=DPI, jobs=jobs, on_figure=on_figure, cost=figure_cost)
    for (stem, _), (png, size) in zip(makers, drawn, strict=True):
        key = "fig3_refinement_<j>to<j+1>" if stem.startswith("fig3_") else stem
        parts.append(png_html(png, size, stem, FIGURES.get(key, stem), command))
    parts.append(f"<h2 id=config>Configuration</h2><pre>{_h(_config_text(run, path))}</pre>")
    return "".join(parts)


def _config_text(run: Run, root: Path | None) -> str:
    if root is not None and (root / "config.toml").is_file():
        return (root / "config.toml").read_text(encoding="utf-8")
    import tomli_w

    from morphq.experiment.config import config_to_dict

    return tomli_w.dumps(config_to_dict(run.config))


def _study_tables(study: StudyRuns) -> str:
    from morphq.experiment.studies.study_report import format_table

    agg = study.aggregate
    text = format_table(agg)
    if study.seeds:  # the first line lists every seed: a range and a count read better
        first, _, rest = text.partition("\n")
        seeds = agg.get("seeds") or list(study.seeds)
        if sorted(seeds) == list(range(min(seeds), max(seeds) + 1)) and len(seeds) > 3:
            span = f"{min(seeds)}-{max(seeds)}"
        elif len(seeds) > 6:
            span = ", ".join(map(str, seeds[:3])) + f", ... ({len(seeds)} seeds)"
        else:
            span = ", ".join(map(str, seeds))
        first = re.sub(r"over seeds \[[^\]]*\]", f"over seeds {span}", first)
        text = f"{first}\n{rest}"
    parts = [f"<pre>{_h(text)}</pre>"]
    rows = []
    for what, paper, key in PAPER_FIGURES:
        st = lookup(agg, _agg_key(key)) if key else None
        rows.append((what, paper, _stat(st)))
    parts.append(table(("Fig. 5 figure", "paper", "median [min, max] over seeds"), rows))
    if study.missing:
        parts.append(
            f"<p class=bad>No finished run directory for seeds "
            f"{_h(', '.join(map(str, study.missing)))}.</p>"
        )
    return "".join(parts)


def _agg_key(key: str) -> str:
    if key.startswith("levels."):
        return key
    return "final_goal_range" if key == "final_goal_range" else f"totals.{key}"


def _stat(st: Any) -> str:
    if isinstance(st, dict):
        if st.get("median") is None:
            return f"never ({st.get('missing', 0)} runs)"
        return f"{cell(st['median'])} [{cell(st['min'])}, {cell(st['max'])}]" + (
            f" ({st['missing']} never)" if st.get("missing") else ""
        )
    return cell(st)


def _seed_rows(study: StudyRuns) -> str:
    m = max((len(s.get("levels", [])) for s in study.summaries), default=0)
    header = [
        "seed",
        "end to end",
        "exact",
        "last level",
        "total episodes",
        *[f"l{j} episodes" for j in range(1, m + 1)],
        *[f"l{j} stop" for j in range(1, m + 1)],
    ]
    rows = []
    for seed, s in zip(study.seeds, study.summaries, strict=True):
        lv = s.get("levels", [])
        rows.append(
            [
                seed,
                pct(s.get("end_to_end_success")),
                pct(s.get("end_to_end_exact")),
                pct(s.get("end_to_end_last_level")),
                cell(s.get("total_episodes")),
                *[cell(lv[j].get("episodes")) if j < len(lv) else "-" for j in range(m)],
                *[lv[j].get("stop_reason", "-") if j < len(lv) else "-" for j in range(m)],
            ]
        )
    return f"<div class=scroll>{table(header, rows)}</div>"


def median_seed(study: StudyRuns) -> int | None:
    """The seed whose total episodes is the median (lower median; ties: smallest seed)."""
    pairs = sorted(
        (float(s.get("total_episodes") or 0), seed)
        for seed, s in zip(study.seeds, study.summaries, strict=True)
    )
    return pairs[(len(pairs) - 1) // 2][1] if pairs else None


def study_sections(
    study: StudyRuns,
    on_figure: Callable[[str], None] | None = None,
    median_run: bool = True,
    jobs: int = 1,
) -> str:
    """The report body of a study (HTML); ``median_run`` adds every figure of its median run,
    drawn over ``jobs`` processes (:func:`run_sections`)."""
    from morphq.plotting.study import study_figures

    parts = [
        f"<h2 id=aggregate>Across {len(study.seeds)} seeds</h2>{_study_tables(study)}",
        "<h2 id=study-figures>Across-seed figures</h2>",
    ]
    command = f"morphq plot {study.path}"
    captions = {
        "study_success": "greedy success per level over seeds: median, interquartile "
        "and min-max bands, share of runs still learning",
        "study_distributions": "distributions over seeds: end-to-end success, episodes "
        "per level (paper's as diamonds), first pause at the threshold, total episodes",
    }
    for stem, fig in study_figures(study).items():
        parts.append(figure_html(fig, stem, captions[stem], command))
        if on_figure is not None:
            on_figure(stem)
    parts.append(f"<h2 id=seeds>Every seed</h2>{_seed_rows(study)}")
    seed = median_seed(study)
    if seed is not None and median_run:
        run = as_run(study.path / f"seed{seed}")
        parts.append(
            f"<h2 id=median-run>The median run: seed {seed}</h2>"
            "<p class=meta>The run whose total episodes is the median of the study.</p>"
        )
        parts.append(run_sections(run, on_figure, study.path / f"seed{seed}", jobs))
    return "".join(parts)


def build_report(
    source: str | Path | ExperimentResult[Any],
    progress: bool = False,
    median_run: bool = True,
    jobs: int = 1,
) -> str:
    """The report of a run or study directory, or of a run in memory, as one HTML page.

    ``source`` is a run or study directory's path, or an
    :class:`~morphq.learn.records.ExperimentResult` (a run in memory, or one loaded).
    ``progress`` shows bars on stderr; ``median_run`` False leaves a study's median run out;
    ``jobs`` forked processes draw a run's figures (:func:`run_sections`): the same page.

    Raises
    ------
    FileNotFoundError, ValueError
        If ``source`` is a path to neither a finished run directory nor a study directory.
    """
    from morphq._version import __version__

    bar, tick = _progress(progress)
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    if isinstance(source, (str, Path)) and is_study(source):
        root = Path(source)
        study = read_study(root, progress=progress)
        seed = median_seed(study) if median_run else None
        median = study.summaries[study.seeds.index(seed)] if seed is not None else {}
        _total(bar, 2 + (_n_run_figures(median) if median else 0))
        name = study.doc.get("config", {}).get("name", "study")
        title = f"morphq study report: {name}, {len(study.seeds)} seeds"
        body = study_sections(study, tick, median_run, jobs)
    else:
        run = as_run(source)
        _total(bar, _n_run_figures(summary(run)))
        where = None if isinstance(source, ExperimentResult) else Path(source)
        root = Path("<in-memory result>") if where is None else where
        title = f"morphq run report: {run.config.name}, seed {run.seed}"
        body = run_sections(run, tick, where, jobs)
    if bar is not None:
        bar.close()
    links = (
        (
            ("aggregate", "across seeds"),
            ("study-figures", "figures"),
            ("seeds", "every seed"),
            ("median-run", "median run"),
        )
        if "id=aggregate" in body
        else (
            ("e2e", "end to end"),
            ("levels", "levels"),
            ("paper", "paper"),
            ("figures", "figures"),
            ("config", "configuration"),
        )
    )
    nav = "<nav>" + "".join(f'<a href="#{a}">{t}</a>' for a, t in links) + "</nav>"
    head = (
        f"<h1>{_h(title)}</h1><p class=meta>{_h(str(root))}; morphq {_h(__version__)}; "
        f"generated {now}</p>{nav}"
    )
    return page(title, head + body)


def _n_run_figures(summary: dict[str, Any]) -> int:
    from morphq.plotting.figures import FIGURES

    return len(FIGURES) - 1 + max(len(summary.get("levels", [])) - 1, 0)  # Fig. 3 per transition


def _total(bar: Any, total: int) -> None:
    if bar is not None:
        bar.total = total
        bar.refresh()


def _progress(show: bool) -> tuple[Any, Callable[[str], None] | None]:
    if not show:
        return None, None
    import shutil

    from tqdm import tqdm

    size = shutil.get_terminal_size((100, 24))  # a 0 x 0 pty would make tqdm hide the bar
    bar = tqdm(
        desc="figures drawn and embedded",
        unit="fig",
        file=sys.stderr,
        leave=False,
        ncols=max(size.columns, 60),
        nrows=max(size.lines, 3),
    )

    def tick(stem: str) -> None:
        bar.set_postfix_str(stem)
        bar.update(1)

    return bar, tick
