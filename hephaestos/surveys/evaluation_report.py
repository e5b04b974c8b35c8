"""The self-contained HTML report of ``hephaestos evaluate``: tables, inline SVG plots, overlays as base64 PNG.

No external asset: the plots are inline SVG (precision and recall against the keep
threshold; the distribution of each attribute for true and false lines), the overlays
are PNG images in ``data:`` URLs, the style is in the page. Overlays show the changed
items of a comparison (lines kept only by B in green, only by A in red, truth edges
lost in magenta, gained in cyan) or, without one, the items with the most truth length lost.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hephaestos.surveys.evaluation import ATTRIBUTES

__all__ = ["threshold_curve", "report_html"]

_W, _H, _PAD = 360, 220, 34
_COLOURS = ("#1f77b4", "#d62728")
_MAX_OVERLAYS = 12


def threshold_curve(items: Sequence[dict], run: int, thresholds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Length-weighted precision and recall of the detected lines kept at each threshold (joins not redone).

    A line is kept at threshold t when its final probability is at least t; precision is the
    length of true lines kept over the length kept, recall the length of true lines kept over
    the length of all true detected lines.
    """
    p = np.concatenate([np.asarray(it["runs"][run]["probability"], float) for it in items] or [np.zeros(0)])
    true = np.concatenate([np.asarray(it["true_line"], bool) for it in items] or [np.zeros(0, bool)])
    seg = np.concatenate([np.asarray(it["segments"], float).reshape(-1, 4) for it in items] or [np.zeros((0, 4))])
    length = np.hypot(*(seg[:, 2:] - seg[:, :2]).T)
    kept = p[None, :] >= thresholds[:, None]
    kept_length = (kept * length).sum(1)
    true_kept = (kept * (length * true)).sum(1)
    precision = np.where(kept_length > 0, true_kept / np.maximum(kept_length, 1e-12), 1.0)
    recall = true_kept / max(float((length * true).sum()), 1e-12)
    return precision, recall


def _axes(title: str, xlabel: str, x0: float, x1: float, y0: float, y1: float) -> tuple[list[str], callable]:
    def sx(x):
        return _PAD + (x - x0) / ((x1 - x0) or 1) * (_W - 2 * _PAD)

    def sy(y):
        return _H - _PAD - (y - y0) / ((y1 - y0) or 1) * (_H - 2 * _PAD)

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{_W}" height="{_H}" viewBox="0 0 {_W} {_H}">',
             f'<text x="{_W / 2}" y="14" text-anchor="middle" font-size="12">{html.escape(title)}</text>',
             f'<rect x="{_PAD}" y="{_PAD}" width="{_W - 2 * _PAD}" height="{_H - 2 * _PAD}" fill="none" stroke="#999"/>',
             f'<text x="{_W / 2}" y="{_H - 6}" text-anchor="middle" font-size="11">{html.escape(xlabel)}</text>',
             f'<text x="{_PAD}" y="{_H - _PAD + 12}" font-size="10" text-anchor="middle">{x0:.3g}</text>',
             f'<text x="{_W - _PAD}" y="{_H - _PAD + 12}" font-size="10" text-anchor="middle">{x1:.3g}</text>',
             f'<text x="{_PAD - 4}" y="{_H - _PAD}" font-size="10" text-anchor="end">{y0:.3g}</text>',
             f'<text x="{_PAD - 4}" y="{_PAD + 8}" font-size="10" text-anchor="end">{y1:.3g}</text>']
    return parts, lambda x, y: (sx(x), sy(y))


def _curve_svg(items: Sequence[dict], labels: Sequence[str]) -> str:
    t = np.linspace(0.0, 1.0, 51)
    parts, at = _axes("precision (solid) and recall (dashed) against the keep threshold", "keep threshold", 0, 1, 0, 1)
    for run, label in enumerate(labels):
        precision, recall = threshold_curve(items, run, t)
        for values, dash in ((precision, ""), (recall, ' stroke-dasharray="5,3"')):
            points = " ".join("%.1f,%.1f" % at(x, y) for x, y in zip(t, values))
            parts.append(f'<polyline points="{points}" fill="none" stroke="{_COLOURS[run]}" stroke-width="1.5"{dash}/>')
        parts.append(f'<text x="{_W - _PAD - 4}" y="{_PAD + 14 + 12 * run}" text-anchor="end" font-size="11" '
                     f'fill="{_COLOURS[run]}">{html.escape(label)}</text>')
    x, _ = at(0.5, 0)
    parts.append(f'<line x1="{x}" y1="{_PAD}" x2="{x}" y2="{_H - _PAD}" stroke="#bbb" stroke-dasharray="2,2"/>')
    return "".join(parts) + "</svg>"


