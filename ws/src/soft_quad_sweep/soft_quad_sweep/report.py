"""Sweep report: Table V-style stable region, classification, fastest gaits, heatmaps.

Two stability criteria (``make_report(criterion=...)``):

* ``trot`` (default when the rows carry the classification quantities, i.e.
  rows of the trial API's gait class, ``soft_quad_core.gait_class``): a trial
  is stable when it is classified ``trot`` -- diagonal pairs alternate, the
  body is off the ground, roll and pitch are bounded, the heels do not slide
  more than a bound, it advances. The paper's Table V is the region where the
  model *trots* (Sec. IV-C: low x_d "prompts a transition from trotting to
  crawling", low f fails "for lack of forward momentum"). The report
  classifies every row again from its stored quantities with the
  thresholds given (default ``gait_class.Thresholds()``), shows the
  distribution of each quantity over the grid before the thresholds
  (quantile table, histograms with the thresholds drawn in) and how many
  trials each threshold alone rejects.
* ``outcome``: the simulator's outcome is ``ok`` (did not fall, no
  NaN/explosion, no IK failure, ran the full duration) **and** the mean
  forward speed ``mean_speed_mps >= min_speed_mps`` (default 0.02 m/s). The
  trot report gives this region beside the trot region, so the effect of the
  criterion shows.

Stable region (Table V form): for each swept parameter, the smallest and
largest grid value that appears in at least one stable gait, plus per value
the fraction of its grid points that are stable (all points at that value
count, also those the gait library rejects as ``invalid``, e.g. when
D + delta_t f >= 1 leaves no swing phase).  The paper's region is not
defined more precisely than that; ours can have holes, which the per-value
fractions show.  Each bound is compared with Table V and every difference is
listed in ``report.md`` (section "Differences from Table V"); a bound of ours
at the grid's edge with the paper's bound beyond the grid is "not tested".

Agreement figure per parameter: the length of the overlap of our interval
[low, high] with Table V's, divided by the length of their union (1 = the
same interval, 0 = disjoint or no stable gait).
"""
from __future__ import annotations

import json
import math
from itertools import combinations
from pathlib import Path

import numpy as np

from soft_quad_core.constants import BODY_LENGTH_M

from . import paper
from .storage import read_results

DEFAULT_MIN_SPEED_MPS = 0.02
PARAM_ORDER = ["stride_radius_m", "duty_cycle", "x_d_m", "frequency_hz", "delta_t_s", "k",
               "turn_radius_m", "omega_d_rad"]


def stable_mask(df, min_speed_mps: float = DEFAULT_MIN_SPEED_MPS):
    speed = df["mean_speed_mps"].astype(float).fillna(-np.inf)
    return (df["outcome"] == "ok") & (speed >= float(min_speed_mps))


#: Quantities the trot criterion decides on (gait_class.classify), with the threshold that bounds
#: each: (column, what it is, display unit, scale from SI, Thresholds field, "min" | "max").
CLASS_QUANTITIES = [
    ("net_speed_mps", "net speed along the initial heading", "cm/s", 100.0, "min_net_speed_mps", "min"),
    ("slip_ratio", "heel slip per limb and cycle / ground spread 2 rho sin(pi D)", "-", 1.0,
     "max_slip_ratio", "max"),
    ("drag_fraction", "time with the body or >= 3 feet on the floor", "-", 1.0, "max_drag_fraction", "max"),
    ("diagonal_fraction", "time on a diagonal pair only (FR+BL or FL+BR)", "-", 1.0,
     "min_diagonal_fraction", "min"),
    ("diagonal_alternations_per_cycle", "changes of diagonal pair per gait cycle", "-", 1.0,
     "min_alternations_per_cycle", "min"),
    ("flight_fraction", "time with no foot on the floor", "-", 1.0, "max_flight_fraction", "max"),
    ("tilt_max_rad", "largest |roll| or |pitch|", "deg", 180.0 / math.pi, "max_tilt_rad", "max"),
]
#: Further quantities whose distribution the report shows (parts of the drag fraction).
SHOWN_QUANTITIES = [
    ("body_ground_fraction", "time with the body on the floor", "-", 1.0),
    ("three_feet_fraction", "time with three feet down", "-", 1.0),
    ("four_feet_fraction", "time with four feet down", "-", 1.0),
    ("other_pair_fraction", "time on a non-diagonal pair", "-", 1.0),
]
#: Run measures the report reads from the rows (``extra_json``) besides the classification quantities.
MEASURE_COLUMNS = ["peak_speed_mps", "peak_speed_60hz_mps", "peak_speed_bl_per_s", "net_speed_bl_per_s",
                   "path_length_speed_mps", "gait_class", "heel_slip_per_cycle_m"]
