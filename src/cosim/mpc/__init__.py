"""Model predictive control of the payload (the paper's section "Robot Control")."""
