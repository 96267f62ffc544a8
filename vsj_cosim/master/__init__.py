"""The co-simulation master: stepping order and initialization (run.py), the stepping plan and its
one store layout (plan.py, layout.py), and the two backends over that plan: the compiled stepper
(fastloop/, via step_compiled.py) and the pure-Python stepper (step_python.py)."""

BACKENDS = ("c", "python")  # the stepping backends (`vsj-cosim run --engine`)
