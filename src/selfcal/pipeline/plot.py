"""A PNG of a calibration: the focal length of every pair, the fused and final estimates."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..datasets.io import atomic_output
from .result import ImageCalibration

__all__ = ["plot_calibration"]


def plot_calibration(result: ImageCalibration, path: str | Path,
                     ground_truth: float | None = None) -> Path:
    """Write a figure of ``result`` to ``path`` (matplotlib, imported lazily).

    Left: each pair's focal length with its one-sigma bar (rejected pairs in grey at the
    bottom, labelled with their configuration), the final estimate as a band of +- 1 std, and the
    ground truth when given. Right: matches and F-inliers per pair. The format follows the
    file's extension (PNG when it has none matplotlib knows); the file is written
    atomically. With a multi-view result, an inset draws the profile likelihood of f (the
    reprojection cost re-minimised at each fixed f, above its minimum).

    Raises
    ------
    ImportError
        Without matplotlib (``pip install "selfcal[plot]"``).
    """
    try:
        import matplotlib
    except ImportError as exc:
        raise ImportError('plot_calibration needs matplotlib: pip install "selfcal[plot]"',
                          name=exc.name) from None

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    pairs = list(result.pairs)
    labels = [f"({p.i},{p.j})" for p in pairs]
    y = np.arange(len(pairs))
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 0.45 * max(len(pairs), 4) + 1.8),
                                  gridspec_kw={"width_ratios": [3, 1]}, sharey=True)
    if result and result.f is not None:
        f, s = result.f, result.f_std or 0.0
        ax.axvspan(f - s, f + s, color="tab:blue", alpha=0.15, label="estimate +- 1 std")
        ax.axvline(f, color="tab:blue", lw=1.5)
    if ground_truth is not None:
        ax.axvline(ground_truth, color="tab:green", ls="--", lw=1.5, label="ground truth")
    xs = [p.f for p in pairs if p.f is not None]
    lo = min(xs) if xs else (result.f or 1.0)
    for k, p in enumerate(pairs):
        if p.f is not None:
            color = "tab:blue" if p.used else "0.6"
            ax.errorbar(p.f, k, xerr=p.f_std or 0.0, fmt="o", color=color, capsize=3)
        if not p.used:
            ax.annotate(str(p.rejection) + ": " + (p.rejected or "")[:60], (lo, k), fontsize=7,
                        color="0.35", va="center")
    ax.set_yticks(y, labels)
    ax.invert_yaxis()
    ax.set_xlabel("focal length (px)")
    ax.set_title(f"{result.status}: " + (f"f = {result.f:.1f} +- "
                                         f"{(result.f_std or 0):.1f} px"
                                         if result and result.f else "no estimate"),
                 fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="lower right")
    ax2.barh(y - 0.2, [p.num_matches for p in pairs], height=0.4, label="matches",
             color="0.7")
    ax2.barh(y + 0.2, [p.num_inliers for p in pairs], height=0.4, label="F-inliers",
             color="tab:orange")
    ax2.set_xlabel("count")
    ax2.legend(fontsize=8)
    if result.focal_profile:
        # the profile likelihood of f: where the views pin it, and how sharply
        prof = np.array(result.focal_profile, dtype=np.float64)
        inset = fig.add_axes((0.08, 0.62, 0.28, 0.25))
        d = prof[:, 1] - prof[:, 1].min()
        inset.plot(prof[:, 0], d, "o-", ms=3, color="tab:purple")
        inset.set_yscale("symlog", linthresh=max(float(np.median(d[d > 0])) if
                                                  np.any(d > 0) else 1.0, 1e-9) / 10)
        inset.set_xlabel("f (px)", fontsize=7)
        inset.set_ylabel("cost - min (px^2)", fontsize=7)
        inset.set_title("profile of f", fontsize=8)
        inset.tick_params(labelsize=6)
    else:
        fig.tight_layout()
    out = Path(path)
    fmt = out.suffix.lstrip(".").lower()
    if fmt not in fig.canvas.get_supported_filetypes():
        fmt = "png"
    try:
        with atomic_output(out) as tmp:
            fig.savefig(tmp, dpi=110, format=fmt)
    finally:
        plt.close(fig)
    return out
