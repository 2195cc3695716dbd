"""Check the exact solver on every stored reference front and time it at its documented limits.

    python -m experiments.scripts.check_exact --fronts-dir ../shared/data/reference

For every instance of every ``*.npz`` there: the exact front must equal ``front_points`` to 1e-9
and its normalized HV ``hv_norm`` to 1e-12. Then the time of one uniform instance per size in
``--sizes`` (``n:agents``), and the process's peak memory.
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

import numpy as np

from momtsp_env import Instance, normalized_hv, uniform
from solvers.exact import exact_front, partition_count


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fronts-dir", type=Path, default=None)
    parser.add_argument("--sizes", nargs="*", default=["20:2", "14:3", "16:3", "12:4", "14:4"])
    args = parser.parse_args(argv)
    failures = 0
    for path in sorted(args.fronts_dir.glob("*.npz")) if args.fronts_dir else []:
        data = np.load(path)
        a, off, ref = int(data["n_agents"]), data["front_offsets"], data["ref"]
        worst_pt, worst_hv, seconds = 0.0, 0.0, []
        for i, coords in enumerate(data["coords"]):
            start = time.perf_counter()
            points, _ = exact_front(Instance(coords, a))
            seconds.append(time.perf_counter() - start)
            expected = data["front_points"][off[i] : off[i + 1]]
            if points.shape != expected.shape:
                failures += 1
                print(f"{path.name} #{i}: {len(points)} points, expected {len(expected)}")
                continue
            worst_pt = max(worst_pt, float(np.abs(points - expected).max()))
            worst_hv = max(worst_hv, abs(normalized_hv(points, ref) - float(data["hv_norm"][i])))
        ok = worst_pt <= 1e-9 and worst_hv <= 1e-12
        failures += not ok
        print(
            f"{path.name}: {len(data['coords'])} instances, max |point diff| {worst_pt:.1e}, "
            f"max |HV diff| {worst_hv:.1e}, {np.mean(seconds):.2f} s/instance -> {'OK' if ok else 'MISMATCH'}"
        )
    print(f"\n{'n':>3} {'agents':>6} {'partitions':>12} {'seconds':>8} {'points':>6}")
    for size in args.sizes:
        n, a = map(int, size.split(":"))
        start = time.perf_counter()
        points, _ = exact_front(uniform(n, a, seed=0))
        print(f"{n:>3} {a:>6} {partition_count(n, a):>12} {time.perf_counter() - start:>8.2f} {len(points):>6}")
    print(f"peak memory: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
