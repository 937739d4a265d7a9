"""longvil — long-horizon visual imitation learning (LongVIL) and its benchmark (LongVILBench).

A human demonstration video goes in, a program in the six-function robot language comes out,
and LongVILBench's metrics say how good it was.
"""

__version__ = "0.1.0"
