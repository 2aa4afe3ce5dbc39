"""Print the fidelity figures of the MuJoCo plant against the independent RK4 of eq. (1).

Usage: ``python bench/fidelity.py`` (from the repository root). Same set-up as
``tests/physics/test_fidelity.py``: 20 s, sinusoidal thrust on all six axes, the paper's δ and Δ.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_fidelity import plant_errors, reference_trajectory  # noqa: E402


def main() -> None:
    x_ref = reference_trajectory()
    print("dt [s]    max |dp| [m]   max |dangle| [deg]   max |dnu|")
    for dt in (1e-3, 5e-4, 2.5e-4):
        t0 = time.perf_counter()
        e = plant_errors(x_ref, dt)
        wall = time.perf_counter() - t0
        print(f"{dt:<9g} {e['position_m']:<14.3e} {e['attitude_deg']:<20.3e} "
              f"{e['velocity']:.3e}   ({wall:.1f} s)")


if __name__ == "__main__":
    main()
