"""Record every result column of the registered scenarios, or compare two recordings exactly.

A refactor of the compiled loop or of the controller's packed layouts must leave ideal runs
bit-identical. Record on the old tree and on the new one, then compare:

    PYTHONPATH=OLD/src python benchmarks/bit_identity.py record old.npz
    PYTHONPATH=NEW/src python benchmarks/bit_identity.py record new.npz
    python benchmarks/bit_identity.py compare old.npz new.npz

Every registered scenario runs with its own seed; the ones with noisy sensors (real-hand
conditions) also run with a few more seeds. ``compare`` uses ``np.array_equal`` with NaNs
equal and exits 1 on any difference, naming the run and the column.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

EXTRA_SEEDS = (1, 2, 3)


def record(path: str) -> None:
    """Run every scenario (and the noisy ones with more seeds); save each column."""
    from bionic_reflex.scenario.build import build
    from bionic_reflex.scenario.registry import REGISTRY, resolve

    arrays: dict[str, np.ndarray] = {}
    for name in REGISTRY:
        config = resolve(name)
        noisy = "real-hand" in name
        for seed in (None, *EXTRA_SEEDS) if noisy else (None,):
            run = config if seed is None else resolve(name, **{"sensors.seed": seed})
            result = build(run).simulate()
            key = name if seed is None else f"{name}@seed{seed}"
            for column, values in result.columns().items():
                arrays[f"{key}/{column}"] = np.asarray(values)
            print(f"{key}: {len(result.time_s)} samples", flush=True)
    np.savez(path, **arrays)


def compare(old_path: str, new_path: str) -> int:
    """0 if both recordings hold the same runs and columns with identical values, else 1."""
    old, new = np.load(old_path), np.load(new_path)
    if set(old.files) != set(new.files):
        print(f"different runs or columns: {sorted(set(old.files) ^ set(new.files))}")
        return 1
    differ = [k for k in sorted(old.files) if not np.array_equal(old[k], new[k], equal_nan=True)]
    for key in differ:
        print(f"differs: {key}")
    print(f"{len(old.files) - len(differ)} of {len(old.files)} columns bit-identical")
    return 1 if differ else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("record").add_argument("path")
    cmp = sub.add_parser("compare")
    cmp.add_argument("old")
    cmp.add_argument("new")
    args = parser.parse_args()
    if args.command == "record":
        record(args.path)
        return 0
    return compare(args.old, args.new)


if __name__ == "__main__":
    sys.exit(main())
