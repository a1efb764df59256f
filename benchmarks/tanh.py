"""The networks' tanh (``erl_lite.networks.tanh``: ``2 sigmoid(2x) - 1``) against ``torch.tanh``.

    python benchmarks/tanh.py [--repeats 200]

On the activations of one update of Algorithm 1 on the U-maze (the pi_low table: 270 states x 8
directions, 128 wide; phi's table: 270 x 128; a batch's V_low rows, ~1,500 x 128), one torch
thread, float32: milliseconds of the forward, of the forward and backward, and the ratios
``torch.tanh`` / ours (above 1: ours is faster), then the largest difference of the values.
Both backwards are torch's ``tanh_backward`` on the output.
"""
from __future__ import annotations

import argparse
import time

import torch

from erl_lite.networks import tanh


def best_ms(fn, repeats: int) -> float:
    """Median milliseconds of ``fn()`` over ``repeats`` calls, after one untimed call."""
    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return sorted(times)[len(times) // 2] * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    torch.set_num_threads(1)
    gen = torch.Generator().manual_seed(0)
    print(f"torch {torch.__version__}, {torch.backends.cpu.get_cpu_capability()}, 1 thread; "
          f"ms per call (median of {args.repeats})")
    for rows in (270, 1500, 2160, 3 * 2160):
        x = torch.randn(rows, 128, generator=gen) * 2
        g = torch.randn(rows, 128, generator=gen)
        xg = x.clone().requires_grad_()
        fwd = {name: best_ms(lambda f=f: f(x), args.repeats) for name, f in (("torch", torch.tanh), ("ours", tanh))}
        both = {name: best_ms(lambda f=f: torch.autograd.grad(f(xg), xg, g), args.repeats)
                for name, f in (("torch", torch.tanh), ("ours", tanh))}
        diff = (tanh(x) - torch.tanh(x)).abs().max().item()
        print(f"  [{rows:5d}, 128]  forward: torch {fwd['torch']:.3f}, ours {fwd['ours']:.3f} "
              f"-> {fwd['torch'] / fwd['ours']:.2f}x;  forward + backward: torch {both['torch']:.3f}, "
              f"ours {both['ours']:.3f} -> {both['torch'] / both['ours']:.2f}x;  max |difference| {diff:.1e}")


if __name__ == "__main__":
    main()