CRITERIA = ("auto", "trot", "outcome")
#: gait_class labels in the order the report's tables list them.
LABEL_ORDER = ("trot", "crawl", "slipping", "stalled", "irregular", "fell", "not_run")


def with_quantities(df):
    """``df`` with the classification quantities and run measures as columns (from ``extra_json``)."""
    want = [q[0] for q in CLASS_QUANTITIES if q[0] != "tilt_max_rad"] + [q[0] for q in SHOWN_QUANTITIES]
    want += MEASURE_COLUMNS
    missing = [c for c in want if c not in df]
    df = df.copy()
    if missing:
        extras = []
        for x in (df["extra_json"] if "extra_json" in df else [None] * len(df)):
            try:
                d = json.loads(x) if isinstance(x, str) and x else {}
            except ValueError:
                d = {}
            extras.append(d)
        for c in missing:
            df[c] = [e.get(c) for e in extras]
    for c in want:
        if c != "gait_class":
            df[c] = df[c].astype(float)
    df["tilt_max_rad"] = np.fmax(df["roll_max_rad"].astype(float), df["pitch_max_rad"].astype(float))
    return df


def has_classification(df) -> bool:
    """Do the rows carry the support quantities of the trial's gait class?"""
    return "diagonal_fraction" in df and bool(df["diagonal_fraction"].notna().any())


def classify_rows(df, thresholds=None):
    """gait_class.classify of every row (a Series of labels) from its stored quantities."""
    import pandas as pd

    from soft_quad_core.gait_class import classify
    cols = ["outcome", "fell", "net_speed_mps", "roll_max_rad", "pitch_max_rad"] + [
        q[0] for q in CLASS_QUANTITIES if q[0] not in ("net_speed_mps", "tilt_max_rad")]
    recs = df[cols].to_dict("records")
    for r in recs:
        r["fell"] = str(r.get("fell")).lower() in ("true", "1", "1.0")
    return pd.Series([classify(r, thresholds).label for r in recs], index=df.index)


def agreement(region: dict) -> dict:
    """Per Table V parameter: overlap of our [low, high] with the paper's over their union (0..1)."""
    out = {}
    for p, (lo, hi) in paper.TABLE_V.items():
        r = region.get(p)
        if r is None or r["low"] is None:
            out[p] = 0.0 if r is not None else None
            continue
        a, b = r["low"], r["high"]
        inter = max(0.0, min(b, hi) - max(a, lo))
        union = max(b, hi) - min(a, lo)
        out[p] = inter / union if union > 0 else (1.0 if math.isclose(a, lo) else 0.0)
    return out


def distribution_rows(df, ran, thresholds) -> list[dict]:
    """Quantiles of each classification quantity over the trials that ran, and what each threshold rejects."""
    rows = []
    qs = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
    for col, what, unit, scale, th, sense in CLASS_QUANTITIES + [q + (None, None) for q in SHOWN_QUANTITIES]:
        v = df.loc[ran, col].astype(float)
        v = v[np.isfinite(v)]
        row = {"quantity": col, "what": what, "unit": unit, "n": int(len(v)),
               "quantiles": [float(np.quantile(v, q)) * scale if len(v) else None for q in qs]}
        if th is not None:
            t = float(getattr(thresholds, th))
            row.update(threshold_field=th, threshold=t * scale, sense=sense,
                       rejects=int((v < t).sum() if sense == "min" else (v > t).sum()))
        rows.append(row)
    return rows


