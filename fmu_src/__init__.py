"""Package data: the FMUs' C sources, installed as vsj_cosim.fmu_src (see vsj_cosim/resources.py)."""
