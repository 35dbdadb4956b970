"""Exhaustive check of the compiled float32 arctangent against numpy's ``arctan2`` on this
machine (``belief.kernels.arctan2_f32``; the suite's ``tests/test_kernels.py`` checks a
sample): every float32 ``y`` (all 2^32 bit patterns) at fixed ``x``, every ``x`` at fixed
``y``, and random pairs over six decades, comparing bit patterns (NaN equal to NaN). Prints
one line per sweep and the total of differing elements; exits 1 if any differ. About 20
minutes on one core.

    python benchmarks/arctan2_exhaustive.py [--random 200000000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from multiseek.belief import kernels

CHUNK = 1 << 25
FIXED = (2.0, -2.0, -3.0, 0.5, 1.0, -7.5)


def differing(y: np.ndarray, x: np.ndarray) -> int:
    with np.errstate(invalid="ignore"):
        expected = np.arctan2(y, x)
    mine = kernels.arctan2_f32(y, x, np.empty_like(y))
    same_bits = mine.view(np.int32) == expected.view(np.int32)
    return int((~same_bits & ~(np.isnan(mine) & np.isnan(expected))).sum())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--random", type=int, default=200_000_000, help="random pairs")
    args = parser.parse_args()
    if not kernels.arctan2_matches_numpy():
        print("the probe finds the kernel unlike numpy's arctan2 here: the filter uses numpy's")
        return 0
    start, total = time.time(), 0
    for fixed in FIXED:
        for axis in ("y", "x"):
            bad = 0
            for lo in range(0, 1 << 32, CHUNK):
                sweep = np.arange(lo, lo + CHUNK, dtype=np.int64).astype(np.uint32)
                values = sweep.view(np.float32)
                other = np.full_like(values, fixed)
                bad += differing(values, other) if axis == "y" else differing(other, values)
            total += bad
            seconds = time.time() - start
            line = f"every {axis} at {fixed} of the other: {bad} differ ({seconds:.0f} s)"
            print(line, flush=True)
    rng = np.random.default_rng(1)
    bad, left = 0, args.random
    while left > 0:
        n = min(left, 20_000_000)
        y, x = (rng.standard_normal((2, n)) * 10.0 ** rng.uniform(-3, 3, (2, n))).astype(np.float32)
        bad += differing(y, x)
        left -= n
    total += bad
    print(f"{args.random} random pairs: {bad} differ ({time.time() - start:.0f} s)")
    print(f"total differing: {total}")
    return 1 if total else 0


if __name__ == "__main__":
    raise SystemExit(main())
