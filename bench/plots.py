"""The report's plots (matplotlib, Agg backend), drawn from the summary tables.

Each function takes a long-schema DataFrame and returns PNG bytes (or None
when there is nothing to draw), so the report writes them atomically.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

MARKERS = {"nominal": "o", "random": "^"}


def figure_png(fig) -> bytes:
    """The figure as PNG bytes (closed afterwards), for an atomic write by the caller."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()


def timing_vs_batch(timing: pd.DataFrame, robot: str) -> bytes | None:
    """Per-configuration median time of batched FK and Jacobian vs batch size N, per library."""
    rows = timing[(timing["robot"] == robot) & (timing["metric"] == "time_per_config_median")
                  & (timing["status"] == "ok") & timing["operation"].isin(["fk_batch", "jacobian_batch"])]
    if rows.empty:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, operation, title in zip(axes, ("fk_batch", "jacobian_batch"), ("FK (both soles)", "Jacobian (left sole)")):
        part = rows[rows["operation"] == operation]
        for library, group in part.groupby("library", sort=True):
            group = group.assign(n=group["setting"].astype(int)).sort_values("n")
            loop = (group["note"] == "python loop").all()
            ax.plot(group["n"], group["value"] * 1e6, marker="o", linestyle="--" if loop else "-",
                    label=library + (" (loop)" if loop else ""))
        ax.set(xscale="log", yscale="log", xlabel="batch size N", title=f"{robot}: {title}")
        ax.grid(True, which="both", alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8)
    axes[0].set_ylabel("median time per configuration [µs]")
    fig.tight_layout()
    return figure_png(fig)


def ik_success_vs_time(summary: pd.DataFrame, robot: str, profile: str, workload: str = "reachable") -> bytes | None:
    """IK success rate vs median solve time, one point per library/method and start policy."""
    rows = summary[(summary["robot"] == robot) & (summary["setting"] == profile)
                   & (summary["workload"] == workload) & (summary["status"] == "ok")]
    wide = rows.pivot_table(index=["library", "method", "start_policy"], columns="metric", values="value",
                            aggfunc="first")
    if wide.empty or not {"success_rate", "time_median"} <= set(wide.columns):
        return None
    fig, ax = plt.subplots(figsize=(10, 4.8))
    colors = {}
    for (library, method, policy), row in wide.iterrows():
        label = f"{library}/{method}"
        color = colors.setdefault(label, f"C{len(colors) % 10}")
        ax.scatter(row["time_median"] * 1e3, row["success_rate"], marker=MARKERS.get(policy, "s"), color=color,
                   s=50, label=f"{label} ({policy} start)")
    ax.set(xscale="log", xlabel="median time per solve [ms]", ylabel="success [%] (independent FK check)",
           title=f"{robot}: IK on {workload} targets, {profile} tolerances", ylim=(-5, 105))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return figure_png(fig)
