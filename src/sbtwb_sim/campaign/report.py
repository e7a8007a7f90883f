"""A campaign's results: ``summary.json``, ``report.md`` with PNG figures, the worst runs' ``.rrd``.

Per controller: the probability of each outcome with its Wilson 95 % interval, the quantiles of
every summary figure, the parameters that matter most (Spearman's rank correlation, see
:mod:`sbtwb_sim.campaign.stats`), the outcome against the two that matter most, and the
distributions of the maximum tilt and the maximum |U|. The worst runs (failures first, then the
largest maximum tilt) are simulated again, in full, into one Rerun recording.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from .. import recording
from ..formatting import fmt
from ..loop import simulate
from ..physics.registry import model_kind
from ..plotting import pyplot, save_png
from ..sim.config import SimConfig
from ..task.result import OUTCOMES, RunResult
from .runner import CampaignRun
from .stats import FAILURES, importance, quantiles, wilson_interval

__all__ = ["FIGURES", "summarize", "worst_runs", "write_figures", "write_recording", "write_report"]

#: The summary figures whose quantiles are reported (the numeric fields of ``sbtwb run --json``).
FIGURES = (
    "max_abs_tilt_deg",
    "settling_time_s",
    "max_abs_voltage_v",
    "saturated_fraction",
    "final_wheel_speed_rad_s",
    "energy_j",
)
#: Worst first: an outcome not listed (a newer one) ranks with ``upright``.
_SEVERITY = {"diverged": 4, "fell": 3, "upright": 2, "drifting": 1, "balanced": 0}
_DPI = 90
"""Resolution of the report's figures [dots per inch]."""
_COLOURS = {
    "balanced": "tab:green",
    "drifting": "tab:olive",
    "upright": "tab:blue",
    "fell": "tab:red",
    "diverged": "black",
}


def _colour(outcome: str) -> str:
    return _COLOURS.get(outcome, "tab:purple")


def _columns(table: Any) -> dict[str, list[Any]]:
    return {name: table[name].to_pylist() for name in table.column_names}


def _rows_of(columns: dict[str, list[Any]], controller: str) -> list[int]:
    return [i for i, c in enumerate(columns["controller"]) if c == controller]


def _proportion(k: int, n: int) -> dict[str, Any]:
    low, high = wilson_interval(k, n)
    return {"count": k, "probability": k / n, "wilson95": [low, high]}


def summarize(run: CampaignRun) -> dict[str, Any]:
    """The document of ``summary.json`` (and of ``sbtwb campaign --json``)."""
    campaign = run.campaign
    cols = _columns(run.table)
    # A seed's value means nothing: seeds are not ranked.
    ranked = [d.key for d in campaign.distributions if d.kind != "seed"]
    per: dict[str, Any] = {}
    for name, _ in run.systems:
        rows = _rows_of(cols, name)
        n = len(rows)
        outcomes = [cols["outcome"][i] for i in rows]
        entry: dict[str, Any] = {"runs": n}
        entry["outcomes"] = {o: _proportion(outcomes.count(o), n) for o in OUTCOMES}
        entry["failure"] = _proportion(sum(o in FAILURES for o in outcomes), n)
        entry["quantiles"] = {
            f: quantiles([cols[f][i] for i in rows]) for f in FIGURES if f in cols
        }
        entry["importance"] = importance(
            {k: [cols[k][i] for i in rows] for k in ranked},
            outcomes,
            [cols["max_abs_tilt_deg"][i] for i in rows],
        )
        per[name] = entry
    return {
        "campaign": campaign.name,
        "description": campaign.description,
        "file": campaign.file,
        "scenario": campaign.scenario.name,
        "samples": len(run.samples),
        "sampler": campaign.sampler,
        "seed": campaign.seed,
        "controllers": [name for name, _ in run.systems],
        "distributions": [_describe(d) for d in campaign.distributions],
        "runs": len(run.table),
        "computed_runs": run.computed,
        "reused_runs": run.reused,
        "executor": run.executor,
        "workers": run.workers,
        "wall_s": run.wall_s,
        "invocations": run.invocations,
        "per_controller": per,
    }


