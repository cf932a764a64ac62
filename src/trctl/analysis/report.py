"""A self-contained HTML report of a trend: tables, figures (PNG embedded as data URIs), what was skipped
and why. No script, no stylesheet or font from the network: the page opens offline and can be mailed.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping
from typing import Any

from .trend import PAPER_TABLE2, PAPER_TABLE3, TABLE2_ROWS, TABLE3_WHEELS, TrendResult, table3_rows

__all__ = ["trend_report"]

_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 72em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f3f3f3; }
td.sig { font-weight: bold; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
.note { color: #555; font-size: 0.9em; }
"""


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _num(v: Any, spec: str) -> str:
    return "n/a" if v is None else _e(format(v, spec))


def _paper(v: float | None) -> str:
    return "" if v is None else _e(format(v, "g"))


def _table(head: list[str], rows: list[list[str]]) -> str:
    h = "".join(f"<th>{_e(c)}</th>" for c in head)
    body = "".join("<tr>" + "".join(c if c.startswith("<td") else f"<td>{c}</td>" for c in r) + "</tr>"
                   for r in rows)  # fmt: skip
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def trend_report(res: TrendResult, figures: Mapping[str, bytes], *, title: str = "trctl trend") -> str:
    """The HTML page of ``res`` with ``figures`` (``trend_figures.write_figures``) embedded."""
    from .trend_figures import FIGURES

    j = res.json
    la, lb = j["labels"]
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{_e(title)}</title>",
             f"<style>{_CSS}</style></head><body><h1>{_e(title)}: {_e(la)} vs {_e(lb)}</h1>"]  # fmt: skip
    if j.get("split_by"):
        parts.append(f"<p>One set of drives split by whether TRCTL was active on each step: {_e(la)} = "
                     f"steps without TRCTL, {_e(lb)} = steps with it.</p>")  # fmt: skip
    prow = []
    for lab in (la, lb):
        p = j["periods"][lab]
        prow.append([_e(lab), str(p["files"]), str(p["drives"]), str(p["unreadable_files"]),
                     f"{p['ignored_files']} ({p['sensor_logs_ignored']} sensor logs)",
                     str(p["drive_steps"]), str(p["samples"]), str(p["steps_without_current"])])  # fmt: skip
    parts.append("<h2>Inputs</h2>")
    parts.append(_table(["period", "files", "drives read", "unreadable", "ignored", "drive steps", "samples",
                         "steps without current"], prow))  # fmt: skip

    parts.append("<h2>Table 2 / Table 4 rows</h2>")
    rows = []
    for key, text, spec in TABLE2_ROWS:
        v = j["table2"].get(key, {})
        pb, pa = PAPER_TABLE2.get(key, (None, None))
        rows.append([_e(text), _num(v.get(la), spec), _num(v.get(lb), spec), _paper(pb), _paper(pa)])
    parts.append(_table(["row", la, lb, "paper before", "paper after"], rows))
    parts.append(
        "<p class='note'>" + "<br>".join(f"{_e(k)}: {_e(v)}" for k, v in j["notes"].items()) + "</p>"
    )

    parts.append("<h2>Table 3: wheel actuator currents per drive step</h2>")
    rows = []
    paper = []
    for w in TABLE3_WHEELS:
        paper.append(PAPER_TABLE3[w][:3])
    for w in TABLE3_WHEELS:
        paper.append(PAPER_TABLE3[w][3:])
    paper += [PAPER_TABLE3["all_mean"], PAPER_TABLE3["all_max"]]
    for (text, e), pp in zip(table3_rows(j), paper, strict=True):
        sig = "<td class='sig'>yes</td>" if e["significant"] else "<td>no</td>"
        rows.append([_e(text), _num(e[la], ".4f"), _num(e[lb], ".4f"), _num(e["reduction_pct"], ".1f"),
                     _num(e["p_value"], ".3g"), sig, f"{e['n'][la]} / {e['n'][lb]}",
                     _num(pp[0], ".3f"), _num(pp[1], ".3f"), _num(pp[2], ".1f")])  # fmt: skip
    parts.append(_table(["row", la, lb, "reduction %", "p", "significant", "N steps", "paper before",
                         "paper after", "paper %"], rows))  # fmt: skip
    parts.append(f"<p class='note'>{_e(j['table3_test'])}.</p>")

    parts.append("<h2>Speed ratio (Fig. 14)</h2>")
    rows = []
    for lab in (la, lb):
        s = j["speed_ratio"][lab]
        dec = "n/a" if s["deciles"] is None else _e(" ".join(f"{x:.3f}" for x in s["deciles"]))
        rows.append([_e(lab), _num(s["mean"], ".4f"), str(s["n"]), dec])
    parts.append(_table(["period", "mean", "N samples", "deciles (0, 10, ..., 100 %)"], rows))

    parts.append("<h2>Figures</h2>")
    for name, png in figures.items():
        cap = FIGURES[name][0] if name in FIGURES else name
        b64 = base64.b64encode(png).decode("ascii")
        img = f"<img alt='{_e(cap)}' src='data:image/png;base64,{b64}'>"
        parts.append(
            f"<figure>{img}<figcaption>{_e(cap)}; red: {_e(la)}, green: {_e(lb)}</figcaption></figure>"
        )

    parts.append("<h2>Skipped and why</h2>")
    if j["skipped"]:
        sk = [[_e(s["period"]), _e(s["row"]), _e(s["reason"])] for s in j["skipped"]]
        parts.append(_table(["period", "row", "reason"], sk))
    else:
        parts.append("<p>Nothing.</p>")
    parts.append("<h2>Unreadable inputs</h2>")
    if j["errors"]:
        parts.append(_table(["file", "error"], [[_e(e["file"]), _e(e["error"])] for e in j["errors"]]))
    else:
        parts.append("<p>None.</p>")
    parts.append("</body></html>\n")
    return "\n".join(parts)
