"""The co-simulation master: stepping order and initialization (run.py), the algorithms (algorithms/: the
operations of a communication step, ops.py), the stepping plan built once from them and its one store layout
(plan.py, layout.py), and the two backends executing that plan: the compiled stepper (fastloop/, via
step_compiled.py) and the pure-Python stepper (step_python.py); the adaptive step (adaptive.py) and every
instance's saved state (states.py)."""

BACKENDS = ("c", "python")  # the stepping backends (`vsj-cosim run --engine`)
