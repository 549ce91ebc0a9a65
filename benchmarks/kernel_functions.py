"""What the compiled kernels may compute themselves, and what they cost to load (issue 13).

The kernels (``kernels = "compiled"``) give the reference's bits only if every
operation rounds as numpy's does. On seeded random arguments this prints:

* for each function, the share of arguments where numba's result differs from numpy's
  (the kernels use only those at 0%; the others stay in numpy);
* the share of rows where a 3-term dot product summed in each order differs from
  ``np.einsum("...k,...k->...")`` and from ``np.linalg.norm`` (the kernels follow the
  order of the function the reference uses);
* whether the numpy MLP's forward pass gives a row the same bits in every batch size
  (what batching worlds bit for bit would need);
* the first call of every kernel in a fresh process, with numba's cache empty
  (compile) and then warm (load).

::

    .venv/bin/python benchmarks/kernel_functions.py [--n 200000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

FIRST_CALL = r"""
import time
t0 = time.perf_counter()
import numpy as np
from hasim.kernels import import_kernels
s = import_kernels("hasim.saa.scan_kernel")
m = import_kernels("hasim.sim.metrics_kernel")
d = import_kernels("hasim.dynamics.dynamics_kernel")
z3, z2, b = np.zeros((1, 3, 3)), np.zeros((1, 3)), np.ones((1, 3), bool)
s.scan(z3, z3, z3, b, b, np.full((1, 3), -1), 1.0, 1.1, 10.0)
s.pick(np.zeros((1, 2, 3)), np.zeros((1, 2, 3)), np.zeros((1, 3)), np.ones((1, 3)),
       np.zeros((1, 3)), 1.0, 10.0)
m.pairs_within(z3, b, 1.0, 1.0)
d.step(z3, z3, z2 + 1, z2, z2, np.zeros((1, 3), np.int8), b, z2, z2, z3, z2, z3,
       0.9, 0.8, 1.0, 0.3, 1.0, -1.0, 1e5)
d.uas_command(z3, b, z3, np.ones(4))
s.clip_check(np.zeros((2, 3)), np.ones((4, 2)), np.ones((2, 3)), np.zeros((2, 3)), 2.0, 1.0, 9.0)
i3 = np.zeros((1, 3), np.int64)
g = import_kernels("hasim.saa.guidance_kernel")
g.plan_velocity(z3, np.zeros((1, 3, 2, 3)), i3, i3 + 1, z2 + 1, z2, z2, i3, 1.0, 1.0)
g.advance_waypoints(z3, z3, i3, np.zeros((1, 3, 2, 3)), i3 + 1, 10.0)
g.finished_manned(z3, np.zeros((1, 3), np.int8), np.zeros((1, 3, 2)), np.ones((1, 3, 2)), z2 + 2)
v = import_kernels("hasim.saa.mvp_kernel")
r2 = np.ones((2, 3))
pre, args = v.mvp_pre(r2, r2 * 0, r2 * 0, 1.0, 0.1)
v.mvp_post(r2, r2 * 0, r2 * 0, 1.0, pre, args[0], 10.0, 1.0, True)
m.fold_aircraft(z3, z3, b, np.zeros((1, 3, 2, 3)), 1.0, z2, z2, z2, z2)
e0 = np.empty(0, np.int64)
m.fold_pairs(z3, b, i3, np.ones(6), 1.0, (e0, np.empty(0), np.empty(0), e0, e0), e0, e0,
             i3, i3, z2)
import_kernels("hasim.geometry.pruning_kernel").candidate_pairs(z3, z3, b, 1.0, 1.0, 5.0)
import_kernels("hasim.geometry.track_kernel").track_parts(np.zeros((3, 3)), np.zeros((3, 2, 3)))
k = import_kernels("hasim.studies.airspace.encounter_kernel")
k.scan_reference(z3, b, 0.0, np.array([1]), np.ones((1, 3, 1), bool), np.ones(5),
                 np.zeros((1, 3, 1)), np.zeros((1, 3, 1)), np.zeros((1, 3, 1)))
k.track_encounters(z3, b, 0.0, 1.0, np.zeros((3, 1), np.int64), np.zeros((2, 1)),
                   np.zeros((1, 2, 3)), np.zeros((1, 2, 3)), np.ones(8), np.zeros((3, 1)),
                   np.zeros((2, 1), bool), np.zeros((2, 1)), np.zeros((3, 2)))
