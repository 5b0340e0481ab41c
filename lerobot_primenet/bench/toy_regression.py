"""The paper's 1-D regression experiment (section 4.1, table 1, appendix A figure).

An MLP with input [x, zeta] is fit to f1(x) = 1.5 x^5 + 2x + eps on x ~ U(0, 1). Both f1 and
f2(x) = 1.5 x^4 + 2x + eps fit the training region, but they part ways on [1, 2]. Which one the network
extrapolates to is decided by the priming variable zeta: 0 (no priming), x^4 or x^5.

    python eval/toy_regression.py                      # table 1 over 5 seeds + the learned-curve figure
    python eval/toy_regression.py --seeds=1 --epochs=500 --out=/tmp/toy

Writes ``table.md``, ``results.json`` and ``learned_curves.png`` to ``--out``
(default ``eval/results/toy_regression``).

Choices the paper leaves open: eps ~ N(0, 0.1^2) (std 0.1, which matches its in-distribution RMSE of
~0.1); the RMSEs are measured against noisy samples of f1 and f2 (as the paper defines them, eps
included) on 1000 test points per region; "two-layer MLP" = two hidden layers of 128 ReLU units;
full-batch Adam, lr 1e-3.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import draccus
import numpy as np
import pandas as pd
import torch
from torch import nn

from ..common.provenance import provenance
from ..common.tables import markdown_lines, mean_pm_std

ZETAS = {"0": lambda x: torch.zeros_like(x), "x^4": lambda x: x**4, "x^5": lambda x: x**5}
REGIONS = {"iid": (0.0, 1.0), "ood": (1.0, 2.0)}


def f1(x: torch.Tensor) -> torch.Tensor:
    return 1.5 * x**5 + 2 * x


def f2(x: torch.Tensor) -> torch.Tensor:
    return 1.5 * x**4 + 2 * x


@dataclass
class ToyArgs:
    seeds: int = 5  # independent repetitions (data, init)
    epochs: int = 3000  # full-batch Adam steps
    train_points: int = 1000  # the paper's 1000 training pairs
    test_points: int = 1000  # per region
    noise_std: float = 0.1  # eps ~ N(0, noise_std^2)
    hidden: int = 128  # width of the two hidden layers
    lr: float = 1e-3
    snapshot_epochs: tuple[int, ...] = (100, 300, 1000, 3000)  # learned curves drawn in the figure
    out: str = "eval/results/toy_regression"


def make_mlp(hidden: int) -> nn.Module:
    return nn.Sequential(
        nn.Linear(2, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1)
    )


def inputs(x: torch.Tensor, zeta: str) -> torch.Tensor:
    return torch.stack([x, ZETAS[zeta](x)], dim=-1)


def run_one(args: ToyArgs, zeta: str, seed: int, grid: torch.Tensor) -> tuple[dict, dict]:
    """Train one model; return its RMSEs per (region, reference) and its curves on ``grid`` at snapshots."""
    gen = torch.Generator().manual_seed(seed)
    x = torch.rand(args.train_points, generator=gen)
    y = f1(x) + args.noise_std * torch.randn(args.train_points, generator=gen)
    torch.manual_seed(seed)
    model = make_mlp(args.hidden)
    optimizer = torch.optim.Adam(model.parameters(), lr=args.lr)
    curves = {}
    for epoch in range(1, args.epochs + 1):
        loss = nn.functional.mse_loss(model(inputs(x, zeta)).squeeze(-1), y)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if epoch in args.snapshot_epochs:
            with torch.no_grad():
                curves[epoch] = model(inputs(grid, zeta)).squeeze(-1).tolist()
    rmse = {}
    with torch.no_grad():
        for region, (low, high) in REGIONS.items():
            xt = low + (high - low) * torch.rand(args.test_points, generator=gen)
            pred = model(inputs(xt, zeta)).squeeze(-1)
            for name, f in (("f1", f1), ("f2", f2)):
                target = f(xt) + args.noise_std * torch.randn(args.test_points, generator=gen)
                rmse[f"{region}_{name}"] = float(torch.sqrt(torch.mean((pred - target) ** 2)))
    return rmse, curves


def run(args: ToyArgs) -> dict:
    grid = torch.linspace(0, 2, 201)
    results, curves = {}, {}
    for zeta in ZETAS:
        per_seed = [run_one(args, zeta, seed, grid) for seed in range(args.seeds)]
        keys = per_seed[0][0].keys()
        results[zeta] = {
            k: {
                "mean": float(np.mean([r[k] for r, _ in per_seed])),
                "std": float(np.std([r[k] for r, _ in per_seed], ddof=1)) if args.seeds > 1 else None,
                "per_seed": [r[k] for r, _ in per_seed],
            }
            for k in keys
        }
        curves[zeta] = per_seed[0][1]
    return {"rmse": results, "curves": curves, "grid": grid.tolist()}


PAPER_TABLE_1 = {  # RMSE (I.I.D. f1, I.I.D. f2, O.O.D. f1, O.O.D. f2)
    "0": (0.101, 0.121, 18.126, 8.838),
    "x^4": (0.100, 0.122, 9.062, 0.258),
    "x^5": (0.100, 0.122, 0.243, 9.075),
}
RMSE_COLUMNS = {"iid_f1": "I.I.D. f1", "iid_f2": "I.I.D. f2", "ood_f1": "O.O.D. f1", "ood_f2": "O.O.D. f2"}


def table_markdown(rmse: dict, seeds: int) -> str:
    rows = [
        [zeta]
        + [
            f"{mean_pm_std(row[k]['mean'], row[k]['std'], 3)} ({paper})"
            for k, paper in zip(RMSE_COLUMNS, PAPER_TABLE_1[zeta], strict=True)
        ]
        for zeta, row in rmse.items()
    ]
    lines = [
        f"RMSE of the 1-D regression (mean ± std over {seeds} seeds; paper's table 1 in brackets)",
        "",
        *markdown_lines(pd.DataFrame(rows, columns=["zeta", *RMSE_COLUMNS.values()])),
    ]
    return "\n".join(lines) + "\n"


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = torch.tensor(result["grid"])
    fig, axes = plt.subplots(1, len(ZETAS), figsize=(4 * len(ZETAS), 3.4), sharey=True)
    for ax, (zeta, curves) in zip(axes, result["curves"].items(), strict=True):
        ax.plot(grid, f1(grid), "k-", lw=2, label="f1 = 1.5x^5 + 2x")
        ax.plot(grid, f2(grid), "k--", lw=2, label="f2 = 1.5x^4 + 2x")
        for epoch, curve in curves.items():
            ax.plot(grid, curve, lw=1.2, label=f"learned, epoch {epoch}")
        ax.axvspan(0, 1, color="0.92", zorder=0)
        ax.set_title(f"zeta = {zeta}")
        ax.set_xlabel("x  (grey: training region)")
        ax.set_ylim(-2, 60)
    axes[0].set_ylabel("y")
    axes[-1].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    args = draccus.parse(ToyArgs, args=argv)
    args.snapshot_epochs = tuple(e for e in args.snapshot_epochs if e <= args.epochs) or (args.epochs,)
    torch.set_num_threads(1)
    start = time.time()
    result = run(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {
        **provenance("python eval/toy_regression.py", argv),
        "wall_time_s": round(time.time() - start, 1),
        "args": asdict(args),
    }
    table = table_markdown(result["rmse"], args.seeds)
    (out / "table.md").write_text(
        table + f"\n`{meta['command']}` at commit {meta['commit']}, {meta['date']}\n"
    )
    (out / "results.json").write_text(json.dumps({**meta, "rmse": result["rmse"]}, indent=2))
    plot(result, out / "learned_curves.png")
    print(table)
    return result["rmse"]


if __name__ == "__main__":
    main()
