"""Exhaustive check of the compiled ports of numpy's float32 ``log``, ``exp``, ``cos`` and
``sin`` (``belief.kernels``: the Box-Muller noise's ``log``/``cos``/``sin`` and the relative
weights' ``exp``) against numpy's own loops on this machine, comparing bit patterns (NaN equal
to NaN): every float32 of each range below, which holds every input the filter gives them
(radii in (0, 1], angles in [0, 2 pi), relative log-weights in [-87, 0]). Prints one line per
range and the total of differing elements; exits 1 if any differ. About two minutes on one
core; the suite's ``tests/test_kernels.py`` checks a sample. ``--time`` instead times one
step's calls at B = 1 (4,000 Box-Muller radii and angles, 2,000 relative log-weights; least
of 7 x 2,000 calls): numpy's ufuncs against the compiled passes that replace them.

    python benchmarks/transcendentals_exhaustive.py [--time]
"""

from __future__ import annotations

import sys
import time
import timeit
from collections.abc import Callable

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


def least_us(call: Callable[[], object]) -> float:
    return min(timeit.repeat(call, number=2000, repeat=7)) / 2000 * 1e6


def timing() -> int:
    rng = np.random.default_rng(0)
    words = rng.integers(0, 2**32, (2, 1, 4000), dtype=np.uint64).astype(np.float32)
    radius = (words[0] + np.float32(0.5)) * np.float32(2.0**-32)
    angle = words[1] * np.float32(2 * np.pi * 2.0**-32)
    cosine = np.empty_like(angle)
    ll = rng.uniform(-120, 0, (1, 1, 2000)).astype(np.float32)
    peak, floor = np.zeros((1, 1), np.float32), np.float32(-87.0)
    r, a, w = radius.copy(), angle.copy(), ll.copy()
    compiled = kernels.get()

    # each call starts from the same inputs, in place, as the filter's step does
    def numpy_noise() -> None:
        r[...], a[...] = radius, angle
        np.log(r, out=r)
        np.cos(a, out=cosine)
        np.sin(a, out=a)

    def compiled_noise() -> None:
        r[...], a[...] = radius, angle
        compiled["box_muller_transcendentals"](r, a, cosine)

    def numpy_weights() -> None:
        w[...] = ll
        compiled["relative_log_weights"](w, peak, floor, False)
        np.exp(w, out=w)

    def compiled_weights() -> None:
        w[...] = ll
        compiled["relative_log_weights"](w, peak, floor, True)

    rows = (
        ("noise: log, cos, sin of 4,000 each", numpy_noise, compiled_noise),
        ("weights: floor and exp of 2,000", numpy_weights, compiled_weights),
    )
    print(f"ports match numpy here: {kernels.transcendentals_match_numpy()}")
    for name, by_numpy, by_ports in rows:
        print(f"{name}: numpy {least_us(by_numpy):.2f} us, compiled {least_us(by_ports):.2f} us")
    return 0


def main() -> int:
    if "--time" in sys.argv[1:]:
        return timing()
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
