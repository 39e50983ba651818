"""Load cycles that start each step from the cycle before.

A load cycle is run to its periodic state: from the second period on each time step's
Newton starts from the period before, shifted by how far the present period is from it
(``CycleResult.orbit``). A run warm-started from an earlier ``CycleResult`` with the same
steps per cycle (each running-in step from the last) borrows its orbit for its first
period too. The converged steps are the same as from the linear extrapolation of the
two steps before; what changes is how many Newton iterations they take.

Checked here on the test-rig bearing (48 x 12 film, rigid housing, the 0W-20-like
preset oil at 100 degC with its shear thinning), 4-40 kN at 80 Hz and 3000 rpm, 24 steps
per cycle:

- warm-started from the periodic cycle with its orbit, the steps take 1.9 Newton
  iterations each, against 3.1 warm-started from its final state alone;
- both runs give the same cycle to 1e-9 of the peak pressure.
"""

import numpy as np

import ehdfem as ef
from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle


class FinalOnly:
    """A warm start from a cycle's final state, without its orbit."""

    def __init__(self, result):
        self.final = result.final


geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.sae_0w20(100.0)
mesh = ef.film_mesh(geom, 48, 12, axial_grading=0.6)
cycle = LoadCycle.pulsating(40e3, 4e3, 80.0, 3000 * np.pi / 30)
options = ef.FilmOptions(temperature=100.0)

periodic = run_load_cycle(mesh, geom, oil, cycle, n_steps=24, periodic_tol=1e-3, options=options)
kw = dict(n_steps=24, max_cycles=1, require_periodic=False, options=options)
with_orbit = run_load_cycle(mesh, geom, oil, cycle, initial=periodic, **kw)
final_only = run_load_cycle(mesh, geom, oil, cycle, initial=FinalOnly(periodic), **kw)

its_orbit = with_orbit.newton_iterations[1:].mean()
its_final = final_only.newton_iterations[1:].mean()
p_diff = np.abs(with_orbit.p_max - final_only.p_max).max() / final_only.p_max.max()

if __name__ == "__main__":
    print(f"periodic after {periodic.cycles} cycles (residuals "
          f"{', '.join(f'{r:.1e}' for r in periodic.periodicity_residuals)})")
    print(f"Newton iterations per step: {its_orbit:.2f} from the orbit, "
          f"{its_final:.2f} from the final state alone")
    print(f"peak film pressure, largest difference: {p_diff:.1e} of its maximum")
