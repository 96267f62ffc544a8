"""Package data: the shipped scenario files, installed as vsj_cosim.scenarios (see vsj_cosim/resources.py)."""