y = import_kernels("hasim.pilots.dynamic_kernel")
b8, p8 = np.zeros((1, 3), np.int8), np.zeros((3, 1, 3), np.int8)
y.belief_rule(b, b8, i3, b8, b8, b8, b, p8, p8, np.full((1, 3, 3), 1 / 3), i3, b8,
              np.ones(3) / 3, np.array([1, 2, 1]), 1, 0.5, 1e-12, True, True)
o = import_kernels("hasim.pilots.observation_tail_kernel")
z1, zm = np.zeros(3), np.zeros((3, 3))
terms = o.attended_terms(zm, zm, np.zeros((3, 3, 3)), z1, np.full(3, -1), 3, zm, 2.3, 0.8, 0.5)
o.observation_fields(np.ones(3, bool), np.full(3, -1), zm, *([z1] * 15), 0.01)
print(f"{time.perf_counter() - t0:.2f}")
"""


@numba.njit(cache=False)
def _unary(kind: int, x: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    for i in range(x.size):
        v = x[i]
        if kind == 0:
            out[i] = np.sin(v)
        elif kind == 1:
            out[i] = np.cos(v)
        elif kind == 2:
            out[i] = np.sqrt(abs(v))
        elif kind == 3:
            out[i] = np.exp(v)
        elif kind == 4:
            out[i] = np.arcsin(v / 8.0)
        elif kind == 5:
            out[i] = np.tan(v)
        else:
            out[i] = np.mod(np.pi - v, 2.0 * np.pi)
    return out


@numba.njit(cache=False)
def _binary(kind: int, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    for i in range(x.size):
        out[i] = np.arctan2(x[i], y[i]) if kind == 0 else np.hypot(x[i], y[i])
    return out


def main() -> None:
    """Print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=200_000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-7.0, 7.0, args.n), rng.uniform(-7.0, 7.0, args.n)
    print(f"# numba {numba.__version__}, numpy {np.__version__}; {args.n} seeded arguments")
    print("| function | numba differs from numpy |\n|---|---|")
    refs = {
        "sin": np.sin(x),
        "cos": np.cos(x),
        "sqrt": np.sqrt(np.abs(x)),
        "exp": np.exp(x),
        "arcsin": np.arcsin(x / 8.0),
        "tan": np.tan(x),
        "mod": np.mod(np.pi - x, 2.0 * np.pi),
    }
    for k, (name, ref) in enumerate(refs.items()):
        print(f"| {name} | {100 * np.mean(_unary(k, x) != ref):.2f}% |")
    for k, (name, ref) in enumerate({"arctan2": np.arctan2(x, y), "hypot": np.hypot(x, y)}.items()):
        print(f"| {name} | {100 * np.mean(_binary(k, x, y) != ref):.2f}% |")

    a, b = rng.normal(size=(args.n, 3)) * 1e5, rng.normal(size=(args.n, 3)) * 300
    p = [a[:, i] * b[:, i] for i in range(3)]
    ein = np.einsum("...k,...k->...", a, b)
    norm = np.linalg.norm(a, axis=-1)
    q = [a[:, i] * a[:, i] for i in range(3)]
    print("\n| 3-term sum | differs from einsum (a.b) | sqrt differs from linalg.norm (a) |")
    print("|---|---|---|")
    for name, (i, j, k) in {"(x + y) + z": (0, 1, 2), "(x + z) + y": (0, 2, 1)}.items():
        e = 100 * np.mean((p[i] + p[j]) + p[k] != ein)
        n = 100 * np.mean(np.sqrt((q[i] + q[j]) + q[k]) != norm)
        print(f"| {name} | {e:.2f}% | {n:.2f}% |")

    from hasim.pilots.policy_store import load_policy

    q_fn = load_policy(1, 10.0).q
    obs = rng.normal(size=(5000, 15))
    full = q_fn.value(obs)
    same = {m: bool(np.array_equal(q_fn.value(obs[:m]), full[:m])) for m in (1, 7, 191, 1000)}
    print("\nMLP forward pass, first rows equal to the 5000-row batch's: "
          + ", ".join(f"batch {m}: {'yes' if v else 'no'}" for m, v in same.items()))  # fmt: skip

    with tempfile.TemporaryDirectory(prefix="hasim-numba-cache-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", FIRST_CALL], env=env, check=True,
                                 capture_output=True, text=True).stdout.strip()  # fmt: skip
            times.append((out, time.perf_counter() - t0))
    (cold, cold_wall), (warm, warm_wall) = times
    print(f"\nfirst call of every kernel in a fresh process: cache empty (compile) {cold} s, "
          f"cache warm (load) {warm} s (with process start: {cold_wall:.2f} s, "
          f"{warm_wall:.2f} s)")  # fmt: skip


if __name__ == "__main__":
    main()