def distribution_figure(df, ran, thresholds, path: Path) -> str:
    """Histograms of the classification quantities over the trials that ran, thresholds as red lines."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    qs = CLASS_QUANTITIES + [q + (None, None) for q in SHOWN_QUANTITIES[:2]]
    ncol = 3
    nrow = math.ceil(len(qs) / ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=(14, 3.6 * nrow), constrained_layout=True)
    for ax, (col, what, unit, scale, th, _sense) in zip(axs.ravel(), qs):
        v = df.loc[ran, col].astype(float)
        v = v[np.isfinite(v)] * scale
        if col == "slip_ratio":
            v = v.clip(upper=5.0)
        ax.hist(v, bins=60, color="0.35")
        ax.set_yscale("log")
        if th is not None:
            ax.axvline(float(getattr(thresholds, th)) * scale, color="r", lw=2,
                       label=f"{th} = {float(getattr(thresholds, th)) * scale:.3g}")
            ax.legend(fontsize=9)
        ax.set_xlabel(f"{col} [{unit}]" + (" (clipped at 5)" if col == "slip_ratio" else ""), fontsize=10)
        ax.set_ylabel("trials", fontsize=10)
        ax.set_title(what, fontsize=10)
    for ax in axs.ravel()[len(qs):]:
        ax.axis("off")
    fig.suptitle(f"Classification quantities over the {int(ran.sum())} trials that ran (outcome ok or fell)",
                 fontsize=12)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return str(path)


def sensitivity(df, params, thresholds, dist, factors=(0.5, 1.0, 2.0)) -> dict:
    """The trot region with the most decisive threshold (the one that alone rejects the most trials)
    scaled by each of ``factors``: how much the region depends on that choice."""
    from dataclasses import replace

    cand = [d for d in dist if "threshold_field" in d]
    if not cand:
        return {}
    top = max(cand, key=lambda d: d["rejects"])
    name = top["threshold_field"]
    base = float(getattr(thresholds, name))
    out = {"threshold": name, "rows": []}
    for k in factors:
        th = replace(thresholds, **{name: base * k})
        st = classify_rows(df, th) == "trot"
        reg = stable_region(df, st, params)
        out["rows"].append({"value": base * k, "trots": int(st.sum()),
                            "region": {p: [reg[p]["low"], reg[p]["high"]] for p in params},
                            "agreement": agreement(reg)})
    return out


def swept_params(df) -> list[str]:
    return [c for c in PARAM_ORDER if c in df and df[c].dropna().nunique() > 1]


def _fmt(v, name=None):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.4g}"


def stable_region(df, stable, params) -> dict:
    out = {}
    for p in params:
        col = df[p].astype(float).round(10)
        vals = sorted(col.dropna().unique())
        per = {}
        for v in vals:
            m = col == v
            n = int(m.sum())
            per[float(v)] = {"n": n, "stable": int((stable & m).sum()),
                             "fraction": float((stable & m).sum() / n) if n else 0.0,
                             "ik_failed": int(((df["outcome"] == "ik_failed") & m).sum())}
        sv = sorted(col[stable].dropna().unique())
        out[p] = {"values": [float(v) for v in vals], "per_value": per,
                  "low": float(sv[0]) if sv else None, "high": float(sv[-1]) if sv else None,
                  "stable_values": [float(v) for v in sv]}
    return out


def compare_table_v(region: dict) -> list[dict]:
    """Every bound of our region that differs from the paper's Table V.

    A bound at the grid's edge whose Table V value lies beyond the grid is
    reported as "not tested" (the grid cannot tell where the region ends),
    not as a difference.
    """
    diffs = []
    for p, (lo, hi) in paper.TABLE_V.items():
        r = region.get(p)
        name = paper.LABELS[p][0]
        if r is None:
            diffs.append({"param": p, "what": "not swept", "paper": [lo, hi], "ours": None,
                          "text": f"{name}: not swept here (paper {lo:g}-{hi:g})"})
            continue
        if r["low"] is None:
            diffs.append({"param": p, "what": "no stable gait", "paper": [lo, hi], "ours": None,
                          "text": f"{name}: no stable value at all (paper {lo:g}-{hi:g})"})
            continue
        grid_lo, grid_hi = min(r["values"]), max(r["values"])
        for which, ours, theirs in (("low", r["low"], lo), ("high", r["high"], hi)):
            if not math.isclose(ours, theirs, rel_tol=1e-6, abs_tol=1e-9):
                edge = grid_lo if which == "low" else grid_hi
                beyond = theirs < grid_lo if which == "low" else theirs > grid_hi
                if beyond and math.isclose(ours, edge, rel_tol=1e-6, abs_tol=1e-9):
                    # stable up to the grid's edge, the paper's bound lies outside the grid:
                    # the grid cannot tell, so this is no difference
                    diffs.append({"param": p, "what": f"{which} not tested", "paper": theirs,
                                  "ours": ours, "paper_value_in_grid": False,
                                  "text": f"{name}: {which} bound not tested (stable up to the "
                                          f"grid's {which}est value {ours:g}; paper {theirs:g})"})
                    continue
                tested = theirs in [round(v, 10) for v in r["values"]] or any(
                    math.isclose(theirs, v, rel_tol=1e-6) for v in r["values"])
                diffs.append({"param": p, "what": which, "paper": theirs, "ours": ours,
                              "paper_value_in_grid": tested,
                              "text": f"{name}: {which} bound {ours:g} vs paper {theirs:g}"
                                      + ("" if tested else " (paper's bound is not a grid value)")})
        holes = [v for v in r["values"] if r["low"] <= v <= r["high"] and v not in r["stable_values"]]
        if holes:
            diffs.append({"param": p, "what": "holes", "paper": [lo, hi], "ours": holes,
                          "text": f"{name}: no stable gait at {', '.join(f'{v:g}' for v in holes)} "
                                  f"inside our region"})
    return diffs


def ik_differences(df) -> list[dict]:
    """The paper: IK failed only beyond the grid (rho > 10 cm, x_d > 11 cm,
    Sec. IV-C).  IK failures inside Table IV's ranges are a difference."""
    ik = df[df["outcome"] == "ik_failed"]
    inside = ik
    for p, (lo, hi) in paper.PAPER_RANGES.items():
        if p in ik:
            v = ik[p].astype(float)
            inside = inside[(v.loc[inside.index] >= lo - 1e-9) & (v.loc[inside.index] <= hi + 1e-9)]
    if not len(inside):
        return []
    parts = []
    for p in ("stride_radius_m", "x_d_m"):
        if p in inside:
            parts.append(f"{paper.LABELS[p][0]} in " + ", ".join(
                f"{v:g}" for v in sorted(inside[p].astype(float).round(10).unique())))
    return [{"param": "ik", "what": "ik_failed inside the grid", "paper": "only beyond rho 10 cm / x_d 11 cm",
             "ours": int(len(inside)),
             "text": f"IK failed for {len(inside)} gaits inside Table IV's ranges ({'; '.join(parts)}); "
                     f"the paper reports IK failures only beyond rho > 10 cm and x_d > 11 cm"}]


