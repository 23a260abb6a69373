"""The tests' oracles: closed forms and the per-sample or array-by-array forms the library's fast paths must equal.

- :mod:`.analytic`: the closed-form differential drive (D, C, G, J from the URDF read by yourdfpy).
- :mod:`.projection`: R2 = R Omega1 and d/dt(R2) u in the model's own coordinates.
- :mod:`.control_step`: the control step through the generic builders (:func:`step_reference`).
- :mod:`.run_arrays`: a run's arrays, contact arrays and normal forces instant by instant.
"""
