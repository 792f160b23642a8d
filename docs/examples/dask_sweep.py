"""A resumable sweep over a grid of dampings, run on the workers of a Dask cluster.

Each point evaluates the linear model of the default drive (m = 5 kg, kc = 2e7 N/m,
the setting of Fig. 7.15) at one pair (c, cc) and returns its spectral abscissa and
verdict. Here a LocalCluster stands in for a real one; with a real cluster, pass the
scheduler's address instead (``scheduler="tcp://host:8786"``).
"""

import numpy as np
from distributed import Client, LocalCluster

import leadscrew
from leadscrew.sweeps.executors import run_sweep
from leadscrew.sweeps.store import SweepStore


def point(inputs: dict) -> dict:
    """One point of the sweep: the linear analysis at the given dampings."""
    drive = leadscrew.Drive(c=inputs["c"], cc=inputs["cc"])
    analysis = leadscrew.CompliantThreads(drive).linearize().analyze()
    return {"abscissa": analysis.spectral_abscissa, "verdict": analysis.verdict}


c_values = np.geomspace(1e-5, 1e-2, 8)  # [N m s/rad]
cc_values = np.geomspace(1.0, 1e4, 8)  # [N s/m]
points = [{"c": float(c), "cc": float(cc)} for c in c_values for cc in cc_values]
# What makes it *this* sweep: a directory holding another spec is refused.
axes = {"c": c_values.tolist(), "cc": cc_values.tolist()}
spec = {"kind": "damping-grid", "model": "threads", "axes": axes}

if __name__ == "__main__":
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=False)
    with cluster, Client(cluster) as client:
        # Each finished point is saved at once, one file in damping-grid/points/.
        store = SweepStore("damping-grid", spec)
        records = run_sweep(point, points, store, scheduler=client, progress=False)
        print(f"{len(records)} points, {sum(r.ok for r in records)} succeeded")

        # Running again with the same directory computes nothing: all points are stored.
        store = SweepStore("damping-grid", spec)
        again = run_sweep(point, points, store, scheduler=client, progress=False)
        recomputed = sum(r.run_id == store.run_id for r in again)
        print(f"second run: {recomputed} points recomputed")

    stable = np.array([r.result["verdict"] == "stable" for r in records]).reshape(8, 8)
    print("stable designs (S), cc [N s/m] across, c [N m s/rad] down:")
    print(" " * 12 + " ".join(f"{cc:7.0f}" for cc in cc_values))
    for c, row in zip(c_values, stable, strict=True):
        print(f"  {c:8.2e}  " + " ".join(f"{'S' if s else '.':>7}" for s in row))