def heatmap(df, stable, a: str, b: str, path: Path, min_speed: float, speed_col: str = "mean_speed_mps",
            criterion_text: str | None = None, speed_text: str = "best stable speed") -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xa = df[a].astype(float).round(10)
    xb = df[b].astype(float).round(10)
    va, vb = sorted(xa.dropna().unique()), sorted(xb.dropna().unique())
    frac = np.full((len(vb), len(va)), np.nan)
    best = np.full((len(vb), len(va)), np.nan)
    speed = df[speed_col].astype(float)
    for i, y in enumerate(vb):
        for j, x in enumerate(va):
            m = (xa == x) & (xb == y)
            n = int(m.sum())
            if n:
                frac[i, j] = float((stable & m).sum()) / n
                s = speed[stable & m]
                if len(s):
                    best[i, j] = float(s.max())
    la, ua = paper.LABELS.get(a, (a, ""))
    lb, ub = paper.LABELS.get(b, (b, ""))
    best_cm = best * 100.0
    fig, axs = plt.subplots(1, 2, figsize=(13, 5.2), constrained_layout=True)
    panels = ((axs[0], frac, "fraction of gaits stable", "viridis", "fraction stable [-]", ".2f"),
              (axs[1], best_cm, speed_text, "magma", f"{speed_text} [cm/s]", ".1f"))
    for ax, data, title, cmap, cbar_label, spec in panels:
        im = ax.imshow(data, origin="lower", aspect="auto", cmap=cmap,
                       vmin=0 if cmap == "viridis" else None, vmax=1 if cmap == "viridis" else None)
        ax.set_xticks(range(len(va)), [_tick(v, a) for v in va], rotation=45, fontsize=10)
        ax.set_yticks(range(len(vb)), [_tick(v, b) for v in vb], fontsize=10)
        ax.set_xlabel(_axis_label(la, ua, a), fontsize=11)
        ax.set_ylabel(_axis_label(lb, ub, b), fontsize=11)
        ax.set_title(title, fontsize=12)
        top = np.nanmax(data) if np.isfinite(data).any() else 0.0
        fs = 10 if data.size <= 36 else 8
        for i in range(len(vb)):
            for j in range(len(va)):
                if np.isfinite(data[i, j]):
                    dark = data[i, j] < 0.5 * top if top > 0 else True
                    ax.text(j, i, format(data[i, j], spec), ha="center", va="center", fontsize=fs,
                            color="w" if dark else "k")
        cb = fig.colorbar(im, ax=ax)
        cb.set_label(cbar_label, fontsize=11)
    crit = criterion_text or f"stable = outcome ok and speed >= {100 * min_speed:g} cm/s"
    fig.suptitle(f"{la} vs {lb}, over all other parameters ({crit}; blank: no stable gait)", fontsize=12)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def engines_of(df) -> list[str]:
    """The simulator engines the rows were made with (``engine`` in ``extra_json``; older rows: pybullet)."""
    found = set()
    for x in df["extra_json"] if "extra_json" in df else []:
        engine = None
        if isinstance(x, str) and x:
            try:
                engine = json.loads(x).get("engine")
            except ValueError:
                pass
        found.add(engine or "pybullet")
    return sorted(found)


#: parameters shown in other units on the heatmaps' axes: name -> (unit, scale from SI)
AXIS_UNITS = {"stride_radius_m": ("cm", 100.0), "x_d_m": ("cm", 100.0), "turn_radius_m": ("cm", 100.0)}


def _tick(v: float, name: str) -> str:
    return f"{v * AXIS_UNITS.get(name, ('', 1.0))[1]:g}"


