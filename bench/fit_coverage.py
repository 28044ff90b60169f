"""`cosim validate-model --fit` on synthetic logs with known truths: bias and the reported uncertainty.

Synthetic logs (cosim.synthetic_log: the emulator's wheel physics with slip, the plant with a known balloon
drag coefficient) for true drag coefficients 0.4, 0.6, 0.8, Cases 1 and 2, position noise of 1 and 3 mm
(velocity noise 2.5 and 7.5 mm/s), each fitted from the nominal 0.47. Printed per fit: the estimate, its
reported sigma, the error in sigmas; then how many truths lie within 2 sigma and the errors' RMS in sigmas
(1 for a calibrated sigma; below 1: conservative), and the fits' relative bias, (estimate - truth) / truth,
on average and at its largest.

    python bench/fit_coverage.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from common import ensure_built  # noqa: E402


def main() -> int:
    from balloon_app.validation import validate_model
    from cosim.synthetic_log import SyntheticExperiment, write

    fmus = ensure_built() / "fmus"
    print("| Case | true drag | position noise [mm] | estimate | sigma | error [sigma] |")
    print("|---|---|---|---|---|---|")
    scores, biases = [], []
    with tempfile.TemporaryDirectory(prefix="cosim-fit-") as scratch:
        for case in (1, 2):
            for truth in (0.4, 0.6, 0.8):
                for noise in (1.0, 3.0):
                    experiment = SyntheticExperiment(case=case, balloon_drag=truth, position_noise=1e-3 * noise,
                                                     velocity_noise=2.5e-3 * noise)
                    log = write(Path(scratch) / f"case{case}_{truth}_{noise}.csv", experiment)
                    fit = validate_model(log, Path(scratch) / log.stem, fmus, fit=["balloon.drag_coefficient"])["fit"]
                    value, sigma = fit["values"]["balloon.drag_coefficient"], fit["std"]["balloon.drag_coefficient"]
                    scores.append((value - truth) / sigma)
                    biases.append((value - truth) / truth)
                    print(f"| {case} | {truth} | {noise:g} | {value:.4f} | {sigma:.4f} | {scores[-1]:+.2f} |")
    scores = np.array(scores)
    print(f"\ntruth within 2 sigma in {np.sum(np.abs(scores) < 2)} of {len(scores)} fits; "
          f"RMS error {np.sqrt(np.mean(scores**2)):.2f} sigma")
    largest = max(biases, key=abs)
    print(f"relative bias: {100 * np.mean(biases):+.1f} % on average, {100 * largest:+.1f} % at most")
    return 0


if __name__ == "__main__":
    sys.exit(main())
