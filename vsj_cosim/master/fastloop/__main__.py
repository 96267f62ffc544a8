"""python -m vsj_cosim.master.fastloop: compile the stepping loop ahead of first use and print its path."""
from ._build import library_path

print(library_path())