def _axis_label(label: str, unit: str, name: str) -> str:
    unit = AXIS_UNITS.get(name, (unit, 1.0))[0]
    return f"{label} [{unit}]" if unit else label


def make_report(results, outdir, min_speed_mps: float | None = None, top: int = 10,
                heatmaps: bool = True, confirm=None, criterion: str = "auto", thresholds=None,
                title: str | None = None, preamble: str | None = None) -> dict:
    """Write ``report.md``, ``report.json`` and ``heatmap_<a>__<b>.png`` to ``outdir``.

    ``criterion``: "trot", "outcome" or "auto" (trot when the rows carry the
    classification quantities; module docstring). ``thresholds``:
    ``soft_quad_core.gait_class.Thresholds`` of the trot criterion (default
    its defaults). ``confirm``: the result file of a confirmation stage
    (:mod:`soft_quad_sweep.two_stage`): the report then marks the gaits stable
    in both engines and writes ``confirmation.csv``. ``title`` / ``preamble``:
    the report's heading and a paragraph under it (how the results were made).
    """
    from soft_quad_core.gait_class import Thresholds

    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    min_speed = DEFAULT_MIN_SPEED_MPS if min_speed_mps is None else float(min_speed_mps)
    df = read_results(results)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    if len(df) == 0:
        raise ValueError(f"{results}: no result rows")
    df = with_quantities(df)
    if criterion == "auto":
        criterion = "trot" if has_classification(df) else "outcome"
    if criterion == "trot" and not has_classification(df):
        raise ValueError(f"{results}: the rows carry no gait-class quantities (made before the trial API "
                         "classified its runs?): use criterion 'outcome' or re-run the sweep")
    th = thresholds if thresholds is not None else Thresholds()
    outcome_stable = stable_mask(df, min_speed)
    params = swept_params(df)
    outcomes = df["outcome"].value_counts().to_dict()
    doc = {"results": str(results), "rows": int(len(df)), "criterion": criterion, "min_speed_mps": min_speed,
           "outcomes": {k: int(v) for k, v in outcomes.items()},
           "table_v": {k: list(v) for k, v in paper.TABLE_V.items()}}
    extra_md = {}
    if criterion == "trot":
        df["class"] = classify_rows(df, th)
        stable = df["class"] == "trot"
        ran = df["outcome"].isin(["ok", "fell"])
        dist = distribution_rows(df, ran, th)
        dist_png = distribution_figure(df, ran, th, out / "distributions.png")
        region_o = stable_region(df, outcome_stable, params)
        classes = df["class"].value_counts().to_dict()
        per_value = {p: {float(v): {k: int(n) for k, n in g["class"].value_counts().items()}
                         for v, g in df.groupby(df[p].astype(float).round(10))} for p in params}
        sens = sensitivity(df, params, th, dist)
        doc.update(sensitivity=sens, thresholds=th.to_dict(), classes={k: int(v) for k, v in classes.items()},
                   distributions=dist,
                   outcome_criterion={"stable": int(outcome_stable.sum()), "stable_region": region_o,
                                      "agreement": agreement(region_o)},
                   classes_per_value=per_value)
        extra_md.update(sens=sens, dist=dist, dist_png=Path(dist_png).name, region_o=region_o, classes=classes,
                        per_value=per_value, ran=int(ran.sum()))
        speed_col, speed_name = "net_speed_mps", "net speed"
        crit_text = "stable = classified trot (soft_quad_core.gait_class)"
    else:
        stable = outcome_stable
        speed_col, speed_name = "mean_speed_mps", "speed"
        crit_text = None
    region = stable_region(df, stable, params)
    diffs = compare_table_v(region)
    diffs += ik_differences(df)
    agree = agreement(region)

    st = df[stable].copy()
    st["speed"] = st[speed_col].astype(float)
    bl = st["speed_bl_per_s"].astype(float) if "speed_bl_per_s" in st else None
    st["bl_s"] = bl.where(bl.notna(), st["speed"] / BODY_LENGTH_M) if bl is not None else st["speed"] / BODY_LENGTH_M
    if criterion == "trot":
        st["bl_s"] = st["speed"] / BODY_LENGTH_M
    fastest = st.sort_values(["speed", "key"], ascending=[False, True]).head(top)
    pcols = params or [c for c in PARAM_ORDER if c in df and df[c].notna().any()]
    fast_rows = []
    for _, r in fastest.iterrows():
        row = {**{c: (None if _nan(r[c]) else float(r[c])) for c in pcols},
               "mean_speed_mps": None if _nan(r["mean_speed_mps"]) else float(r["mean_speed_mps"]),
               "speed_bl_per_s": float(r["bl_s"]), "key": r["key"]}
        if criterion == "trot":
            row.update({c: None if _nan(r[c]) else float(r[c])
                        for c in ("net_speed_mps", "peak_speed_mps", "peak_speed_60hz_mps", "path_length_speed_mps")})
        fast_rows.append(row)

    maps = []
    if heatmaps:
        for a, b in combinations(params, 2):
            maps.append(heatmap(df, stable, a, b, out / f"heatmap_{a}__{b}.png", min_speed, speed_col=speed_col,
                                criterion_text=crit_text, speed_text=f"best stable {speed_name}"))

    engines = engines_of(df)
    conf = None
    if confirm is not None:
        from .two_stage import confirmation_table
        table = confirmation_table(results, confirm, min_speed)
        table.to_csv(out / "confirmation.csv", index=False)
        cdf = read_results(confirm) if Path(confirm).exists() else df.iloc[0:0]
        conf = {"results": str(confirm), "engines": engines_of(cdf) if len(cdf) else [],
                "screen_stable": int(len(table)), "confirmed": int(table["confirmed"].sum()),
                "stable_in_both": int(table["stable_in_both"].sum()),
                "fastest": _confirm_rows(table.head(top), pcols)}
    md = _markdown(results, df, stable, params, region, diffs, outcomes, fast_rows, pcols, maps,
                   min_speed, engines, conf, criterion=criterion, th=th, agree=agree, extra=extra_md,
                   title=title, preamble=preamble)
    (out / "report.md").write_text(md)
    doc.update(engines=engines, stable=int(stable.sum()), stable_region=region, agreement=agree,
               differences=diffs, fastest=fast_rows, heatmaps=[Path(m).name for m in maps], confirmation=conf)
    (out / "report.json").write_text(json.dumps(doc, indent=2, sort_keys=True, default=float))
    doc["markdown"] = md
    return doc


