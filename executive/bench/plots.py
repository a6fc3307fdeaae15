"""``plots/rates.png``: CR and SR per method and object count, mean ± standard deviation and every run."""

from __future__ import annotations

from pathlib import Path

from executive.bench.table import METHOD_LABELS, aggregate, group

PLOTS_DIR = "plots"
RATES_FILE = "rates.png"


def plot_rates(records: list[dict], out_dir: str | Path) -> Path:
    """Two panels (CR, SR): a bar per method and object count (mean, error bar = sample std) with each
    run as a dot; written to ``out_dir/plots/rates.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    path = Path(out_dir) / PLOTS_DIR / RATES_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = aggregate(records)
    counts = [n for n in rows if n is not None]
    groups = list(group(records))
    with_scorer = len({s for _, s in groups}) > 1
    width = 0.8 / max(len(groups), 1)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    colors = plt.get_cmap("tab10")
    for ax, field, title in ((axes[0], "completion_rate", "Completion rate (CR)"), (axes[1], "success_rate", "Success rate (SR)")):
        for gi, (method, scorer) in enumerate(groups):
            xs, means, stds = [], [], []
            for ci, n in enumerate(counts):
                runs = [r for r in records if int(r["objects"]) == n and r["method"] == method and r["scorer"] == scorer]
                if not runs:
                    continue
                values = np.array([100.0 * r[field] for r in runs])
                x = ci + (gi - (len(groups) - 1) / 2) * width
                xs.append(x)
                means.append(values.mean())
                stds.append(values.std(ddof=1) if len(values) > 1 else 0.0)
                ax.scatter(np.full(len(values), x), values, s=10, color="black", zorder=3)
            label = METHOD_LABELS.get(method, method) + (f" [{scorer}]" if with_scorer else "")
            ax.bar(xs, means, width * 0.9, yerr=stds, capsize=3, color=colors(gi), label=label, alpha=0.85)
        ax.set_xticks(range(len(counts)), [f"{n} objects" for n in counts])
        ax.set_title(title)
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("% (mean ± std over runs; dots: runs)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=max(len(groups), 1), fontsize=9, frameon=False)
    backends = ", ".join(sorted({r["backend"] for r in records}))
    fig.suptitle(f"Clearing benchmark, {len(records)} runs ({backends} backend)")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
