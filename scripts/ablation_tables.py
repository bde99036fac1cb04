#!/usr/bin/env python3
"""Per-sequence tables of a `bodyslam ablate --samples runs` report, in the units of issue #16.

  scripts/ablation_tables.py OUT/summary.json BASELINES.json

OUT/summary.json: written by `bodyslam ablate` (each method's `sources`, "RUN on SEQUENCE", and
its `samples`, one per source). BASELINES.json: a scripts/pose_eval.sh table.json, for each
sequence's path length and no-rotation RRE. Prints, per setting and sequence, the mean and the
range over the seeds of ATE as % of the path and of RRE / no-rotation RRE, and how many seeds
meet the acceptance bounds (ATE <= 2 %, RRE <= 0.5 x).
"""
import json
import os
import statistics
import sys


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    summary = json.load(open(sys.argv[1]))
    baselines = {row["name"]: row for row in json.load(open(sys.argv[2]))}
    sequences = []
    table = {}  # (setting, sequence) -> [(ate %, rre ratio)]
    for method in summary["methods"]:
        samples = method.get("samples")
        if samples is None:
            sys.exit(f"{sys.argv[1]}: no samples (written by a bodyslam older than 2026-12-25)")
        if len(samples["ate"]) != len(method["sources"]):
            sys.exit(f"{sys.argv[1]}: {method['label']}: not one sample per run and sequence")
        for source, ate, rre in zip(method["sources"], samples["ate"], samples["rre_deg"]):
            sequence = os.path.basename(source.split(" on ", 1)[1].rstrip("/"))
            if sequence not in baselines:
                sys.exit(f"{sys.argv[2]}: no row for {sequence}")
            if sequence not in sequences:
                sequences.append(sequence)
            b = baselines[sequence]
            table.setdefault((method["label"], sequence), []).append(
                (100 * ate / b["path"], rre / b["no_rot"]))
    labels = [m["label"] for m in summary["methods"]]
    print("| sequence | " + " | ".join(
        f"{label}: ATE % path, mean (range) | {label}: RRE / no-rotation, mean (range) | "
        f"{label}: seeds within both bounds" for label in labels) + " |")
    print("|---|" + "---|---|---|" * len(labels))
    for sequence in sequences:
        cells = []
        for label in labels:
            values = table.get((label, sequence), [])
            ates = [a for a, _ in values]
            rres = [r for _, r in values]
            within = sum(1 for a, r in values if a <= 2.0 and r <= 0.5)
            cells.append(f"{statistics.mean(ates):.2f} ({min(ates):.2f}-{max(ates):.2f})")
            cells.append(f"{statistics.mean(rres):.2f} ({min(rres):.2f}-{max(rres):.2f})")
            cells.append(f"{within} of {len(values)}")
        print(f"| {sequence} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