def _nan(v):
    try:
        return v is None or not math.isfinite(float(v))
    except (TypeError, ValueError):
        return True


def _confirm_rows(table, pcols) -> list[dict]:
    return [{**{c: (None if _nan(r[c]) else float(r[c])) for c in pcols},
             "speed_screen_mps": float(r["speed_screen_mps"]), "outcome_confirm": r["outcome_confirm"],
             "speed_confirm_mps": None if _nan(r["speed_confirm_mps"]) else float(r["speed_confirm_mps"]),
             "stable_in_both": bool(r["stable_in_both"])} for _, r in table.iterrows()]


def _region_table(params, region, agree=None, what="stable") -> list[str]:
    hdr = "| parameter | tested values | " + f"{what} region (ours) | Table V |"
    hdr += " agreement |" if agree is not None else ""
    hdr += f" {what} fraction per value |"
    L = [hdr, "|---|---|---|---|" + ("---|" if agree is not None else "") + "---|"]
    for p in params:
        r = region[p]
        name, unit = paper.LABELS.get(p, (p, ""))
        tv = paper.TABLE_V.get(p)
        ours = "none" if r["low"] is None else _bounds_text(r, unit)
        fr = " ".join(f"{v:g}:{d['fraction']:.2f}" for v, d in r["per_value"].items())
        row = (f"| {name} (`{p}`) | {', '.join(f'{v:g}' for v in r['values'])} | {ours} | "
               f"{'-' if tv is None else f'{tv[0]:g} - {tv[1]:g} {unit}'} |")
        if agree is not None:
            a = agree.get(p)
            row += " - |" if a is None else f" {a:.2f} |"
        L.append(row + f" {fr} |")
    return L


def _bounds_text(r, unit) -> str:
    """'low - high unit', a bound at the grid's edge marked (the grid cannot tell what lies beyond)."""
    lo = f"{r['low']:g}" + (" (grid edge: lower not tested)" if math.isclose(r["low"], min(r["values"])) else "")
    hi = f"{r['high']:g}" + (" (grid edge: higher not tested)" if math.isclose(r["high"], max(r["values"])) else "")
    return f"{lo} - {hi} {unit}"


def _disagreement_lines(region, agree) -> list[str]:
    """Which parameters disagree with Table V, and by how much (in the parameter's unit and in grid steps)."""
    L = []
    for p, (lo, hi) in paper.TABLE_V.items():
        r = region.get(p)
        if r is None:
            continue
        name, unit = paper.LABELS.get(p, (p, ""))
        if r["low"] is None:
            L.append(f"- {name}: no trot at any value (Table V {lo:g} - {hi:g} {unit}); agreement 0")
            continue
        vals = r["values"]
        parts = []
        for which, ours, theirs in (("low", r["low"], lo), ("high", r["high"], hi)):
            if math.isclose(ours, theirs, rel_tol=1e-6, abs_tol=1e-9):
                continue
            steps = sum(1 for v in vals if min(ours, theirs) < v - 1e-9 and v < max(ours, theirs) - 1e-9)
            steps += 1 if any(math.isclose(theirs, v, rel_tol=1e-6) for v in vals) else 0.5
            d = ours - theirs
            parts.append(f"{which} bound {ours:g} vs {theirs:g} ({d:+.3g} {unit}, about {steps:g} grid "
                         f"step{'s' if steps != 1 else ''} {'wider' if (d < 0) == (which == 'low') else 'narrower'})")
        if parts:
            L.append(f"- {name} (agreement {agree[p]:.2f}): " + "; ".join(parts))
    return L or ["- none: every bound matches Table V"]


