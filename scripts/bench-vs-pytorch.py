#!/usr/bin/env python3
"""The learning benches of l2d2 beside their PyTorch reference, in one run, with the ratios.

Runs the PyTorch version of each learning bench (same shapes, same data sizes, one CPU
thread, Adam as the paper's code used it), then `cargo bench -p l2d2 --bench learning`
on the same machine, reads criterion's estimates and prints one table:

    python3 scripts/bench-vs-pytorch.py            # both, then the table
    python3 scripts/bench-vs-pytorch.py --json     # the same as JSON
    python3 scripts/bench-vs-pytorch.py --no-cargo # reuse the last `cargo bench` results

Needs PyTorch (`pip install torch`; any recent version, CPU is enough). A ratio below 1 means
l2d2 is faster. Both sides are timed on this machine in this run, so the comparison does not
depend on figures from another day.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CRITERION = ROOT / "target" / "criterion"

# (label, criterion id, PyTorch function name); the ids follow engine/app/benches/learning.rs.
BENCHES = [
    ("train the 5-net mapping ensemble (2-32-32-3, 6,000 points, batch 600), 1,000 steps",
     "train_1000_steps/mapping_ensemble_5x_2-32-32-3_batch600", "mapping_ensemble"),
    ("  PyTorch side: one mapping net (the paper's code trains one at a time)",
     "train_1000_steps/mapping_ensemble_5x_2-32-32-3_batch600", "mapping_one"),
    ("train the policy (16-128x4-7, batch 600), 1,000 steps",
     "train_1000_steps/policy_16-128x4-7_batch600", "policy_train"),
    ("policy forward, batch 1, one net", "policy_forward_batch1", "forward_one"),
    ("policy forward, batch 1, 5-net ensemble (f32)", "policy_forward_batch1_ensemble5", "forward_five"),
    ("policy forward, batch 1, 5-net ensemble (l2d2: f16 weights)",
     "policy_forward_batch1_ensemble5_f16", "forward_five"),
]


def torch_benches(repeats: int) -> dict[str, float]:
    """Seconds per iteration of each PyTorch reference (median of `repeats`)."""
    import torch

    torch.set_num_threads(1)
    torch.manual_seed(0)

    def ensemble_params(k: int, widths: list[int]) -> list[torch.Tensor]:
        params = []
        for i, o in zip(widths, widths[1:]):
            w = torch.empty(k, i, o)
            bound = (6.0 / (i + o)) ** 0.5
            torch.nn.init.uniform_(w, -bound, bound)
            params += [w.requires_grad_(), torch.zeros(k, 1, o, requires_grad=True)]
        return params

    def forward(params: list[torch.Tensor], x: torch.Tensor) -> torch.Tensor:
        n = len(params) // 2
        for layer in range(n):
            x = torch.baddbmm(params[2 * layer + 1], x, params[2 * layer])
            if layer + 1 < n:
                x = torch.relu(x)
        return x

    def train(k: int, widths: list[int], outputs_mse: int, bce_weight: float) -> float:
        rows = 6000
        x_all = torch.randn(rows, widths[0])
        y_all = torch.randn(rows, widths[-1])
        params = ensemble_params(k, widths)
        # PyTorch's default epsilon (1e-8); l2d2 sets the same.
        opt = torch.optim.Adam(params, lr=1e-3, eps=1e-8)
        bce = torch.nn.BCEWithLogitsLoss()

        def run() -> None:
            for _ in range(1000):
                idx = torch.randint(0, rows, (k, 600))
                x, y = x_all[idx], y_all[idx]
                out = forward(params, x)
                loss = torch.mean((out[..., :outputs_mse] - y[..., :outputs_mse]) ** 2)
                if outputs_mse < widths[-1]:
                    loss = loss + bce_weight * bce(out[..., outputs_mse:], y[..., outputs_mse:].sigmoid())
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()

        return timed(run, max(1, repeats // 5))

    def forward_batch1(k: int) -> float:
        params = [p.detach() for p in ensemble_params(k, [16, 128, 128, 128, 128, 7])]
        inputs = torch.randn(64, k, 1, 16)
        n = 2000

        def run() -> None:
            with torch.inference_mode():
                for i in range(n):
                    forward(params, inputs[i % 64]).mean(0)

        return timed(run, repeats) / n

    return {
        "mapping_ensemble": train(5, [2, 32, 32, 3], 3, 0.0),
        "mapping_one": train(1, [2, 32, 32, 3], 3, 0.0),
        "policy_train": train(1, [16, 128, 128, 128, 128, 7], 6, 2.0),
        "forward_one": forward_batch1(1),
        "forward_five": forward_batch1(5),
    }


def timed(run, repeats: int) -> float:
    run()  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        run()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def criterion_seconds(bench_id: str) -> float | None:
    path = CRITERION / bench_id / "new" / "estimates.json"
    try:
        return json.loads(path.read_text())["median"]["point_estimate"] * 1e-9
    except (OSError, KeyError, ValueError):
        return None


def pretty(seconds: float | None) -> str:
    if seconds is None:
        return "-"
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds / 1e-9:.3g} ns"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the table as JSON")
    parser.add_argument("--no-cargo", action="store_true", help="reuse the last cargo bench results")
    parser.add_argument("--repeats", type=int, default=10, help="PyTorch repeats per bench (median)")
    args = parser.parse_args()

    try:
        import torch
    except ImportError:
        print("PyTorch is not installed: `pip install torch` (CPU is enough), then run again.", file=sys.stderr)
        return 2

    print(f"PyTorch {torch.__version__}, one thread ...", file=sys.stderr)
    reference = torch_benches(args.repeats)
    if not args.no_cargo:
        print("cargo bench -p l2d2 --bench learning ...", file=sys.stderr)
        filt = "train_1000_steps|policy_forward"
        done = subprocess.run(
            ["cargo", "bench", "-p", "l2d2", "--bench", "learning", "--", filt],
            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        )
        if done.returncode != 0:
            print(done.stderr[-4000:], file=sys.stderr)
            print(f"cargo bench failed (exit {done.returncode})", file=sys.stderr)
            return 1

    rows = []
    for label, bench_id, ref in BENCHES:
        ours, theirs = criterion_seconds(bench_id), reference[ref]
        rows.append({
            "bench": label,
            "l2d2_s": ours,
            "pytorch_s": theirs,
            "ratio": ours / theirs if ours is not None and theirs else None,
        })
    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    if args.json:
        print(json.dumps({"machine": machine, "pytorch": torch.__version__, "rows": rows}, indent=2))
        return 0
    print(f"\nmachine: {machine}; PyTorch {torch.__version__}, one thread; ratio = l2d2 / PyTorch\n")
    print(f"| {'bench':<84} | {'l2d2':>9} | {'PyTorch':>9} | ratio |")
    print(f"|{'-' * 86}|{'-' * 11}|{'-' * 11}|-------|")
    for r in rows:
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.2f}"
        print(f"| {r['bench']:<84} | {pretty(r['l2d2_s']):>9} | {pretty(r['pytorch_s']):>9} | {ratio:>5} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
