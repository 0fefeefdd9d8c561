"""The funnel's analysis of a clogged run (no YADE): an arch that holds back a few rods after the rest
ran out still leaves the pile the test makes, so it is measured with a warning; an arch that holds
back material gives no angle. Seen in the Leymus funnel at 1 500 particles (benchmarks/funnel_pile_size.py):
1 494 discharged, 99.7 % of the mass, the run flagged clogged and its pile thrown away."""

from __future__ import annotations

import numpy as np
import pytest
from pile_helpers import cone

from calib.sim.analysis import FUNNEL_CLOG_MEASURED_FRACTION, funnel_figures
from calib.sim.runner import RunResult

OUTLET_Z_M = 0.05
SPHERE_M = 0.001


def _funnel_run(tmp_path, discharged_fraction: float, in_funnel: int) -> RunResult:
    """A 30-degree cone of 1 mm spheres on the plate and ``in_funnel`` spheres above the outlet."""
    pile, _ = cone(30.0, n=20000, radius=0.05, rng=5, r_sphere=SPHERE_M)
    rng = np.random.default_rng(6)
    above = np.column_stack([rng.uniform(-0.005, 0.005, (in_funnel, 2)), np.full(in_funnel, OUTLET_Z_M + 0.01)])
    positions = np.vstack([pile, above])
    np.savez(tmp_path / "particles.npz", positions=positions, radii=np.full(len(positions), SPHERE_M),
             clump_ids=np.full(len(positions), -1), material_ids=np.zeros(len(positions), dtype=np.int64))
    metrics = {"clogged": True, "heap_reached_outlet": False, "discharged_mass_fraction": discharged_fraction,
               "outlet_to_particle_size": 4.53, "mass_fractions_requested": [0.732, 0.268],
               "mass_fractions_generated": [0.731, 0.269], "particles_in_funnel": in_funnel,
               "outlet_z_m": OUTLET_Z_M, "pile_height_m": 0.03}
    return RunResult(tmp_path, {"params": {}, "metrics": metrics, "stop_reason": "clogged",
                                "raw": {"particles_npz": "particles.npz"}})


def test_a_few_rods_wedged_at_the_end_leave_the_pile_measured(tmp_path):
    out = funnel_figures(_funnel_run(tmp_path, 0.997, 6))
    assert out["clogged"] and out["repose_angle_deg"] == pytest.approx(30.0, abs=3.0)
    assert any("6 particles (0.30 % of the mass) stayed wedged" in w for w in out["warnings"])


def test_an_arch_that_holds_back_material_gives_no_angle(tmp_path):
    out = funnel_figures(_funnel_run(tmp_path, FUNNEL_CLOG_MEASURED_FRACTION - 0.01, 200))
    assert out["clogged"] and out["repose_angle_deg"] is None
    assert any("no angle is measured" in w and "3.0 % of the mass" in w for w in out["warnings"])
