"""Report files a person looks at: JSON summaries, PNG plots, usage deltas."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from uri_core.llm.cache import USAGE_FIELDS


def write_json(path: Path, obj: Any) -> None:
    """Write atomically: a reader never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=str))
    os.replace(tmp, path)


def introspected_checkpoints(workspace: Path) -> list[str] | None:
    """The checkpoint files reports/introspect.json names (inside the workspace), or None without the report."""
    found = workspace / "reports" / "introspect.json"
    if not found.exists():
        return None
    return [str(workspace / p) for p in json.loads(found.read_text())["checkpoints"]]


def usage_delta(before: list[dict[str, Any]], after: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (stage, role, model), what the usage ledger gained between two readings."""
    old = {(r["stage"], r["role"], r["model"]): r for r in before}
    out = []
    for row in after:
        prev = old.get((row["stage"], row["role"], row["model"]), {})
        delta = {f: row[f] - prev.get(f, 0) for f in USAGE_FIELDS}
        if any(delta.values()):
            out.append({"stage": row["stage"], "role": row["role"], "model": row["model"],
                        **{f: (round(v, 6) if f == "cost" else int(v)) for f, v in delta.items()}})
    return out


def totals(rows: list[dict[str, Any]]) -> dict[str, float]:
    return {f: sum(r.get(f, 0) for r in rows) for f in USAGE_FIELDS}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_aggregation(counts: dict[str, list[int]], path: Path) -> None:
    plt = _pyplot()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for kind, series in counts.items():
        ax.plot(range(len(series)), series, marker="o", label=kind)
    ax.set_xlabel("aggregation round")
    ax.set_ylabel("knowledge pieces")
    ax.set_title("Knowledge aggregation")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_evaluation(rows: list[dict[str, Any]], path: Path) -> None:
    """Grouped bars: net win rate of each policy against each opponent."""
    plt = _pyplot()
    path.parent.mkdir(parents=True, exist_ok=True)
    opponents = list(dict.fromkeys(r["opponent"] for r in rows))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    net = {(r["policy"], r["opponent"]): r["net"] for r in rows}
    width = 0.8 / max(1, len(policies))
    fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(opponents)), 4))
    for i, policy in enumerate(policies):
        xs = [j + i * width for j in range(len(opponents))]
        ax.bar(xs, [net.get((policy, o), 0.0) for o in opponents], width=width, label=policy)
    ax.set_xticks([j + width * (len(policies) - 1) / 2 for j in range(len(opponents))], opponents)
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_ylabel("net win rate (win - loss)")
    ax.set_ylim(-1, 1)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_tsne(imaginary: Any, uncertainty: Any, real: Any, path: Path, seed: int = 0, max_points: int = 1500) -> None:
    """Paper figure 6: imaginary states (split at the median uncertainty) beside real states, by t-SNE."""
    import numpy as np
    from sklearn.manifold import TSNE

    rng = np.random.default_rng(seed)
    take = rng.permutation(len(imaginary))[:max_points]
    imag, unc = np.asarray(imaginary)[take], np.asarray(uncertainty)[take]
    real = np.asarray(real)[rng.permutation(len(real))[:max_points]]
    points = np.concatenate([imag, real])
    emb = TSNE(n_components=2, init="pca", random_state=seed, perplexity=min(30, len(points) - 1)).fit_transform(points)
    low = unc <= np.median(unc)
    e_imag, e_real = emb[: len(imag)], emb[len(imag):]
    plt = _pyplot()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.scatter(*e_real.T, s=6, c="tab:gray", alpha=0.5, label="real states")
    ax.scatter(*e_imag[low].T, s=6, c="tab:blue", alpha=0.6, label="imaginary, lower half of uncertainty")
    ax.scatter(*e_imag[~low].T, s=6, c="tab:red", alpha=0.6, label="imaginary, upper half of uncertainty")
    ax.set_title("Imaginary and real states (t-SNE)")
    ax.legend(fontsize=7)
    ax.set_xticks([])
    ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