def _describe(dist: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"key": dist.key, "dist": dist.kind}
    for name in ("low", "high", "mean", "std"):
        value = getattr(dist, name)
        if not math.isnan(value):
            out[name] = value
    if dist.kind == "choice":
        out["values"] = list(dist.values)
        if dist.weights:
            out["weights"] = list(dist.weights)
    return out


def _badness(cols: dict[str, list[Any]], i: int) -> tuple[Any, ...]:
    """Sort key, worst first: the outcome's severity; among failures the earliest (fewest
    physics steps before the fall), among the others the largest max |theta|; then the sample."""
    outcome = cols["outcome"][i]
    if outcome in FAILURES:
        second = float(cols["physics_steps"][i] or 0)
    else:
        second = -(cols["max_abs_tilt_deg"][i] or 0.0)
    return (-_SEVERITY.get(outcome, 2), second, cols["sample"][i])


def worst_runs(run: CampaignRun, count: int) -> list[dict[str, Any]]:
    """Per controller the ``count`` worst rows: failures first (the earliest first), then the
    largest max |theta|."""
    cols = _columns(run.table)
    out = []
    for name, _ in run.systems:
        rows = _rows_of(cols, name)
        rows.sort(key=lambda i: _badness(cols, i))
        for i in rows[:count]:
            out.append(
                {
                    "controller": name,
                    "sample": cols["sample"][i],
                    "outcome": cols["outcome"][i],
                    "max_abs_tilt_deg": cols["max_abs_tilt_deg"][i],
                    "physics_steps": cols["physics_steps"][i],
                }
            )
    return out


def _rerun(run: CampaignRun, w: dict[str, Any]) -> tuple[RunResult, SimConfig, Any, Any]:
    """One worst run simulated again with its own sample: the result, its configuration, its
    controller and the picture of its bicycle (its own parameters and configuration)."""
    i = w["sample"]
    config, params = run.samples.configs[i], run.samples.params[i]
    system = dict(run.systems)[w["controller"]]
    result = simulate(config, system, name=w["controller"], params=params)
    return result, config, system, model_kind(config.loop.model).picture(params, config)


def write_recording(run: CampaignRun, worst: Sequence[dict[str, Any]], path: Path) -> list[bool]:
    """Simulate the worst runs again, in full, into one ``.rrd``; returns per run whether the
    outcome and max |theta| equal the campaign's row: a batch of one through the same kernel,
    which gives a bicycle the same numbers in a batch of any size.

    Each run's bicycle is drawn from the parameters and configuration it was simulated with
    (its sample's), not from the base scenario's.
    """
    results, names, configs, controllers, models, same = [], [], [], [], [], []
    for w in worst:
        result, config, system, model = _rerun(run, w)
        results.append(result)
        names.append(f"{w['controller']}_sample_{w['sample']}")
        configs.append(config)
        controllers.append(system)
        models.append(model)
        tilt = w["max_abs_tilt_deg"]
        same.append(result.outcome == w["outcome"] and result.max_abs_tilt_deg == tilt)
    if results:
        recording.write_recording(
            path,
            run.campaign.scenario,
            results,
            models=models,
            names=names,
            configs=configs,
            controllers=controllers,
        )
    return same