def _markdown(results, df, stable, params, region, diffs, outcomes, fast_rows, pcols, maps, min_speed,
              engines=(), conf=None, criterion="outcome", th=None, agree=None, extra=None, title=None,
              preamble=None):
    extra = extra or {}
    L = [title or f"# Sweep report: {results}", ""]
    if preamble:
        L += [preamble, ""]
    if engines:
        L += [f"Simulator engine: {', '.join(engines)}.", ""]
    if criterion == "trot":
        L.append(f"{len(df)} trials, **{int(stable.sum())} trots** (stable = classified `trot` by "
                 "`soft_quad_core.gait_class` with the thresholds below). Outcomes: "
                 + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())) + ". Classes: "
                 + ", ".join(f"{k} {v}" for k, v in sorted(extra["classes"].items())) + ".")
    else:
        L.append(f"{len(df)} trials, {int(stable.sum())} stable "
                 f"(outcome ok and mean speed >= {min_speed:g} m/s). Outcomes: "
                 + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())) + ".")
    if criterion == "trot":
        L += ["", "## The classification quantities over the grid (before the thresholds)", "",
              f"Over the {extra['ran']} trials that ran (outcome ok or fell; measured after the 0.5 s start "
              "blend, speeds over the whole 10 s), quantiles of each quantity the criterion uses; *rejects* = "
              "trials that threshold alone would reject (before the others are applied).", "",
              "| quantity | what | unit | min | 5 % | 25 % | median | 75 % | 95 % | max | threshold | rejects |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for d in extra["dist"]:
            q = " | ".join("-" if v is None else f"{v:.3g}" for v in d["quantiles"])
            t = (f"{'>=' if d['sense'] == 'min' else '<='} {d['threshold']:.3g} (`{d['threshold_field']}`) | "
                 f"{d['rejects']}") if "threshold" in d else "- | -"
            L.append(f"| `{d['quantity']}` | {d['what']} | {d['unit']} | {q} | {t} |")
        L += ["", f"![distributions]({extra['dist_png']})", "",
              "The thresholds and why each has its value: `soft_quad_core.gait_class` (module docstring and "
              "`Thresholds`). The labels are tested in the order not_run, fell, stalled, slipping, crawl, "
              "trot, irregular; the first that holds wins.", ""]
        L += ["## Stable region under the trot criterion, beside Table V", "",
              "Agreement = overlap of our interval with Table V's over their union (1 = the same interval).",
              ""]
        L += _region_table(params, region, agree, "trot")
        L += ["", "### Where the trot region and Table V disagree, and by how much", ""]
        L += _disagreement_lines(region, agree)
        sens = extra.get("sens") or {}
        if sens.get("rows"):
            tv = [p for p in params if p in paper.TABLE_V]
            L += ["", f"### How the region depends on the most decisive threshold (`{sens['threshold']}`)", "",
                  "The threshold that alone rejects the most trials, at half, once and twice its value "
                  "(the others unchanged); region low - high and agreement per parameter:", "",
                  "| value | trots | " + " | ".join(paper.LABELS.get(p, (p,))[0] for p in tv) + " |",
                  "|---|---|" + "---|" * len(tv)]
            for r in sens["rows"]:
                cells = []
                for p in tv:
                    lo, hi = r["region"][p]
                    a = r["agreement"].get(p)
                    cells.append("none" if lo is None else f"{lo:g} - {hi:g} ({a:.2f})")
                L.append(f"| {r['value']:.3g} | {r['trots']} | " + " | ".join(cells) + " |")
        ro = extra["region_o"]
        L += ["", "### The outcome criterion, for comparison", "",
              f"Stable = outcome ok and mean forward speed >= {min_speed:g} m/s: "
              f"{int(stable_mask(df, min_speed).sum())} gaits.", ""]
        L += _region_table(params, ro, agreement(ro), "stable")
        L += ["", "### Classes per parameter value", "",
              "| parameter | value | " + " | ".join(LABEL_ORDER) + " |",
              "|---|---|" + "---|" * len(LABEL_ORDER)]
        for p in params:
            for v, c in extra["per_value"][p].items():
                L.append(f"| {paper.LABELS.get(p, (p,))[0]} | {v:g} | "
                         + " | ".join(str(c.get(k, 0)) for k in LABEL_ORDER) + " |")
    else:
        L += ["", "## Stable region (Table V form)", ""]
        L += _region_table(params, region)
    L += ["", "## Differences from Table V", ""]
    if diffs:
        L += [f"- {d['text']}" for d in diffs]
    else:
        L.append("- none: every bound matches Table V")
    bad = df[~df["outcome"].isin(["ok"])]
    if len(bad):
        L += ["", "## Why trials were not ok (most common reasons)", ""]
        reasons = (bad["outcome"] + ": " + bad["message"].fillna("").astype(str)
                   .str.replace(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", regex=True).str.slice(0, 110))
        for r, n in reasons.value_counts().head(8).items():
            L.append(f"- {n} x `{r}`")
    ik = df[df["outcome"] == "ik_failed"]
    if len(ik):
        L += ["", f"## Inverse-kinematics failures ({len(ik)})", ""]
        for p in params:
            c = ik[p].astype(float).round(10).value_counts().sort_index()
            L.append(f"- {paper.LABELS.get(p, (p,))[0]}: " + ", ".join(f"{v:g}: {n}" for v, n in c.items()))
    if criterion == "trot":
        L += ["", f"## Fastest trots by net speed (top {len(fast_rows)})", "",
              "Net speed = displacement along the initial heading / 10 s; peak speed = the largest body-centre "
              "speed over a 1/30 s window (a 30 fps video's frame period; Table VI's measure) and over 1/60 s; "
              "path-length speed = the path traced at 1/30 s / 10 s (soft_quad_core.measures).", ""]
    else:
        L += ["", f"## Fastest stable gaits (top {len(fast_rows)})", ""]
    if fast_rows:
        hdr = [paper.LABELS.get(c, (c,))[0] for c in pcols]
        if criterion == "trot":
            L.append("| " + " | ".join(hdr + ["net speed [cm/s]", "net [BL/s]", "peak speed 1/30 s [cm/s]",
                                              "peak 1/60 s [cm/s]", "path-length speed [cm/s]", "key"]) + " |")
            L.append("|" + "---|" * (len(hdr) + 6))
            for r in fast_rows:
                L.append("| " + " | ".join(_fmt(r[c]) for c in pcols)
                         + f" | {100 * r['net_speed_mps']:.1f} | {r['speed_bl_per_s']:.2f} | "
                         + " | ".join("-" if r[c] is None else f"{100 * r[c]:.1f}"
                                      for c in ("peak_speed_mps", "peak_speed_60hz_mps", "path_length_speed_mps"))
                         + f" | `{r['key']}` |")
        else:
            L.append("| " + " | ".join(hdr + ["speed [m/s]", "speed [BL/s]", "key"]) + " |")
            L.append("|" + "---|" * (len(hdr) + 3))
            for r in fast_rows:
                L.append("| " + " | ".join(_fmt(r[c]) for c in pcols)
                         + f" | {r['mean_speed_mps']:.3f} | {r['speed_bl_per_s']:.2f} | `{r['key']}` |")
    else:
        L.append("no stable gait")
    if conf is not None:
        eng = ", ".join(conf["engines"]) or "the confirmation engine"
        n, k, b = conf["screen_stable"], conf["confirmed"], conf["stable_in_both"]
        L += ["", f"## Confirmed in {eng}", "",
              f"{n} gaits stable here; {k} re-run in {eng} (`{conf['results']}`); "
              f"**{b} stable in both**" + (f" ({100.0 * b / k:.0f} % of those re-run)." if k else "."),
              "", f"Fastest screened stable gaits (top {len(conf['fastest'])}); stable in both = "
              "stable (same criterion) in both engines:", ""]
        if conf["fastest"]:
            hdr = [paper.LABELS.get(c, (c,))[0] for c in pcols]
            L.append("| " + " | ".join(hdr + ["speed here [m/s]", f"{eng} outcome", f"{eng} speed [m/s]",
                                              "stable in both"]) + " |")
            L.append("|" + "---|" * (len(hdr) + 4))
            for r in conf["fastest"]:
                vc = "-" if r["speed_confirm_mps"] is None else f"{r['speed_confirm_mps']:.3f}"
                L.append("| " + " | ".join(_fmt(r[c]) for c in pcols)
                         + f" | {r['speed_screen_mps']:.3f} | {r['outcome_confirm'] or 'not run'} | {vc} | "
                         + ("**yes**" if r["stable_in_both"] else "no") + " |")
    if maps:
        L += ["", "## Heatmaps", ""]
        L += [f"![{Path(m).stem}]({Path(m).name})" for m in maps]
    L.append("")
    return "\n".join(L)
