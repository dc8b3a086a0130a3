"""The numbers of docs/reproduction.md, generated from the committed JSON of docs/figures.

Every table of that page between ``<!-- BEGIN generated: KEY -->`` and
``<!-- END generated: KEY -->`` is the output of :func:`section` for ``KEY`` on the JSON in
``docs/figures`` (pixels, the papers' frame) and ``docs/figures/preconditioned``; the test
suite re-renders the page and compares, so the prose tables cannot drift from the data.
Regenerate after a new run of the documented loop with::

    python -m selfcal.reproduce.report docs/reproduction.md docs/figures
"""

from __future__ import annotations

import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["CLAIMS", "Claim", "render", "section"]

_MARK = re.compile(r"(<!-- BEGIN generated: (?P<key>[^ ]+) -->\n)(?P<body>.*?)"
                   r"(<!-- END generated: (?P=key) -->)", re.S)


def _num(v: Any, digits: int = 2) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:.{digits}f}"


def _load(figdir: Path, name: str) -> dict[str, Any]:
    return json.loads((figdir / f"{name}.json").read_text())


def _series(d: dict[str, Any], label: str) -> dict[str, Any]:
    for s in d["series"]:
        if s["label"] == label:
            return s
    raise KeyError(f"{d['experiment']}: no series {label!r}")


def _interval(d: dict[str, Any], label: str, i: int) -> str:
    iv = d.get("mean_interval", {}).get(label)
    if not iv or len(d.get("seeds", [])) < 2:
        return ""
    lo, hi = iv[i]
    return f" [{_num(lo)}-{_num(hi)}]"


def cell(d: dict[str, Any], label: str, i: int, *, spread: bool = True) -> str:
    """``mean / median [min-max of the mean over seeds] (failed)`` of one point."""
    s = _series(d, label)
    n_failed = s["failures"][i]
    mean = s["mean_error"][i]
    if mean is None or not math.isfinite(mean):
        return f"– (all {n_failed} failed)"
    txt = f"{_num(s['mean_error'][i])} / {_num(s['median_error'][i])}"
    if spread:
        txt += _interval(d, label, i)
    return txt + (f" ({n_failed})" if n_failed else "")


def figure_table(d: dict[str, Any], columns: dict[str, str] | None = None,
                 extra: dict[str, str] | None = None) -> str:
    """One row per x: every series (or ``columns``: label -> header) and ``extra`` keys."""
    columns = columns or {s["label"]: s["label"] for s in d["series"]}
    heads = [d["x_label"], *columns.values(), *(extra or {}).values()]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for i, x in enumerate(d["x"]):
        cells = [f"{x:g}"] + [cell(d, lab, i) for lab in columns]
        cells += [_num(d[k][i], 3) for k in (extra or {})]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def rows_table(d: dict[str, Any], keys: list[str] | None = None) -> str:
    rows = d["rows"]
    keys = keys or list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        lines.append("| " + " | ".join(
            _num(r[k], 4) if isinstance(r[k], float) else str(r[k]) for k in keys) + " |")
    return "\n".join(lines)


@dataclass(frozen=True)
class Claim:
    """One row of the "paper vs ours" table: a number of one series at one x, in both
    frames (``frames=False``: a frame-free experiment, one number)."""

    claim: str
    experiment: str
    label: str
    x: float
    verdict: str
    frames: bool = True