def _outcomes_figure(run: CampaignRun, per: dict[str, Any], names: list[str]) -> Any:
    """Outcome probabilities per controller with their Wilson 95 % intervals."""
    fig, ax = plt.subplots(figsize=(max(6.0, 1.3 * len(names) + 2), 4.0))
    width = 0.8 / len(OUTCOMES)
    x = np.arange(len(names))
    for j, outcome in enumerate(OUTCOMES):
        p = np.array([per[c]["outcomes"][outcome]["probability"] for c in names])
        lo = np.array([per[c]["outcomes"][outcome]["wilson95"][0] for c in names])
        hi = np.array([per[c]["outcomes"][outcome]["wilson95"][1] for c in names])
        ax.bar(
            x + (j - (len(OUTCOMES) - 1) / 2) * width,
            p,
            width,
            yerr=[p - lo, hi - p],
            capsize=3,
            label=outcome,
            color=_colour(outcome),
        )
    ax.set_xticks(x, names, rotation=20)
    ax.set_ylim(0, 1)
    ax.set_ylabel("probability (Wilson 95 % interval)")
    ax.set_title(f"{run.campaign.name}: outcome per controller, {len(run.samples)} samples")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _importance_figure(per: dict[str, Any], names: list[str], keys: list[str]) -> Any:
    """Spearman's rho per parameter and controller (hatched: of the distance from the median)."""
    fig, ax = plt.subplots(figsize=(7.0, 0.3 * len(keys) * max(1.0, len(names) / 3) + 1.5))
    height = 0.8 / len(names)
    y = np.arange(len(keys))
    for j, c in enumerate(names):
        ranking = {r["key"]: r for r in per[c]["importance"]["ranking"]}
        values = [ranking[k]["rho"] if ranking[k]["rho"] is not None else 0.0 for k in keys]
        bars = ax.barh(y + (j - (len(names) - 1) / 2) * height, values, height, label=c)
        for bar, k in zip(bars, keys, strict=True):
            if ranking[k].get("form") == "distance_from_median":
                bar.set_hatch("//")
    ax.set_yticks(y, keys)
    ax.axvline(0, color="grey", lw=0.5)
    ax.set_xlim(-1, 1)
    ax.set_xlabel(
        "Spearman rho with failure (or max |theta|); hatched: of |x - median|", fontsize=8
    )
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _outcome_map_figure(
    cols: dict[str, list[Any]], per: dict[str, Any], names: list[str], keys: list[str]
) -> Any:
    """Per controller, each run's outcome against the two parameters that matter most."""
    ncols = min(3, len(names))
    nrows = math.ceil(len(names) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.8 * ncols, 3.3 * nrows), squeeze=False)
    for ax in axes.flat[len(names) :]:
        ax.set_visible(False)
    for ax, c in zip(axes.flat, names, strict=False):
        ranking = [r["key"] for r in per[c]["importance"]["ranking"] if r["rho"] is not None]
        pair = (ranking + [k for k in keys if k not in ranking])[:2]
        rows = _rows_of(cols, c)
        for outcome in OUTCOMES:
            sel = [i for i in rows if cols["outcome"][i] == outcome]
            if sel:
                ax.scatter(
                    [cols[pair[0]][i] for i in sel],
                    [cols[pair[1]][i] for i in sel],
                    s=4,
                    color=_colour(outcome),
                    label=outcome,
                )
        ax.set_xlabel(pair[0])
        ax.set_ylabel(pair[1])
        ax.set_title(c, fontsize=9)
        ax.legend(fontsize=6, markerscale=2)
    fig.tight_layout()
    return fig


def _distributions_figure(cols: dict[str, list[Any]], names: list[str]) -> Any:
    """Histograms of the maximum tilt and the maximum |U| per controller."""
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 3.6))
    for ax, figure, label in (
        (axes[0], "max_abs_tilt_deg", "max |theta| [deg]"),
        (axes[1], "max_abs_voltage_v", "max |U| [V]"),
    ):
        for c in names:
            values = np.array(
                [cols[figure][i] for i in _rows_of(cols, c) if cols[figure][i] is not None],
                dtype=float,
            )
            if values.size:
                ax.hist(values, bins=40, histtype="step", label=c)
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def write_figures(run: CampaignRun, summary: dict[str, Any], folder: Path) -> list[Path]:
    """The report's PNG figures, in ``folder``; returns their paths."""
    pyplot()  # the file-only backend
    folder.mkdir(parents=True, exist_ok=True)
    cols = _columns(run.table)
    names = [name for name, _ in run.systems]
    per = summary["per_controller"]
    keys = [d.key for d in run.campaign.distributions if d.kind != "seed"]
    paths = [save_png(_outcomes_figure(run, per, names), folder / "outcomes.png", dpi=_DPI)]
    if keys:
        paths.append(
            save_png(_importance_figure(per, names, keys), folder / "importance.png", dpi=_DPI)
        )
    if len(keys) >= 2:
        paths.append(
            save_png(
                _outcome_map_figure(cols, per, names, keys), folder / "outcome_map.png", dpi=_DPI
            )
        )
    paths.append(
        save_png(_distributions_figure(cols, names), folder / "distributions.png", dpi=_DPI)
    )
    return paths