def _histogram_svg(items: Sequence[dict], name: str) -> str | None:
    values = np.array([np.nan if v is None else v for it in items for v in it["attributes"][name]], float)
    true = np.concatenate([np.asarray(it["true_line"], bool) for it in items] or [np.zeros(0, bool)])
    ok = np.isfinite(values)
    if ok.sum() < 2:
        return None
    lo, hi = np.percentile(values[ok], [1, 99])
    if hi <= lo:
        hi = lo + 1
    edges = np.linspace(lo, hi, 21)
    counts = [np.histogram(np.clip(values[ok & sel], lo, hi), edges)[0] for sel in (true, ~true)]
    shares = [c / max(c.sum(), 1) for c in counts]
    top = max(float(max(s.max() for s in shares)), 1e-9)
    parts, at = _axes(f"{name}: true lines (blue), false lines (red)", name, lo, hi, 0, top)
    width = (edges[1] - edges[0])
    for k, share in enumerate(shares):
        for b, v in enumerate(share):
            x0, y0 = at(edges[b] + k * width / 2, v)
            x1, y1 = at(edges[b] + (k + 1) * width / 2, 0)
            parts.append(f'<rect x="{x0:.1f}" y="{y0:.1f}" width="{max(x1 - x0, 0.5):.1f}" height="{max(y1 - y0, 0):.1f}" '
                         f'fill="{_COLOURS[k]}" opacity="0.8"/>')
    return "".join(parts) + "</svg>"


def _overlay_png(source: str, segments: Sequence[tuple[np.ndarray, tuple[int, int, int]]]) -> str | None:
    """A base64 PNG of the item's image with coloured segments (BGR), or None when the image cannot be read."""
    import cv2

    grey = cv2.imread(source, cv2.IMREAD_GRAYSCALE)
    if grey is None:
        return None
    img = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    for segs, colour in segments:
        for x1, y1, x2, y2 in np.asarray(segs, float).reshape(-1, 4):
            cv2.line(img, (int(round(x1)), int(round(y1))), (int(round(x2)), int(round(y2))), colour, 2, cv2.LINE_AA)
    ok, png = cv2.imencode(".png", img)
    return base64.b64encode(png.tobytes()).decode("ascii") if ok else None


def _table(head: Sequence[str], rows: Sequence[Sequence]) -> str:
    cells = "".join(f"<th>{html.escape(str(h))}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(v))}</td>" for v in row) + "</tr>" for row in rows)
    return f"<table><tr>{cells}</tr>{body}</table>"


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


_SUMMARY_ROWS = (("precision", "precision"), ("recall", "recall"), ("F1", "f1"),
                 ("true lines lost (mistake II)", "lost_true_lines"), ("truth length lost (px)", "lost_truth_length"),
                 ("false lines kept (mistake I)", "false_lines_kept"), ("false length kept (px)", "false_length_kept"),
                 ("lines kept", "kept_lines"))