CLAIMS = [
    Claim("rotation: < 6 % at 5 px (Fig. 3)", "ma-fig3", "rotation (Hartley)", 5.0,
          "pixels: **fails** (nearly twice the bound, and 16 of 100 trials give no positive "
          "definite or no plausible K); preconditioned: holds"),
    Claim("rotation method not robust to translation (Fig. 4): at T/R 0.5", "ma-fig4",
          "rotation (Hartley)", 0.5, "holds in both frames"),
    Claim("parallel: 5 % at 2 px (Fig. 5)", "ma-fig5", "parallel, non-isotropic F", 2.0,
          "pixels: the paper's number; preconditioned: half of it (the frame, not a better "
          "algorithm)"),
    Claim("Fig. 5: isotropic normalization of F (the paper: non-isotropic helps a little), "
          "5 px", "ma-fig5", "parallel, isotropic F", 5.0,
          "within the seed spread of the non-isotropic curve: not resolved by 100 trials"),
    Claim("parallel needs a minimum rotation angle (Fig. 6): 5 deg", "ma-fig6", "parallel",
          5.0, "holds (large errors and failures at 5 deg)"),
    Claim("Fig. 6 at 40 deg", "ma-fig6", "parallel", 40.0, "holds"),
    Claim("perpendicular: needs < 0.5 px for 5 % at 20 deg (Fig. 7): at 0.5 px", "ma-fig7",
          "perpendicular (selected without ground truth)", 0.5,
          "pixels: **worse than the paper** (over twice 5 % at 0.5 px); preconditioned: "
          "better than the paper"),
    Claim("Fig. 7 at 1 px", "ma-fig7", "perpendicular (selected without ground truth)", 1.0,
          "preconditioned: 5 % is reached near 1 px"),
    Claim("Fig. 7 at 2 px", "ma-fig7", "perpendicular (selected without ground truth)", 2.0,
          "heavy tail: the seed interval spans several points"),
    Claim("at 30 deg comparable to parallel at 20 deg (Fig. 8): at 2 px", "ma-fig8",
          "perpendicular (selected without ground truth)", 2.0,
          "**not comparable**: about 3x the parallel error at 20 deg (Fig. 5, 2 px) in pixels, "
          "2x preconditioned"),
    Claim("Fig. 10: both close for phi <= 50 deg: parallel at 40", "ma-fig10",
          "parallel algorithm", 40.0, "holds: next row"),
    Claim("Fig. 10: perpendicular at 40", "ma-fig10", "perpendicular algorithm", 40.0,
          "pixels: within a point of the parallel one; preconditioned: 1.2 points apart"),
    Claim("Fig. 10: parallel at 60 (beyond 50 the two differ)", "ma-fig10",
          "parallel algorithm", 60.0, "next row"),
    Claim("Fig. 10: perpendicular at 60", "ma-fig10", "perpendicular algorithm", 60.0,
          "holds: they differ (which is better depends on the frame)"),
    Claim("Fig. 10: perpendicular with the real part of complex eigenvalues, phi = 0",
          "ma-fig10", "perpendicular, real part of complex eigenvalues", 0.0,
          "worse than the modulus (next row): the modulus is the paper's reading"),
    Claim("Fig. 10: perpendicular (modulus), phi = 0", "ma-fig10", "perpendicular algorithm",
          0.0, "equals the parallel algorithm at phi = 0"),
    Claim("Newsam: coplanar axes (class i) degenerate for two focal lengths: shared focal at "
          "0 deg (focal error)", "newsam-degeneracy", "shared focal, eq. (39)", 0.0,
          "holds: the two-focal system fails in every trial at 0 deg, the shared quadratic "
          "does not", frames=False),
    Claim("Newsam: class (ii) degenerate for two focal lengths: two focal lengths at 0 deg",
          "newsam-class-ii", "two focal lengths, eq. (26)", 0.0,
          "holds: most trials fail, the rest are far off", frames=False),
    Claim("Newsam: (26) could be solved by total least squares: TLS at 1 px",
          "newsam-lstsq", "total least squares, eq. (23), full-rank F", 1.0,
          "no gain over (26) on the rank-2 F (next row)", frames=False),
    Claim("Newsam: eq. (26) on the rank-2 F at 1 px", "newsam-lstsq",
          "eq. (26), rank-2 8-point F (selfcal)", 1.0, "see the section", frames=False),
]


def claims_table(figdir: Path) -> str:
    lines = ["| claim (paper) | pixels (the paper's frame) | preconditioned | verdict |",
             "|---|---|---|---|"]
    for c in CLAIMS:
        vals = []
        for sub in (["", "preconditioned"] if c.frames else [""]):
            d = _load(figdir / sub if sub else figdir, c.experiment)
            vals.append(cell(d, c.label, d["x"].index(c.x)))
        if not c.frames:
            vals.append("(no frame)")
        lines.append(f"| {c.claim} | {vals[0]} | {vals[1]} | {c.verdict} |")
    return "\n".join(lines)


def _both(figdir: Path, name: str, columns: dict[str, str] | None = None,
          extra: dict[str, str] | None = None) -> str:
    if not (figdir / "preconditioned" / f"{name}.json").is_file():  # frame-free
        return figure_table(_load(figdir, name), columns, extra)
    out = []
    for sub, title in (("", "pixels (the paper's frame)"), ("preconditioned",
                                                            "preconditioned")):
        path = figdir / sub if sub else figdir
        out.append(f"*{title}:*\n\n" + figure_table(_load(path, name), columns, extra))
    return "\n\n".join(out)


def section(key: str, figdir: Path) -> str:
    """The generated markdown for one marked region of docs/reproduction.md."""
    figdir = Path(figdir)
    if key == "claims":
        return claims_table(figdir)
    if key == "transition":
        a, b, c = _load(figdir, "ma-fig10")["real_from_phi_deg"]
        return f"phi = {a:.2f} degrees (pairs 2 and 3: {b:.2f} and {c:.2f} degrees),"
    kind, _, name = key.partition(":")
    if kind == "figure":
        extra = {"ma-fig10": {"complex_fraction_exact": "complex F^T e^, exact F",
                              "complex_fraction_noisy": "complex, noisy F"},
                 "newsam-degeneracy": {"class_i_score_median": "class (i) score",
                                       "class_ii_score_median": "class (ii) score"},
                 "newsam-class-ii": {"class_i_score_median": "class (i) score",
                                     "class_ii_score_median": "class (ii) score"}}.get(name)
        if name == "ma-thm4":
            d = _load(figdir, name)
            flat = dict(d)
            for lab in [s["label"] for s in d["series"]]:
                flat[f"spread:{lab}"] = d["interval_spread_percent_median"][lab]
            return figure_table(flat, extra={f"spread:{s['label']}": f"interval, {s['label']}"
                                             for s in d["series"]})
        return _both(figdir, name, extra=extra)
    if kind == "offcentre":
        return _both(figdir / "offcentre", name)
    if kind == "consecutive":
        return figure_table(_load(figdir / "consecutive", name))
    if kind == "rows":
        return rows_table(_load(figdir, name))
    raise KeyError(f"unknown generated section {key!r}")


def render(text: str, figdir: Path) -> str:
    """``text`` with every generated region replaced by its current content."""
    return _MARK.sub(lambda m: m.group(1) + section(m.group("key"), figdir) + "\n"
                     + m.group(4), text)


def main(argv: list[str] | None = None) -> int:
    doc, figdir = (argv or sys.argv[1:])[:2]
    p = Path(doc)
    p.write_text(render(p.read_text(), Path(figdir)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