def _ranked(r: dict[str, Any]) -> str:
    form = " (distance from the median)" if r.get("form") == "distance_from_median" else ""
    return f"`{r['key']}`{form} {r['rho']:+.3f}"


def _uncertainties(summary: dict[str, Any]) -> list[str]:
    """The table of the sampled keys and their distributions."""
    out = ["## Uncertainties", "", "| key | distribution |", "|---|---|"]
    for d in summary["distributions"]:
        params = ", ".join(f"{k} = {v}" for k, v in d.items() if k not in ("key", "dist"))
        out.append(f"| `{d['key']}` | {d['dist']}{' (' + params + ')' if params else ''} |")
    if not summary["distributions"]:
        out.append("| (none) | every sample is the base scenario |")
    return out


def _outcomes(per: dict[str, Any], names: list[str]) -> list[str]:
    """The table of each controller's outcome probabilities with their Wilson intervals."""
    out = [
        "",
        "## Outcomes",
        "",
        "Probability of each outcome with its Wilson 95 % score interval (see Method).",
        "",
        "| controller | " + " | ".join(OUTCOMES) + " | failure (fell or diverged) |",
        "|---|" + "---|" * (len(OUTCOMES) + 1),
    ]
    for name in names:
        cells = []
        for o in (*OUTCOMES, "failure"):
            e = per[name]["failure"] if o == "failure" else per[name]["outcomes"][o]
            lo, hi = e["wilson95"]
            cells.append(f"{e['probability']:.3f} [{lo:.3f}, {hi:.3f}] ({e['count']})")
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    return out


def _quantile_tables(per: dict[str, Any], names: list[str]) -> list[str]:
    """One table of quantiles per summary figure."""
    out = ["", "![outcomes](figures/outcomes.png)", "", "## Figures of the runs", ""]
    out += ["Quantiles (5 / 25 / 50 / 75 / 95 %) over the runs where the figure exists.", ""]
    for figure in FIGURES:
        out += [f"**{figure}**", "", "| controller | q05 | q25 | q50 | q75 | q95 | runs |"]
        out.append("|---|---|---|---|---|---|---|")
        for name in names:
            q = per[name]["quantiles"].get(figure)
            if q is None:
                continue
            cells = [fmt(q[k], 3) for k in ("q05", "q25", "q50", "q75", "q95")]
            out.append(f"| {name} | " + " | ".join(cells) + f" | {q['count']} |")
        out.append("")
    return out


def _what_matters(per: dict[str, Any], names: list[str], figures: Sequence[Path]) -> list[str]:
    """The three parameters that matter most per controller, and their figures."""
    out = ["![distributions](figures/distributions.png)", "", "## What matters most", ""]
    out += [
        "Spearman's rank correlation rho of each parameter with the failure indicator (1 for "
        "fell or diverged), or with max |theta| for a controller where no run or every run "
        "failed, taken for the value itself or for its distance from the median "
        "(`|x - median|`, e.g. a push of either sign), whichever is stronger. Ranked by |rho|; "
        "the sign is the direction (rho > 0: larger values, more failures or tilt).",
        "",
        "| controller | target | " + " | ".join(f"#{i + 1}" for i in range(3)) + " |",
        "|---|---|---|---|---|",
    ]
    for name in names:
        imp = per[name]["importance"]
        top = [r for r in imp["ranking"] if r["rho"] is not None][:3]
        cells = [_ranked(r) for r in top] + ["-"] * (3 - len(top))
        out.append(f"| {name} | {imp['target']} | " + " | ".join(cells) + " |")
    out += [""]
    for path in figures:
        if path.name in ("importance.png", "outcome_map.png"):
            out += [f"![{path.stem}](figures/{path.name})", ""]
    return out


