"""The control laws Mpc.fmu offers: their names (registry), the baseline law and the compute-timing parameters."""
