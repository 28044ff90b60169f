"""The co-simulation master algorithm: FMUs through FMI (fmpy), never the model code.

Nothing here imports ``cosim``: any FMI 2.0 co-simulation FMU, ours or
another tool's, can take a component's place.
"""
