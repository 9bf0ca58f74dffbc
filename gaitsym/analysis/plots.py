"""Figures. matplotlib is imported inside each function (never at module import).

Figures are built on a bare :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot,
no global state), and saved without time stamps so the same inputs give the same bytes.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gaitsym.analysis.conditions import Conditions, infer_conditions
from gaitsym.analysis.stats import DEFAULT_POSTHOC
from gaitsym.fileio import write_bytes_atomic

CONDITION_PALETTE: tuple[str, ...] = (
    "#999999",
    "#D55E00",
    "#56B4E9",
    "#0072B2",
    "#E69F00",
    "#009E73",
    "#CC79A7",
    "#F0E442",
)
"""Condition colours in declared order (Okabe-Ito, readable by colour-blind readers); the
paper's four conditions get grey, vermillion, sky blue and blue."""


def condition_colours(conditions: Conditions | Sequence[str]) -> dict[str, str]:
    """One colour per condition, in declared order: :data:`CONDITION_PALETTE` for the first
    eight, then evenly spaced hues of matplotlib's ``hsv`` map (any number of conditions)."""
    names = list(conditions)
    out = dict(zip(names, CONDITION_PALETTE))
    extra = names[len(CONDITION_PALETTE) :]
    if extra:
        from matplotlib import colormaps
        from matplotlib.colors import to_hex

        cmap = colormaps["hsv"]
        for i, name in enumerate(extra):
            out[name] = to_hex(cmap((i + 0.5) / len(extra) * 0.9))
    return out


