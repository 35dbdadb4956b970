"""Exhaustive check of the compiled ports of numpy's float32 ``log``, ``exp``, ``cos`` and
``sin`` (``belief.kernels``: the Box-Muller noise's ``log``/``cos``/``sin`` and the relative
weights' ``exp``) against numpy's own loops on this machine, comparing bit patterns (NaN equal
to NaN): every float32 of each range below, which holds every input the filter gives them
(radii in (0, 1], angles in [0, 2 pi), relative log-weights in [-87, 0]). Prints one line per
range and the total of differing elements; exits 1 if any differ. About two minutes on one
core; the suite's ``tests/test_kernels.py`` checks a sample.

    python benchmarks/transcendentals_exhaustive.py
"""

from __future__ import annotations

import time

import numpy as np

from multiseek.belief import kernels

CHUNK = 1 << 24


def _bits(value: float) -> int:
    return int(np.float32(value).view(np.uint32))


#: (name, ufunc's index in ``kernels.TRANSCENDENTALS``, first and last bit pattern, sign bit)
RANGES = (
    ("log, every positive float (denormals, +inf)", 0, 1, _bits(np.inf), False),
    ("log, zero and every negative float", 0, 0, _bits(np.inf), True),
    ("exp, every float in [0, 88.8]", 1, 0, _bits(88.8), False),
    ("exp, every float in [-104, 0]", 1, 0, _bits(104.0), True),
    ("cos, every float in [0, 1000]", 2, 0, _bits(1000.0), False),
    ("cos, every float in [-1000, 0]", 2, 0, _bits(1000.0), True),
    ("sin, every float in [0, 1000]", 3, 0, _bits(1000.0), False),
    ("sin, every float in [-1000, 0]", 3, 0, _bits(1000.0), True),
)


def differing(which: int, x: np.ndarray) -> int:
    with np.errstate(all="ignore"):
        expected = kernels.TRANSCENDENTALS[which](x)
    mine = np.empty_like(x)
    kernels.get()["transcendentals"](which, x, mine)
    same_bits = mine.view(np.int32) == expected.view(np.int32)
    return int((~same_bits & ~(np.isnan(mine) & np.isnan(expected))).sum())


def main() -> int:
    if not kernels.transcendentals_match_numpy():
        print("the probe finds the ports unlike numpy's loops here: the filter uses numpy's")
        return 0
    start, total = time.time(), 0
    for name, which, first, last, negative in RANGES:
        bad = count = 0
        for lo in range(first, last + 1, CHUNK):
            sweep = np.arange(lo, min(lo + CHUNK, last + 1), dtype=np.int64).astype(np.uint32)
            if negative:
                sweep |= np.uint32(0x80000000)
            bad += differing(which, sweep.view(np.float32))
            count += sweep.size
        total += bad
        print(f"{name}: {count:,} inputs, {bad} differ ({time.time() - start:.0f} s)", flush=True)
    print(f"total differing: {total}")
    return 1 if total else 0


if __name__ == "__main__":
    raise SystemExit(main())
