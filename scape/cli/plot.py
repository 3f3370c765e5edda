"""``scape-plot``: the paper's figures from one or more run directories, as PNG.

    scape-plot RUN_DIR... --out DIR

Runs are grouped by method (from their config.json); each group is drawn as the mean over its runs
(seeds) with the min-max spread shaded. Figures: success.png (evaluation task / safety / overall
success), exploration.png (the same during noisy exploration), force.png (estimated and ground-truth
force), stiffness.png (k and k_lim), q.png (mean Q), all over env steps; and, for runs evaluated
by ``scape-eval --json`` (eval.json), stiffness_contact.png: k / k_max over the steps of traced
evaluation episodes, the steps in contact with the object marked, one panel a method.
"""
from __future__ import annotations

import sys
from pathlib import Path

from scape.cli import arguments
from scape.cli.signals import command


class PlotError(Exception):
    pass


def _read_run(run: Path) -> tuple[str, dict]:
    from scape.run_dir import (CONFIG_JSON, METRICS_CSV, RunDirError, method_label,
                               metric_columns, read_config, read_metrics)

    if not (run / METRICS_CSV).is_file():
        raise PlotError(f"{run} has no metrics.csv (is it a scape-train run directory?)")
    try:
        rows = read_metrics(run)
        label = method_label(read_config(run)) if (run / CONFIG_JSON).exists() else run.name
    except RunDirError as error:
        raise PlotError(str(error)) from None
    if not rows:
        raise PlotError(f"{run / METRICS_CSV} has no rows yet")
    return label, metric_columns(rows)


FIGURES = {
    "success.png": ("evaluation (deterministic)", [("eval_task_success", "task"),
                                                    ("eval_safety_success", "safety"),
                                                    ("eval_overall_success", "overall")], "success rate"),
    "exploration.png": ("exploration (noisy)", [("explore_task_success", "task"),
                                                ("explore_safety_success", "safety"),
                                                ("explore_overall_success", "overall")], "success rate"),
    "force.png": ("force in evaluation", [("mean_force_est", "estimated"),
                                          ("mean_force_true", "ground truth")], "mean |force|"),
    "stiffness.png": ("stiffness in evaluation", [("mean_k", "k"), ("mean_k_lim", "k_lim")],
                      "stiffness (the task's units)"),
    "q.png": ("critic", [("mean_q", "mean Q(s, pi(s))")], "Q"),
}


def plot(runs: list[Path], out: Path) -> list[Path]:
    groups: dict[str, list[dict]] = {}
    for run in runs:            # every run read (and a bad one refused) before matplotlib loads
        label, cols = _read_run(run)
        groups.setdefault(label, []).append(cols)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (title, series, ylabel) in FIGURES.items():
        fig, axes = plt.subplots(1, len(series), figsize=(4.2 * len(series), 3.4), squeeze=False)
        for ax, (column, sub) in zip(axes[0], series):
            for (label, runs_cols), color in zip(groups.items(), plt.cm.tab10.colors):
                n = min(len(c["env_steps"]) for c in runs_cols)
                x = np.asarray(runs_cols[0]["env_steps"][:n])
                y = np.asarray([c.get(column, [np.nan] * n)[:n] for c in runs_cols], float)
                if not np.isfinite(y).any():
                    continue
                mean = np.nanmean(y, axis=0)
                ax.plot(x, mean, color=color, label=f"{label} (n={len(runs_cols)})")
                if len(runs_cols) > 1:
                    ax.fill_between(x, np.nanmin(y, axis=0), np.nanmax(y, axis=0), color=color,
                                    alpha=0.2, linewidth=0)
            ax.set_title(f"{sub}")
            ax.set_xlabel("env steps")
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            if "success" in column:
                ax.set_ylim(-0.03, 1.03)
        fig.suptitle(title)
        _legend_below(fig, axes[0])
        path = out / name
        _save_atomic(fig, path)
        plt.close(fig)
        written.append(path)
    contact = _stiffness_contact_figure(runs, out / "stiffness_contact.png")
    return written + ([contact] if contact else [])


def _stiffness_contact_figure(runs: list[Path], path: Path) -> Path | None:
    """k / k_max over the steps of the final evaluation's traced episodes (eval.json), free
    motion as lines, contact steps as dots; None when no run has traces."""
    import textwrap

    import matplotlib.pyplot as plt
    import numpy as np

    from scape.run_dir import read_eval

    groups: dict[str, list] = {}
    for run in runs:
        result = read_eval(run)
        if result is not None and result.traces:
            groups.setdefault(_read_run(run)[0], []).extend(result.traces)
    if not groups:
        return None
    fig, axes = plt.subplots(1, len(groups), figsize=(4.6 * len(groups), 3.4), squeeze=False)
    for ax, (label, traces) in zip(axes[0], groups.items()):
        for trace in traces:
            k, touching = np.asarray(trace["k"]), np.asarray(trace["contact"], bool)
            steps = np.arange(1, len(k) + 1)
            ax.plot(steps, k, color="tab:blue", alpha=0.25, linewidth=0.8)
            ax.plot(steps[touching], k[touching], ".", color="tab:red", markersize=2.5)
        ax.plot([], [], color="tab:blue", label="k / k_max")
        ax.plot([], [], ".", color="tab:red", label="in contact")
        ax.set_title("\n".join(textwrap.wrap(label, 60)) + f"\n{len(traces)} episodes", fontsize=7)
        ax.set_xlabel("step of the episode")
        ax.set_ylabel("k / k_max")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    fig.suptitle("stiffness in the final evaluation")
    _legend_below(fig, axes[0][:1])
    _save_atomic(fig, path)
    plt.close(fig)
    return path


def _legend_below(fig, axes) -> None:
    """One legend for the figure, under the panels, one line a run group: the method labels are
    long (docs/sweeps.md) and a legend inside a panel would cover the curves."""
    entries = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    width, height = fig.get_size_inches()
    legend_height = 0.18 * len(entries) + 0.15
    fig.set_size_inches(width, height + legend_height)
    if entries:
        fig.legend(list(entries.values()), list(entries), loc="lower center", fontsize=8,
                   frameon=False)
    fig.tight_layout(rect=(0.0, legend_height / (height + legend_height), 1.0, 1.0))


def _save_atomic(fig, path: Path) -> None:
    """The figure as PNG, through a temporary file: a stop never leaves half a PNG."""
    import os

    tmp = path.with_name(f".{path.name}.tmp")
    try:
        fig.savefig(tmp, dpi=110, format="png")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@command("scape-plot")
def main(argv: list[str] | None = None) -> int:
    p = arguments.Parser(prog="scape-plot", description="Plot SCAPE training curves.")
    p.add_argument("runs", nargs="+", type=arguments.input_dir, help="run directories written by scape-train")
    p.add_argument("--out", type=arguments.output_dir, default="figures",
                   help="output folder for the PNGs (made when missing; its figures are replaced)")
    args = p.parse_args(argv)
    try:
        written = plot(args.runs, args.out)
    except PlotError as error:
        print(f"scape-plot: error: {error}", file=sys.stderr)
        return 2
    print("wrote " + ", ".join(str(w) for w in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