def _worst(worst: Sequence[dict[str, Any]], recording: str | None) -> list[str]:
    """The table of the worst runs and where their recording is."""
    out = ["## Worst runs", ""]
    if recording:
        out += [
            f"Simulated again in full into `{recording}` (open it with `rerun {recording}`).",
            "",
        ]
    out += [
        "Failures first, the earliest fall first; then the largest max |theta|.",
        "",
        "| controller | sample | outcome | max abs tilt [deg] | physics steps |",
        "|---|---|---|---|---|",
    ]
    for w in worst:
        out.append(
            f"| {w['controller']} | {w['sample']} | {w['outcome']} | "
            f"{fmt(w['max_abs_tilt_deg'], 3, fixed=True)} | {w['physics_steps']} |"
        )
    return out


def _method(summary: dict[str, Any]) -> list[str]:
    """How the samples were drawn and the statistics computed; the command and invocations."""
    out = [
        "",
        "## Method",
        "",
        "- Samples: the unit hypercube filled by the sampler (scipy.stats.qmc scrambled Sobol, "
        "Latin hypercube, or numpy's generator), each column mapped through its distribution's "
        "inverse CDF (normal: truncated to its bounds); `seed` distributions give every sample "
        "its own seed from numpy's SeedSequence((campaign seed, key position, sample)).",
        "- Each run is `sbtwb run`'s simulation of the base scenario with the sample's values; "
        "its outcome and figures are those of `sbtwb run --json`, bit for bit.",
        "- Reproducible exactly for one version of the code, statistically across versions: "
        "near the fall boundary a run can hinge on one quantised IMU reading, so a change in "
        "the last bit of the arithmetic (another evaluation order) can move a reading by one "
        "LSB and the run onto another path, like another noise draw (campaigns/README.md).",
        "- Wilson score interval for k of n at z = 1.96: centre (p + z^2/2n) / (1 + z^2/n), "
        "half-width z / (1 + z^2/n) sqrt(p (1 - p) / n + z^2 / 4n^2).",
        "",
        f"Command: `{summary.get('command', '')}`.",
        "",
    ]
    for k, inv in enumerate(summary.get("invocations", [])):
        out.append(
            f"- invocation {k + 1}: {inv['computed_runs']} runs computed by the "
            f"{inv['executor']} executor ({inv['workers']} workers) in {inv['wall_s']:.1f} s wall"
            + (" (stopped: interrupted or a worker died)" if inv.get("stopped") else "")
        )
    out.append("")
    return out


def write_report(
    run: CampaignRun,
    summary: dict[str, Any],
    figures: Sequence[Path],
    worst: Sequence[dict[str, Any]],
    recording: str | None,
) -> str:
    """The text of ``report.md`` (figures referenced relative to the report's folder)."""
    c = run.campaign
    per = summary["per_controller"]
    names = [name for name, _ in run.systems]
    out = [f"# Campaign {c.name}", ""]
    if c.description:
        out += [c.description, ""]
    out += [
        f"Base scenario `{c.scenario.name}` ({c.scenario.description}); "
        f"{len(run.samples)} samples ({c.sampler} sampler, seed {c.seed}) x "
        f"{len(names)} controllers = {len(run.table)} runs of {c.scenario.config.duration_s:g} s.",
        "",
    ]
    out += _uncertainties(summary)
    out += _outcomes(per, names)
    out += _quantile_tables(per, names)
    out += _what_matters(per, names, figures)
    out += _worst(worst, recording)
    out += _method(summary)
    return "\n".join(out)