# The five panels of the paper's results figure: title, y label, metrics (one bar group each)
# and the group labels on the x axis.
_PANELS: tuple[tuple[str, str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("(a) SAP", "SAP (deg)", ("SAP_fle", "SAP_ex"), ("flexion", "extension")),
    ("(b) TAP", "TAP (%)", ("TAP_fle", "TAP_ex"), ("flexion", "extension")),
    ("(c) SI$_{ROM}$", "SI$_{ROM}$ (%)", ("SI_ROM",), ("",)),
    ("(d) SI$_{TOA}$", "SI$_{TOA}$ (1 = symmetric)", ("SI_TOA",), ("",)),
    ("(e) HPI", "HPI ({reference} = 1)", ("HPI",), ("",)),
)


def _stars(p: float) -> str:
    return "***" if p < 0.001 else "**" if p < 0.01 else "*"


_TITLE_Y = 1.0
"""Axes titles sit at the top of their axes (the pad above it is matplotlib's): no axes here
has top-side tick labels for a title to dodge, and a given ``y`` spares matplotlib's search
for them at every draw (about a fifth of a figure's rendering time)."""


def table1_bar_figure(
    summary: pd.DataFrame,
    posthoc: pd.DataFrame,
    values: pd.DataFrame | None = None,
    *,
    method: str = DEFAULT_POSTHOC,
    alpha: float = 0.05,
    conditions: Conditions | None = None,
    path_stem: str | os.PathLike[str] | None = None,
):
    """The paper's five-panel results figure (SAP, TAP, SI_ROM, SI_TOA, HPI).

    ``conditions`` (:attr:`gaitsym.analysis.stats.StatsReport.conditions`): the bars' order,
    legend labels, colours (:func:`condition_colours`) and the HPI reference; default: the
    paper's four when the summary's conditions are theirs, else the summary's order. A
    condition without values has no bar, one with a single subject no error bar.

    Bars are mean ± SEM per condition (``summary`` from :func:`gaitsym.analysis.stats.describe`,
    columns metric, condition, mean, sem); dots are the per-subject values (``values``,
    long format, optional); brackets with asterisks (``*`` p < 0.05, ``**`` p < 0.01,
    ``***`` p < 0.001) mark the pairs of ``posthoc`` (columns metric, method, a, b, p and
    optionally ``significant``) for ``method`` that are significant. When ``posthoc`` has a
    ``significant`` column (as :class:`gaitsym.analysis.stats.StatsReport` does, which also requires
    the omnibus test to be significant) it is used, otherwise p < ``alpha``.

    Returns the :class:`matplotlib.figure.Figure`; with ``path_stem`` it is also saved as
    ``<path_stem>.png`` and ``<path_stem>.pdf`` (:func:`save_figure`).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    conds = conditions or infer_conditions(summary["condition"])
    colours = condition_colours(conds)
    n_cond = len(conds)
    fig = Figure(figsize=(16.0 + 2.0 * max(0, n_cond - 4), 4.6), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(_PANELS), gridspec_kw={"width_ratios": [2, 2, 1.15, 1.15, 1.15]})
    stats_by = summary.set_index(["metric", "condition"])
    post = posthoc[posthoc["method"] == method] if len(posthoc) else posthoc
    bar_w = 0.8 / n_cond

    for ax, (title, ylabel, metrics, group_labels) in zip(axes, _PANELS):
        ax.set_title(title, fontsize=11, loc="left", y=_TITLE_Y)
        ax.set_ylabel(ylabel.replace("{reference}", conds.reference))
        ax.axhline(0.0, color="black", linewidth=0.8)
        ax.spines["top"].set_visible(False)
        ax.spines["right"].set_visible(False)
        present = [m for m in metrics if (summary["metric"] == m).any()]
        if not present:
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
            ax.set_xticks([])
            continue
        tops: dict[str, float] = {}
        lows: list[float] = [0.0]
        for gi, metric in enumerate(metrics):
            if metric not in present:
                continue
            top = 0.0
            for ci, cond in enumerate(conds):
                x = gi + (ci - (n_cond - 1) / 2) * bar_w
                if (metric, cond) not in stats_by.index:
                    continue
                rec = stats_by.loc[(metric, cond)]
                mean, sem = float(rec["mean"]), float(rec["sem"])
                if not np.isfinite(mean):
                    continue
                ax.bar(
                    x,
                    mean,
                    width=bar_w * 0.92,
                    color=colours[cond],
                    edgecolor="black",
                    linewidth=0.6,
                    zorder=2,
                )
                if np.isfinite(sem):
                    ax.errorbar(
                        x, mean, yerr=sem, color="black", capsize=3, linewidth=1.0, zorder=3
                    )
                else:
                    sem = 0.0
                top = max(top, mean + sem)
                lows.append(mean - sem)
                if values is not None:
                    pts = values[(values["metric"] == metric) & (values["condition"] == cond)]
                    pts = pts.sort_values("subject")["value"].to_numpy(dtype=float)
                    if pts.size:
                        offs = np.linspace(-0.28, 0.28, pts.size) * bar_w if pts.size > 1 else [0.0]
                        ax.scatter(
                            x + np.asarray(offs),
                            pts,
                            s=12,
                            facecolor="white",
                            edgecolor="black",
                            linewidth=0.7,
                            zorder=4,
                        )
                        top = max(top, float(pts.max()))
                        lows.append(float(pts.min()))
            tops[metric] = top
        lo, hi = min(lows), max(tops.values(), default=0.0)
        span = max(hi - lo, 1e-12)
        step = 0.09 * span
        max_level = 0
        for gi, metric in enumerate(metrics):
            if metric not in present:
                continue
            sel = post[post["metric"] == metric]
            if "significant" in sel.columns:
                sel = sel[sel["significant"].astype(bool)]
            else:
                sel = sel[sel["p"] < alpha]
            pairs = []
            for r in sel.itertuples():
                if r.a not in conds or r.b not in conds:
                    continue
                ia, ib = conds.index(r.a), conds.index(r.b)
                pairs.append((min(ia, ib), max(ia, ib), float(r.p)))
            pairs.sort(key=lambda t: (t[1] - t[0], t[0]))
            levels: list[list[tuple[int, int]]] = []
            for ia, ib, p in pairs:
                level = 0
                while level < len(levels) and any(
                    not (ib < a0 or ia > b0) for a0, b0 in levels[level]
                ):
                    level += 1
                if level == len(levels):
                    levels.append([])
                levels[level].append((ia, ib))
                y = tops[metric] + step * (0.6 + level * 1.25)
                xa = gi + (ia - (n_cond - 1) / 2) * bar_w
                xb = gi + (ib - (n_cond - 1) / 2) * bar_w
                ax.plot(
                    [xa, xa, xb, xb],
                    [y - 0.25 * step, y, y, y - 0.25 * step],
                    color="black",
                    linewidth=0.9,
                    zorder=5,
                )
                ax.text((xa + xb) / 2, y, _stars(p), ha="center", va="bottom", fontsize=10)
                max_level = max(max_level, level + 1)
        upper = hi + step * (0.6 + max_level * 1.25 + 0.3) if max_level else hi + 0.08 * span
        ax.set_ylim(min(lo - 0.08 * span, 0.0) if lo < 0 else 0.0, upper)
        ax.set_xlim(-0.5, len(metrics) - 0.5)
        ax.set_xticks(range(len(metrics)))
        ax.set_xticklabels(group_labels)
        if all(label == "" for label in group_labels):
            ax.tick_params(axis="x", length=0)

    handles = [Patch(facecolor=colours[c], edgecolor="black", label=conds.label(c)) for c in conds]
    legend_text = "bars: mean ± SEM; dots: subjects" if values is not None else "bars: mean ± SEM"
    fig.legend(
        handles=handles,
        loc="upper center",
        ncol=min(len(handles), 6),
        frameon=False,
        bbox_to_anchor=(0.5, 1.0),
        title=(
            f"{legend_text}; brackets: {method} post-hoc, * p < {alpha:g}, ** p < 0.01, "
            "*** p < 0.001"
        ),
        title_fontsize=9,
    )
    fig.subplots_adjust(left=0.045, right=0.99, bottom=0.09, top=0.8, wspace=0.38)
    if path_stem is not None:
        save_figure(fig, path_stem)
    return fig


def figure_bytes(fig, fmt: str) -> bytes:
    """Render ``fig`` as ``png`` or ``pdf`` bytes without time stamps (deterministic)."""
    if fmt not in ("png", "pdf"):
        raise ValueError(f"figure format must be png or pdf, found {fmt!r}")
    buf = io.BytesIO()
    metadata = {"Software": None} if fmt == "png" else {"CreationDate": None, "Producer": None}
    fig.savefig(buf, format=fmt, dpi=150, metadata=metadata)
    return buf.getvalue()


def figure_files(
    fig, path_stem: str | os.PathLike[str], formats: Sequence[str] = ("png", "pdf")
) -> list[tuple[Path, bytes]]:
    """``(<path_stem>.<fmt>, bytes)`` of ``fig`` rendered in each format (nothing written)."""
    stem = Path(path_stem)
    return [(stem.with_name(f"{stem.name}.{fmt}"), figure_bytes(fig, fmt)) for fmt in formats]


def save_figure(
    fig, path_stem: str | os.PathLike[str], formats: Sequence[str] = ("png", "pdf")
) -> list[Path]:
    """Save ``fig`` as ``<path_stem>.<fmt>`` for each format, each file written atomically."""
    return [write_bytes_atomic(p, data) for p, data in figure_files(fig, path_stem, formats)]


# --------------------------------------------------------------------------------------------
# Hip-angle trajectories per condition (the paper's Fig. 7)
# --------------------------------------------------------------------------------------------

ROLE_COLOURS: dict[str, str] = {"healthy": "#0072B2", "impaired": "#D55E00"}

PHASE_AXIS_LABELS: dict[str, str] = {
    "mocap": "gait cycle (%), 0 = heel strike of that leg",
    "controller": "controller phase $\\varphi$ (%), 0 = that leg's landmark",
}


def _new_figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _twin_legend(ax, ax2, **kwargs) -> None:
    """One legend on ``ax`` for the lines of ``ax`` and its twin ``ax2``."""
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, **kwargs)


def _plain(ax) -> None:
    ax.spines["top"].set_visible(False)
    ax.spines["right"].set_visible(False)


def subject_mean_cycles(curves: pd.DataFrame) -> pd.DataFrame:
    """Each subject's mean cycle per condition and role (healthy/impaired) on the phase grid
    (``curves``: the ``curves`` of a :class:`gaitsym.analysis.study.StudyResult`). Columns subject, condition,
    role, phase, hip_flexion_deg."""
    return (
        curves.groupby(["subject", "condition", "role", "phase"], sort=True)["hip_flexion_deg"]
        .mean()
        .reset_index()
    )


def hip_angle_figure(
    curves: pd.DataFrame,
    phase_source: str = "mocap",
    *,
    conditions: Conditions | None = None,
    path_stem: str | os.PathLike[str] | None = None,
):
    """Hip flexion over the gait cycle, one panel per condition, healthy vs impaired side.

    Lines are the mean over subjects of each subject's mean cycle; bands ± 1 SD over
    subjects (ddof = 1; over the cycles when there is a single subject). ``conditions``: the
    panels' order and titles (default: the paper's four when the curves' conditions are
    theirs, else the curves' order); a condition without curves shows "no data".

    ``curves``: :attr:`gaitsym.analysis.study.StudyResult.curves` (each trial's cycles on the
    common phase grid); ``phase_source``: the phase they are on (``"mocap"`` or
    ``"controller"``; it labels the x axis). ``path_stem``: when given, the figure is also saved as ``<path_stem>.png`` and ``.pdf``
    (atomically); the figure is returned either way.
    """
    conds = conditions or infer_conditions(curves["condition"])
    fig = _new_figure(4.0 * max(4, len(conds)), 4.2)
    axes = fig.subplots(1, len(conds), sharey=True)
    per_subject = subject_mean_cycles(curves)
    n_subjects = per_subject["subject"].nunique()
    for ax, cond in zip(axes, conds):
        _plain(ax)
        ax.set_title(conds.label(cond), fontsize=11, y=_TITLE_Y)
        if not (curves["condition"] == cond).any():
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
        ax.axhline(0.0, color="black", linewidth=0.6)
        for role in ("healthy", "impaired"):
            src = (
                per_subject
                if n_subjects > 1
                else curves.groupby(["trial", "cycle", "condition", "role", "phase"])[
                    "hip_flexion_deg"
                ]
                .mean()
                .reset_index()
            )
            sel = src[(src.condition == cond) & (src.role == role)]
            if sel.empty:
                continue
            g = sel.groupby("phase")["hip_flexion_deg"]
            mean, sd = g.mean(), g.std(ddof=1).fillna(0.0)
            x = 100.0 * mean.index.to_numpy()
            ax.plot(
                x, mean.to_numpy(), color=ROLE_COLOURS[role], linewidth=1.8, label=f"{role} side"
            )
            ax.fill_between(
                x,
                (mean - sd).to_numpy(),
                (mean + sd).to_numpy(),
                color=ROLE_COLOURS[role],
                alpha=0.22,
                linewidth=0,
            )
        ax.set_xlim(0, 100)
        ax.set_xticks([0, 25, 50, 75, 100])
        ax.set_xlabel(PHASE_AXIS_LABELS.get(phase_source, "gait phase (%)"), fontsize=9)
    axes[0].set_ylabel("hip flexion (deg), flexion +")
    handles, labels = axes[0].get_legend_handles_labels()
    spread = f"± SD over {n_subjects} subjects" if n_subjects > 1 else "± SD over cycles"
    fig.legend(
        handles,
        labels,
        loc="upper center",
        ncol=2,
        frameon=False,
        title=f"mean {spread}",
        title_fontsize=9,
        bbox_to_anchor=(0.5, 1.0),
    )
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.15, top=0.8, wspace=0.08)
    if path_stem is not None:
        save_figure(fig, path_stem)
    return fig


# --------------------------------------------------------------------------------------------
# A session over its episodes (the paper's Fig. 5a) and the BO landscapes (Fig. 5b)
# --------------------------------------------------------------------------------------------

PHASE_SHADES: dict[str, str] = {
    "S2-1": "#F4D9C6",
    "S2-2": "#D6EAF5",
    "S2-3": "#C5DDEE",
    "S2-4": "#E6E6E6",
    "S1": "#EEEEEE",
    "hil": "#D6EAF5",
}


def session_figure(
    trace: pd.DataFrame, *, title: str = "", path_stem: str | os.PathLike[str] | None = None
):
    """Evolution over the episodes of a session: gains, symmetry errors, assistance,
    participation (``trace``: :func:`gaitsym.analysis.metrics.episode_trace`, optionally with
    ``tau_hip_nm_per_kg``). Sub-sessions are shaded and labelled."""
    fig = _new_figure(11.0, 9.0)
    axes = fig.subplots(4, 1, sharex=True)
    x = trace["episode"].to_numpy()

    def shade(ax, labels: bool) -> None:
        for phase, grp in trace.groupby("protocol_phase", sort=False):
            a, b = grp["episode"].min() - 0.5, grp["episode"].max() + 0.5
            ax.axvspan(
                a,
                b,
                color=PHASE_SHADES.get(str(phase), "#EEEEEE"),
                alpha=0.6,
                linewidth=0,
                zorder=0,
            )
            ax.axvline(b, color="#999999", linewidth=0.6, zorder=0)
            if labels:
                ax.text(
                    (a + b) / 2,
                    1.02,
                    str(phase),
                    transform=ax.get_xaxis_transform(),
                    ha="center",
                    va="bottom",
                    fontsize=9,
                )

    ax = axes[0]
    shade(ax, True)
    # the gains act only when the controller assists (modes fixed / hil)
    active = (
        (trace["mode"] != "zero-impedance").to_numpy()
        if "mode" in trace.columns
        else np.ones(len(x), bool)
    )
    kt = np.where(active, trace["k_theta"].to_numpy(dtype=float), np.nan)
    kv = np.where(active, trace["k_varphi"].to_numpy(dtype=float), np.nan)
    ax.plot(x, kt, "o-", color="#0072B2", markersize=4, label="$K_\\theta$ (N m/deg)")
    ax.plot(x, kv, "s-", color="#009E73", markersize=4, label="$K_\\varphi$ (-)")
    ax.set_ylabel("control\nparameters")
    top = (
        np.nanmax(np.concatenate([kt, kv])) if np.isfinite(np.concatenate([kt, kv])).any() else 1.0
    )
    ax.set_ylim(0.0, 1.35 * top)
    ax.legend(loc="upper left", fontsize=8, frameon=False, ncol=2)

    ax = axes[1]
    shade(ax, False)
    ax.plot(
        x,
        trace["e_theta_fle_deg"],
        "o-",
        color="#D55E00",
        markersize=4,
        label="$e^\\theta_{fle}$ (deg)",
    )
    ax.plot(
        x,
        trace["e_theta_ex_deg"],
        "^-",
        color="#CC79A7",
        markersize=4,
        label="$e^\\theta_{ex}$ (deg)",
    )
    ax.set_ylabel("spatial error\n(deg)")
    ax2 = ax.twinx()
    ax2.plot(
        x,
        trace["e_varphi_fle_pct"],
        "o--",
        color="#E69F00",
        markersize=3,
        label="$e^\\varphi_{fle}$ (%)",
    )
    ax2.set_ylabel("temporal error\n(% cycle)")
    for a in (ax, ax2):
        lo, hi = a.get_ylim()
        a.set_ylim(lo, hi + 0.45 * (hi - lo))
    _twin_legend(ax, ax2, loc="upper left", fontsize=8, frameon=False, ncol=3)

    ax = axes[2]
    shade(ax, False)
    ax.plot(x, trace["f_mag_nm"], "o-", color="#0072B2", markersize=4, label="$F_{mag}$")
    ax.set_ylabel("assistance\n$F_{mag}$ (N m)")

    ax = axes[3]
    shade(ax, False)
    tau = trace["tau_hip_nm_per_kg"] if "tau_hip_nm_per_kg" in trace.columns else None
    if tau is not None and np.isfinite(tau.to_numpy(dtype=float)).any():
        ax.plot(
            x,
            tau,
            "o",
            color="#000000",
            markersize=5,
            label="peak hip flexion moment, impaired side (mocap trials)",
        )
        lo, hi = np.nanmin(tau.to_numpy(dtype=float)), np.nanmax(tau.to_numpy(dtype=float))
        pad = max(hi - lo, 0.05 * max(abs(hi), 1e-3))
        ax.set_ylim(lo - 0.15 * pad, hi + 0.6 * pad)
        ax.legend(loc="upper left", fontsize=8, frameon=False)
    else:
        ax.text(
            0.5,
            0.5,
            "no motion-capture trial with kinetics for these episodes",
            transform=ax.transAxes,
            ha="center",
            va="center",
            fontsize=9,
        )
    ax.set_ylabel("participation\n(N m/kg)")
    ax.set_xlabel("episode of the session (20 gait cycles each)")
    ax.set_xlim(x.min() - 0.5, x.max() + 0.5)
    for a in axes:
        a.spines["top"].set_visible(False)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.1, right=0.9, bottom=0.07, top=0.92, hspace=0.15)
    if path_stem is not None:
        save_figure(fig, path_stem)
    return fig


def landscape_figure(
    landscapes: Sequence[dict], *, title: str = "", path_stem: str | os.PathLike[str] | None = None
):
    """EI (left) and GP objective mean (right) over region A at chosen episodes
    (``landscapes``: :func:`gaitsym.analysis.study.session_landscapes`); dots = the evaluated gains,
    star = the next gains the optimiser chose."""
    n = len(landscapes)
    fig = _new_figure(12.0, 3.6 * n + 0.6)
    axes = np.atleast_2d(fig.subplots(n, 2, squeeze=False))
    for row, item in zip(axes, landscapes):
        ls = item["landscape"]
        for ax, column, label, cmap in (
            (row[0], "ei", "expected improvement", "viridis"),
            (row[1], "mean", "objective $O_{AAN}$ (GP mean)", "magma"),
        ):
            z = getattr(ls, column).T  # [k_varphi, k_theta]
            cs = ax.contourf(ls.k_theta, ls.k_varphi, z, levels=20, cmap=cmap)
            bar = fig.colorbar(
                cs, ax=ax, fraction=0.046, pad=0.03, format="%.2g" if column == "ei" else "%.2f"
            )
            bar.set_label(label, fontsize=8)
            bar.ax.tick_params(labelsize=7)
            ax.scatter(
                item["X"][:, 0],
                item["X"][:, 1],
                s=22,
                facecolor="white",
                edgecolor="black",
                linewidth=0.8,
                zorder=3,
                label="evaluated",
                clip_on=False,
            )
            if item.get("next") is not None:
                ax.scatter(
                    [item["next"][0]],
                    [item["next"][1]],
                    marker="*",
                    s=160,
                    color="#E69F00",
                    edgecolor="black",
                    linewidth=0.6,
                    zorder=4,
                    label="next",
                    clip_on=False,
                )
            ax.set_xlabel("$K_\\theta$ (N m/deg)")
            ax.set_ylabel("$K_\\varphi$ (-)")
            ax.set_title(
                f"HIL episode {item['episode']} ({len(item['y'])} observations): "
                f"{'EI' if column == 'ei' else 'objective'}",
                fontsize=9,
                y=_TITLE_Y,
            )
        row[0].legend(loc="lower left", fontsize=7, framealpha=0.8)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(
        left=0.07,
        right=0.95,
        bottom=0.06 if n > 1 else 0.14,
        top=0.93 if n > 1 else 0.85,
        hspace=0.5,
        wspace=0.4,
    )
    if path_stem is not None:
        save_figure(fig, path_stem)
    return fig


def objective_landscape_figure(
    frame: pd.DataFrame, *, title: str = "", path_stem: str | os.PathLike[str] | None = None
):
    """O_AAN and its three cost terms over a grid of region A, as measured by
    :func:`gaitsym.sim.calibration.objective_landscape` (one cell per walked grid point; the
    star marks the best objective).

    ``frame``: that function's table; ``title``: the figure's title (default none).
    ``path_stem``: when given, the figure is also saved as ``<path_stem>.png`` and ``.pdf``
    (atomically); the figure is returned either way."""
    kt = np.sort(frame.k_theta.unique())
    kv = np.sort(frame.k_varphi.unique())
    fig = _new_figure(10.0, 7.4)
    axes = fig.subplots(2, 2).ravel()
    best = frame.loc[frame.objective.idxmax()]
    for ax, column, label, cmap in zip(
        axes,
        ("objective", "cost_spatial", "cost_temporal", "cost_assistance"),
        (
            "objective $O_{AAN}$",
            "spatial cost $\\gamma_1 \\upsilon(e_\\theta)$",
            "temporal cost $\\gamma_2 \\upsilon(e_\\varphi)$",
            "assistance cost $\\gamma_3 F_{mag}$",
        ),
        ("magma", "viridis", "viridis", "viridis"),
    ):
        z = frame.pivot(index="k_varphi", columns="k_theta", values=column).loc[kv, kt].to_numpy()
        mesh = ax.pcolormesh(kt, kv, z, shading="nearest", cmap=cmap)
        bar = fig.colorbar(mesh, ax=ax, fraction=0.046, pad=0.03, format="%.2f")
        bar.set_label(label, fontsize=8)
        bar.ax.tick_params(labelsize=7)
        ax.scatter(
            [best.k_theta],
            [best.k_varphi],
            marker="*",
            s=160,
            color="#E69F00",
            edgecolor="black",
            linewidth=0.6,
            zorder=4,
        )
        ax.set_xlabel("$K_\\theta$ (N m/deg)")
        ax.set_ylabel("$K_\\varphi$ (-)")
        ax.set_title(label, fontsize=9, y=_TITLE_Y)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.08, right=0.95, bottom=0.08, top=0.9, hspace=0.4, wspace=0.4)
    if path_stem is not None:
        save_figure(fig, path_stem)
    return fig


# --------------------------------------------------------------------------------------------
# A replayed session: phase, torque and the BO trace
# --------------------------------------------------------------------------------------------


def replay_figure(
    ticks: pd.DataFrame,
    episodes: pd.DataFrame,
    *,
    window_s: tuple[float, float] | None = None,
    title: str = "",
    path_stem: str | os.PathLike[str] | None = None,
):
    """Three panels from a replayed log: the corrected phases varphi (eq. 14) of both legs
    and the torques tau_d (eq. 24) and tau_m (eq. 26) over ``window_s`` (default: the last
    10 s), and the BO trace per episode (objective O_AAN with the evaluated K_theta,
    K_varphi). ``ticks``: the replay table (``time_s`` and the TickOutput fields);
    ``episodes``: one row per episode (``index``, ``k_theta``, ``k_varphi``, ``objective``,
    ``phase``). ``title``: the figure's title (default none). ``path_stem``: when given, the figure is also saved as ``<path_stem>.png`` and ``.pdf``
    (atomically); the figure is returned either way."""
    fig = _new_figure(11.0, 8.5)
    axes = fig.subplots(3, 1)
    t = ticks["time_s"].to_numpy(dtype=float)
    if window_s is None:
        window_s = (max(t[0], t[-1] - 10.0), t[-1])
    sel = (t >= window_s[0]) & (t <= window_s[1])
    ax = axes[0]
    _plain(ax)
    for side, colour in (("left", "#0072B2"), ("right", "#D55E00")):
        ax.plot(
            t[sel],
            100.0 * ticks[f"varphi_{side}"].to_numpy()[sel],
            color=colour,
            linewidth=1.2,
            label=f"$\\varphi$ {side}",
        )
    ax.set_ylabel("corrected phase $\\varphi$ (%)")
    ax.set_ylim(0, 100)
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8, ncol=2, frameon=False)
    ax = axes[1]
    _plain(ax)
    ax.plot(
        t[sel],
        ticks["tau_d_nm"].to_numpy()[sel],
        color="#009E73",
        linewidth=1.4,
        label="$\\tau_d$ (desired)",
    )
    ax.plot(
        t[sel],
        ticks["tau_m_nm"].to_numpy()[sel],
        color="#000000",
        linewidth=0.9,
        alpha=0.8,
        label="$\\tau_m$ (motor command)",
    )
    ax.set_ylabel("torque (N m)")
    ax.set_xlabel("time since the first tick (s)")
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8, ncol=2, frameon=False)
    ax = axes[2]
    _plain(ax)
    if len(episodes):
        e = episodes["index"].to_numpy()
        ax.plot(
            e,
            episodes["objective"],
            "o-",
            color="#000000",
            markersize=4,
            label="objective $O_{AAN}$",
        )
        ax.set_ylabel("objective $O_{AAN}$")
        ax2 = ax.twinx()
        ax2.plot(
            e,
            episodes["k_theta"],
            "s--",
            color="#0072B2",
            markersize=3,
            label="$K_\\theta$ (N m/deg)",
        )
        ax2.plot(
            e, episodes["k_varphi"], "^--", color="#009E73", markersize=3, label="$K_\\varphi$ (-)"
        )
        ax2.set_ylabel("evaluated gains")
        _twin_legend(
            ax, ax2, loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8, ncol=3, frameon=False
        )
    else:
        ax.text(0.5, 0.5, "no finished episode in this log", transform=ax.transAxes, ha="center")
    ax.set_xlabel("HIL episode")
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.09, right=0.91, bottom=0.07, top=0.93, hspace=0.38)
    if path_stem is not None:
        save_figure(fig, path_stem)
    return fig


@dataclass(frozen=True)
class FigureSpec:
    """One figure to build and save: ``build(*args, **kwargs)`` returns the figure (one of this
    module's figure functions), saved as ``path_stem``.png and .pdf. ``cost``: its rendering
    time relative to the others (default 1), by which :func:`render_figures` shares the
    figures among its worker processes."""

    path_stem: Path
    build: Callable[..., Any]
    args: tuple[Any, ...] = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    cost: float = 1.0

    def render(self) -> list[tuple[Path, bytes]]:
        """The figure's files (PNG, PDF) as :func:`figure_files` gives them."""
        return figure_files(self.build(*self.args, **self.kwargs), self.path_stem)


def _render_all(specs: Sequence[FigureSpec]) -> list[list[tuple[Path, bytes]]]:
    return [spec.render() for spec in specs]


def share_by_cost(costs: Sequence[float], bins: int) -> list[list[int]]:
    """Indices of ``costs`` shared among at most ``bins`` groups of similar total cost: the
    costliest first, each to the group with the least so far (the first such group on ties),
    so that no long item starts last."""
    groups: list[list[int]] = [[] for _ in range(max(1, min(bins, len(costs))))]
    totals = [0.0] * len(groups)
    for i in sorted(range(len(costs)), key=lambda k: -costs[k]):  # stable: ties keep order
        g = totals.index(min(totals))
        groups[g].append(i)
        totals[g] += costs[i]
    return [g for g in groups if g]


def render_figures(
    specs: Sequence[FigureSpec], jobs: int = 1, meanwhile: Callable[[], None] | None = None
) -> list[list[tuple[Path, bytes]]]:
    """Build and render several figures: each one's ``(path, bytes)`` files, in the order of
    ``specs`` (the bytes do not depend on ``jobs``). Nothing is written.

    With ``jobs`` > 1 the figures are shared among that many worker processes by their
    :attr:`FigureSpec.cost` (:func:`share_by_cost`), one task each. ``meanwhile()`` runs in
    this process while they render (:func:`gaitsym.execution.run_tasks`).
    """
    specs = list(specs)
    from gaitsym.execution import run_tasks

    if jobs > 1:  # imported once here: forked workers inherit them
        import matplotlib.backends.backend_agg
        import matplotlib.figure  # noqa: F401

    groups = share_by_cost([s.cost for s in specs], jobs)
    outcomes = run_tasks(
        _render_all,
        [[specs[i] for i in g] for g in groups],
        jobs=max(1, min(jobs, len(groups))),
        raise_errors=True,
        meanwhile=meanwhile,
    )
    rendered: list[list[tuple[Path, bytes]]] = [[] for _ in specs]
    for g, outcome in zip(groups, outcomes):
        for i, files in zip(g, outcome.value):
            rendered[i] = files
    return rendered


def save_figures(specs: Sequence[FigureSpec], jobs: int = 1) -> list[Path]:
    """Build and save several figures (:func:`render_figures`), each as PNG and PDF written
    atomically; the files written, in the order of ``specs``."""
    return [write_bytes_atomic(p, data) for f in render_figures(specs, jobs) for p, data in f]
