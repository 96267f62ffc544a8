"""compare's one-line summary pairs one variable's figures (issue 25: the largest relative difference of one
variable was printed beside the largest absolute difference of another, in another unit)."""
from __future__ import annotations

from vsj_cosim.study.compare import Comparison, VariableDiff, format_summary


def test_the_summary_gives_the_worst_relative_variable_with_its_own_absolute_difference():
    # psi: small in absolute terms but the largest relative; tau: the largest absolute, small relative
    psi = VariableDiff("plant.psi", max_abs=2e-9, max_rel=1e-8, scale=0.2, t_at_max=0.25, samples=10, skipped=0,
                       shifted=False)
    tau = VariableDiff("plant.tau", max_abs=5e-7, max_rel=1e-10, scale=5000.0, t_at_max=0.75, samples=10, skipped=0,
                       shifted=False)
    line = format_summary([Comparison("ecos", "1.0", "vsj-cosim jacobi", True, [tau, psi])])
    assert "largest relative difference 1.000e-08 on plant.psi (absolute 2.000e-09 at t = 0.25 s" in line
    assert "5.000e-07" not in line  # tau's absolute difference belongs to tau, not to psi's relative one


def test_no_variable_compared_says_so():
    assert "no variable compared" in format_summary([Comparison("ecos", "1.0", "vsj-cosim jacobi", True, [])])
