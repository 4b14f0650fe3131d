"""``swift-pyg calibrate``: the simulator's driver calibration fitted to real trajectories, saved and
summarised."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..data.calibration import calibrate
from ..sim.calibration import DriverCalibration


def calibrate_drivers(
    ngsim: str | Path, out: str | Path, commonroad: str | Path | None = None, **options
) -> DriverCalibration:
    """Fit the simulator's drivers to the raw NGSIM ``.txt`` files in ``ngsim`` (lane changes to the CommonRoad
    scenes in ``commonroad`` too), save the driver calibration as JSON in ``out`` and print what was fitted.
    ``options``: those of :func:`~swift_pyg.data.calibration.calibrate` (``model``, ``smooth_s``, ``min_rows``,
    ``minutes``, ``noise``, ``human``, ``regime_lane_changes``, ``command``: the command recorded in the file)."""
    files = sorted(Path(ngsim).glob("*.txt"))
    if not files:
        raise FileNotFoundError(f"calibrate: no raw NGSIM .txt files in {str(ngsim)!r}")
    scenes = sorted(Path(commonroad).glob("*.xml")) if commonroad else []
    fitted = calibrate(files, scenes, **options)
    fitted.save(out)
    fit, threshold = fitted.source["fit"], fitted.lane_change_threshold
    threshold = " / ".join(f"{t:.3f}" for t in np.atleast_1d(threshold))
    print(f"{out}: {fitted.model} fitted to {fit['vehicles']} vehicles ({fit['rows']} observations, median "
          f"acceleration RMSE {fit['rmse_median']:.2f} m/s^2); MOBIL threshold {threshold} "
          f"m/s^2 for {fitted.source['lane_changes']['per_vehicle_km']:.2f} lane changes per vehicle-km")  # fmt: skip
    for name, (p10, p50, p90) in fit["percentiles_10_50_90"].items():
        print(f"  {name:6s} 10% {p10:7.3f}   median {p50:7.3f}   90% {p90:7.3f}")
    ou = fitted.source["residuals"]["ornstein_uhlenbeck"]
    print(f"  driver noise (Ornstein-Uhlenbeck) sigma {ou['sigma']:.3f} m/s^2, tau {ou['tau']:.3f} s, residual "
          f"autocorrelation {ou['autocorrelation']:.3f} at {ou['window']} frames: "
          f"{'drivers take it' if fitted.acceleration_noise else 'not used (--noise uses it)'}")  # fmt: skip
    if fitted.human:
        h, ahead = fitted.human, fitted.source["human"]["anticipation"]
        pooled = ", ".join(f"{n}: {c:.4f}" for n, c in zip(ahead["grid"], ahead["pooled_median_residual"]))
        print(f"  human drivers: reaction time {h['reaction_time'][0]:.1f} s; gap error {h['distance_error']:.3f} "
              f"(relative); {h['leaders']} vehicles ahead (pooled median residual by leaders {pooled} m/s^2, "
              f"{ahead['vehicles']} vehicles); the other human settings the model's")  # fmt: skip
        d = fitted.source["human"]["drift"]
        taken = "the drivers take it" if d["plausible"] else "implausible, the drivers keep the model's"
        print(f"  drift of the time gap {d['drift']:.3f} (5-95 % {d['interval_5_95']}, {d['vehicles']} vehicles, "
              f"halves {d['separation_s']:.1f} s apart): {taken}")  # fmt: skip
    return fitted
