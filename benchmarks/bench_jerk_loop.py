"""The compiled closed loop with "I-jerk" (issue 11): its cost, and the other laws against a base commit.

Two figures, each side by side:

1. ``simulate(paper_simulation(m))`` (50 s, 5000 samples) for m = I and I-jerk in this checkout (the
   cost of the jerk law inside the compiled cascade);
2. with ``--base DIR`` (a checkout of the base commit, e.g. ``git worktree add /tmp/base-jerk
   d160499``): ``simulate(paper_simulation(m))`` in this checkout and in the base, for the laws the
   base has (default I), each in its own long-lived worker process (``PYTHONPATH=<checkout>/src``),
   alternating small batches so that a drift of the shared machine's speed hits both sides alike.
   Printed: the median per run of each side and the median of the per-round ratios new / base.

Times are the worker thread's CPU time (`time.thread_time`), not wall time: on a shared, oversubscribed
machine the wall time of a run also counts the time the thread waited for a core.

Run: ``.venv/bin/python benchmarks/bench_jerk_loop.py --base /tmp/base-jerk`` (``--quick``: few
rounds, a CI smoke run without ``--base``).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import _base
from _base import HERE, machine

WORKER = r"""
import sys, time
from velscale.sim import paper_simulation, simulate
cache = {}
for line in sys.stdin:
    method, n = line.split()
    sc = cache.get(method)
    if sc is None:
        sc = cache[method] = paper_simulation(method)
        simulate(sc); simulate(sc)  # compile or load the cache, warm up
    ts = []
    for _ in range(int(n)):
        t0 = time.thread_time(); simulate(sc); ts.append(time.thread_time() - t0)
    print(" ".join(repr(t) for t in ts), flush=True)
"""


class Worker(_base.Worker):
    """A process of one checkout that times ``simulate`` on request."""

    def __init__(self, tree: Path) -> None:
        super().__init__(tree, WORKER)

    def times(self, method: str, n: int) -> list[float]:
        """Thread CPU times of `n` runs of ``simulate(paper_simulation(method))``, s."""
        return [float(v) for v in self.ask(f"{method} {n}").split()]


def side_by_side(
    a: Worker, b: Worker, ma: str, mb: str, rounds: int, batch: int
) -> tuple[float, float, float]:
    """Median per run of a(ma), of b(mb), and the median of the per-round ratios a / b."""
    ta: list[float] = []
    tb: list[float] = []
    ratios = []
    for k in range(rounds):
        first, second = (a, b) if k % 2 == 0 else (b, a)  # alternate the order too
        r1 = first.times(ma if first is a else mb, batch)
        r2 = second.times(mb if second is b else ma, batch)
        xa, xb = (r1, r2) if first is a else (r2, r1)
        ta += xa
        tb += xb
        ratios.append(statistics.median(xa) / statistics.median(xb))
    return statistics.median(ta), statistics.median(tb), statistics.median(ratios)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=None, help="checkout of the base commit")
    ap.add_argument("--methods", default="I", help="comma-separated laws to compare with the base")
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--batch", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="4 rounds of 2 runs (CI smoke)")
    args = ap.parse_args(argv)
    rounds, batch = (4, 2) if args.quick else (args.rounds, args.batch)
    print(
        f"# compiled loop with I-jerk ({machine()}); "
        f"{rounds} rounds x {batch} runs, medians of thread CPU time per 50-s run\n"
    )
    new = Worker(HERE)
    try:
        jerk, one, ratio = side_by_side(new, new, "I-jerk", "I", rounds, batch)
        print("| run (this checkout) | median ms | / method I |\n|---|---:|---:|")
        print(f"| simulate(paper_simulation('I')) | {1e3 * one:.2f} | 1.000 |")
        print(f"| simulate(paper_simulation('I-jerk')) | {1e3 * jerk:.2f} | {ratio:.3f} |\n")
        if args.base is not None:
            base = Worker(args.base.resolve())
            try:
                print("| law | this checkout ms | base ms | new / base (median of rounds) |")
                print("|---|---:|---:|---:|")
                for m in args.methods.split(","):
                    tn, tb, r = side_by_side(new, base, m, m, rounds, batch)
                    print(f"| {m} | {1e3 * tn:.2f} | {1e3 * tb:.2f} | {r:.3f} |")
            finally:
                base.close()
    finally:
        new.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
