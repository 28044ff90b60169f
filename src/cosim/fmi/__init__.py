"""The FMUs' variables (the names are a contract), one ``*_variables`` module per FMU.

The native FMUs (fmus/native) are generated from these Variable lists and the model's CasADi Functions;
their behaviour is C (fmus/native/c, src/cosim/csrc).
"""