def _overlays(items: Sequence[dict], diff: list[dict] | None) -> str:
    by_name = {it["name"]: it for it in items}
    out = []
    if diff is not None:
        for d in diff[:_MAX_OVERLAYS]:
            it = by_name[d["name"]]
            seg = np.asarray(it["segments"], float).reshape(-1, 4)
            only_b = [c["row"] for c in d["lines"] if c["b"]["status"] != "rejected" and c["a"]["status"] == "rejected"]
            only_a = [c["row"] for c in d["lines"] if c["a"]["status"] != "rejected" and c["b"]["status"] == "rejected"]
            lost = [e["segment"] for e in d["truth_edges"] if e["change"] == "lost"]
            gained = [e["segment"] for e in d["truth_edges"] if e["change"] == "gained"]
            png = _overlay_png(it["source"], [(seg[only_a], (40, 40, 220)), (seg[only_b], (40, 180, 40)),
                                              (np.array(lost), (200, 0, 200)), (np.array(gained), (220, 220, 0))])
            rows = [(c["id"], "true" if c["true"] else "false", f"{c['a']['status']} {c['a']['class']}",
                     f"{c['b']['status']} {c['b']['class']}", ", ".join(c["rules"])) for c in d["lines"]]
            edges = [(e["truth"], e["change"], ", ".join(map(str, e["lines"])), ", ".join(e["rules"])) for e in d["truth_edges"]]
            out.append(f"<h3>{html.escape(d['name'])}</h3>"
                       + (f'<img alt="overlay" src="data:image/png;base64,{png}">' if png else "")
                       + _table(("line", "truth", "A", "B", "rules responsible"), rows)
                       + (_table(("truth edge", "change", "lines", "rules"), edges) if edges else ""))
    else:
        worst = sorted(items, key=lambda it: -it["runs"][0]["lost_truth_length"])[:_MAX_OVERLAYS // 2]
        for it in worst:
            run = it["runs"][0]
            found = np.asarray(run["truth_found"], bool)
            truth = np.asarray(it["truth_segments"], float).reshape(-1, 4)
            png = _overlay_png(it["source"], [(np.asarray(run["kept_segments"]), (40, 180, 40)), (truth[~found], (200, 0, 200))])
            out.append(f"<h3>{html.escape(it['name'])}: {run['lost_truth_length']:.0f} px of truth lost</h3>"
                       + (f'<img alt="overlay" src="data:image/png;base64,{png}">' if png else ""))
    return "".join(out)


def _workers(evaluation: dict) -> str:
    """``"2 processes"``, ``"1 process"`` or ``"4 Ray workers (auto)"``: what ran the items."""
    jobs, ray = evaluation["jobs"], evaluation.get("ray")
    if ray:
        return f"{jobs} Ray worker{'s' * (jobs != 1)} ({ray})"
    return f"{jobs} process{'es' * (jobs != 1)}"


def report_html(evaluation: dict) -> str:
    """The HTML page of an evaluation (the dict :func:`hephaestos.app.evaluate_cli` writes as JSON)."""
    items, labels = evaluation["items"], evaluation["labels"]
    summaries = evaluation["summaries"]
    rows = [(title,) + tuple(s[key] for s in summaries) for title, key in _SUMMARY_ROWS]
    rules = sorted(set().union(*(s["fired"] for s in summaries)) | set().union(*(s["contribution"] for s in summaries)))
    rule_rows = [(r,) + tuple(x for s in summaries for x in (s["fired"].get(r, 0),
                                                            "+%d / -%d" % tuple(s["contribution"].get(r, [0, 0]))))
                 for r in rules]
    rule_head = ("rule",) + tuple(x for lb in labels for x in (f"lines fired on ({lb})", f"moved across 0.5 ({lb})"))
    plots = [_curve_svg(items, labels)] + [s for s in (_histogram_svg(items, a) for a in ATTRIBUTES) if s]
    diff = evaluation.get("diff")
    changes = "" if diff is None else (f"<h2>Changes from A to B</h2><p>{len(diff)} of {len(items)} items changed; "
                                       f"{sum(len(d['lines']) for d in diff)} lines changed status or probability class; "
                                       f"{sum(e['change'] == 'gained' for d in diff for e in d['truth_edges'])} truth edges gained, "
                                       f"{sum(e['change'] == 'lost' for d in diff for e in d['truth_edges'])} lost. "
                                       "Overlays: red kept by A only, green kept by B only, magenta truth lost, cyan truth gained.</p>")
    title = "hephaestos evaluate: " + " against ".join(labels)
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>" + html.escape(title) + "</title><style>"
            "body{font-family:sans-serif;margin:1.5em;max-width:1200px}table{border-collapse:collapse;margin:.5em 0}"
            "td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px;text-align:left}img{max-width:512px;display:block}"
            "svg{margin:4px}</style></head><body>"
            f"<h1>{html.escape(title)}</h1><p>Corpus {html.escape(str(evaluation['corpus']))}: {len(items)} items, "
            f"{evaluation['seconds']:.1f} s on {html.escape(_workers(evaluation))}.</p>"
            + _table(("",) + tuple(labels), rows)
            + "<h2>Rules</h2>" + _table(rule_head, rule_rows)
            + "<h2>Plots</h2>" + "".join(plots) + changes
            + ("<h2>Overlays</h2>" + _overlays(items, diff)) + "</body></html>\n")


def write_report(evaluation: dict, path: str | Path) -> Path:
    """Write the HTML page to ``path``, whole or not at all."""
    from hephaestos.atomic import write_atomic

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, report_html(evaluation))
    return path
